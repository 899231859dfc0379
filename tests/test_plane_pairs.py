"""Flat faces: plane-pair postures, the uniform flat patch in closed form, lifting off tables."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from softgrasp.contact import Pad, contact_patch, eccentricity_polygon, eccentricity_rectangle
from softgrasp.gripper import DEFAULT_GRIPPER
from softgrasp.objects.household import household_object
from softgrasp.plan_json import plan_to_dict
from softgrasp.planner import PlanSettings, plan
from softgrasp.planner.pads import flat_contact
from softgrasp.postures import PlaneFace, plane_pair_postures


def test_rectangle_and_polygon_eccentricity_against_sampling():
    rng = np.random.default_rng(0)
    a, b = 0.011, 0.019
    xy = rng.uniform([-a, -b], [a, b], size=(400_000, 2))
    assert eccentricity_rectangle(a, b) == pytest.approx(np.hypot(*xy.T).mean(), rel=2e-3)
    assert eccentricity_rectangle(1.0, 1.0) == pytest.approx(0.7651957164642127, rel=1e-12)
    # A random convex polygon: the exact edge sum against Monte Carlo over its hull.
    cloud = rng.normal(size=(12, 2)) * [0.02, 0.01]
    polygon = cloud[ConvexHull(cloud).vertices]
    area, en, centroid = eccentricity_polygon(polygon)
    hull = ConvexHull(polygon)
    samples = rng.uniform(polygon.min(axis=0), polygon.max(axis=0), size=(600_000, 2))
    inside = np.all(samples @ hull.equations[:, :2].T + hull.equations[:, 2] <= 0, axis=1)
    box = np.prod(np.ptp(polygon, axis=0))
    assert area == pytest.approx(box * inside.mean(), rel=5e-3)
    assert centroid == pytest.approx(samples[inside].mean(axis=0), abs=2e-4)
    assert en == pytest.approx(np.linalg.norm(samples[inside] - centroid, axis=1).mean(),
                               rel=3e-3)
    with pytest.raises(ValueError, match="counter-clockwise"):
        eccentricity_polygon(polygon[::-1])


def test_the_closed_form_agrees_with_the_numeric_patch_on_a_face():
    box = trimesh.creation.box([0.06, 0.05, 0.04])
    g = DEFAULT_GRIPPER
    inside = Pad([0.0, 0.0, 0.021], [0, 0, -1], [1, 0, 0], g.pad_width, g.pad_height)
    numeric = contact_patch(box, inside, g.press_depth, 96)
    closed = flat_contact(inside, box.vertices[box.vertices[:, 2] > 0])
    assert closed.model == "rectangle"
    assert closed.area == pytest.approx(numeric.area, rel=1e-3)
    assert closed.en == pytest.approx(numeric.eccentricity, rel=2e-3)
    # A pad hanging over the face's edge: the clipped polygon, still uniform.
    over = Pad([0.025, 0.0, 0.021], [0, 0, -1], [1, 0, 0], g.pad_width, g.pad_height)
    numeric = contact_patch(box, over, g.press_depth, 96)
    clipped = flat_contact(over, box.vertices[box.vertices[:, 2] > 0])
    assert clipped.model == "polygon"
    assert clipped.area == pytest.approx(numeric.area, rel=2e-2)
    assert clipped.en == pytest.approx(numeric.eccentricity, rel=2e-2)


def face(sid, normal, center, size=0.05):
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    corners = [center + 0.5 * size * (su * u + sv * v) for su in (-1, 1) for sv in (-1, 1)]
    return PlaneFace(sid, normal, np.asarray(center, float), np.array(corners))


def test_plane_pairs_need_opposite_normals_overlap_and_the_opening():
    x = np.array([1.0, 0.0, 0.0])
    pair = [face(0, x, [0.03, 0, 0]), face(1, -x, [-0.03, 0, 0])]
    postures = plane_pair_postures(pair, 0.085, 0.022, 0.038)
    assert len(postures) == 12 and {p.surface for p in postures} == {"plane_pair"}
    assert all(p.partner_id == 1 and p.segment_id == 0 for p in postures)
    assert all(np.allclose(p.closing, x) and p.half_width == pytest.approx(0.03)
               for p in postures)
    assert all(abs(p.approach @ x) < 1e-12 for p in postures)
    assert plane_pair_postures(pair, 0.05, 0.022, 0.038) == []  # wider than the opening
    inward = [face(0, -x, [0.03, 0, 0]), face(1, x, [-0.03, 0, 0])]  # facing each other
    assert plane_pair_postures(inward, 0.085, 0.022, 0.038) == []
    shifted = [face(0, x, [0.03, 0, 0]), face(1, -x, [-0.03, 0.049, 0])]  # barely overlap
    assert plane_pair_postures(shifted, 0.085, 0.022, 0.038) == []
    tilted = [face(0, x, [0.03, 0, 0]), face(1, [-1, 0.3, 0], [-0.03, 0, 0])]  # 17 degrees
    assert plane_pair_postures(tilted, 0.085, 0.022, 0.038) == []


@pytest.mark.parametrize("name", ["box", "milk_carton", "hex_bottle"])
def test_flat_faced_objects_get_plane_pair_grasps_on_the_table(name):
    result = plan(household_object(name), units="mm")
    ok = [c for c in result.ranked if c.surface == "plane_pair"]
    assert ok, result.message
    for c in ok:
        assert c.partner_id is not None and c.partner_id != c.segment_id
        assert c.approach[2] < 0.9  # never from below the table
        for contact in c.contacts:
            assert contact.quadric.model in ("rectangle", "polygon")
    data = json.loads(json.dumps(plan_to_dict(result)))
    best = next(c for c in data["candidates"] if c["rank"] == 1)
    assert best["surface"] in ("plane_pair", "elliptic_cylinder")


def test_a_low_object_is_lifted_into_the_pads_and_stays_above_the_table():
    handle = household_object("tool_handle")  # a 30 mm rod lying on the table
    result = plan(handle, units="mm")
    assert result.ranked, result.message
    lowest = min(float(np.min(((np.array([[x, y, z] for x in (-.5, .5) for y in (-.5, .5)
                                          for z in (-.5, .5)]) * ext) @ tf[:3, :3].T
                               + tf[:3, 3])[:, 2]))
                 for c in result.ranked for _, ext, tf in c.boxes)
    assert lowest >= -1e-9  # no body below the table (z = 0)
    floating = plan(result.segmentation, settings=PlanSettings(support="none"))
    assert floating.counts()["ok"] >= result.counts()["ok"]


def test_every_candidate_is_evaluated_with_its_own_pads():
    """Postures that share pads are evaluated once; a lifted posture has pads of its own
    (they were once shared by their region, axes and height alone)."""
    from softgrasp.planner.pads import _mesh_patch, initial_pads

    result = plan("pybullet_duck")
    for c in result.ranked:
        for contact, pad in zip(c.contacts, initial_pads(c.posture, result.gripper),
                                strict=True):
            # The same pad, its width axis either way (postures approaching from the two
            # sides share their pads and differ only in that sign).
            areas = [_mesh_patch(result.surface.mesh,
                                 Pad(pad.center, pad.normal, sign * pad.width_axis,
                                     pad.width, pad.height),
                                 result.gripper, result.settings.resolution).area
                     for sign in (1.0, -1.0)]
            assert min(abs(contact.area - a) for a in areas) <= 1e-9 * contact.area, c.index


def test_a_d_shaped_prism_is_evaluated_where_each_pad_lands():
    """A half-cylinder standing on its end: closing across the flat side puts one pad on
    the curved face (a strip) and its twin on the flat face (the whole pad, uniform)."""
    from softgrasp.objects.household import _prism
    from softgrasp.surface import load_mesh

    angle = np.linspace(-np.pi / 2, np.pi / 2, 25)
    d_shape = _prism(np.column_stack([20 * np.cos(angle), 20 * np.sin(angle)]), 60.0)
    result = plan(load_mesh(d_shape, "mm"), settings=PlanSettings(support="none"))
    across = [c for c in result.candidates if c.status == "ok"
              and c.surface == "elliptic_cylinder" and abs(c.closing[0]) > 0.99]
    assert across
    g = DEFAULT_GRIPPER
    for c in across:
        assert c.opening == pytest.approx(0.020, rel=1e-6)  # from the flat face to the apex
        flat = next(ct for ct in c.contacts if ct.normal @ [1.0, 0.0, 0.0] > 0.99)
        curved = next(ct for ct in c.contacts if ct is not flat)
        assert flat.area == pytest.approx(g.pad_width * g.pad_height, rel=1e-3)
        assert flat.en == pytest.approx(
            eccentricity_rectangle(g.pad_width / 2, g.pad_height / 2), rel=1e-2)
        assert curved.area < 0.6 * flat.area  # a strip across the curve
