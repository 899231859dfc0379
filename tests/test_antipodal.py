"""The antipodal baseline: sampled pairs, their postures, and the planner's stages on them.

Meshes in metres. The box's pairs are checked against its geometry (a ray into a box
leaves through the opposite face), the cone test against a regular tetrahedron (every
inward ray leaves through a face at acos(1/3) = 70.5 degrees), and the plans against the
planner's own Candidate objects.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from softgrasp.gripper import DEFAULT_GRIPPER
from softgrasp.planner import PlanSettings
from softgrasp.planner.antipodal import (
    AntipodalPairs,
    antipodal_pairs,
    antipodal_postures,
    plan_antipodal,
    sample_surface,
)
from softgrasp.postures import ANTIPODAL
from softgrasp.surface import load_surface

MU = DEFAULT_GRIPPER.mu
OPENING = DEFAULT_GRIPPER.max_opening  # 85 mm
BOX = (0.05, 0.03, 0.1)  # x and y within the opening, z not


def box_mesh(extents=BOX) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents)


def cylinder_mesh() -> trimesh.Trimesh:
    return trimesh.creation.cylinder(radius=0.02, height=0.07, sections=48)


def tetrahedron(edge=0.04) -> trimesh.Trimesh:
    corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    return trimesh.convex.convex_hull(corners * edge / (2 * np.sqrt(2)))


def moved(mesh: trimesh.Trimesh, rotation, offset) -> trimesh.Trimesh:
    return trimesh.Trimesh(mesh.vertices @ rotation.T + offset, mesh.faces, process=False)


def cone_angles(pairs: AntipodalPairs) -> np.ndarray:
    """(n, 2) degrees between the line joining the points and each inward normal (taken
    toward the other point)."""
    line = (pairs.points[:, 1] - pairs.points[:, 0]) / pairs.widths[:, None]
    inward = pairs.inward
    cosines = np.stack([np.sum(line * inward[:, 0], 1), np.sum(-line * inward[:, 1], 1)], 1)
    return np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)))


@functools.cache
def planned(name: str, samples: int = 200, approaches: int = 8, seed: int = 0,
            with_support: bool = True):
    mesh = {"box": box_mesh, "cylinder": cylinder_mesh}.get(name)
    surface = load_surface(mesh(), "m") if mesh is not None else load_surface(name)
    settings = PlanSettings()
    props = surface.mass_properties(settings.density, settings.bodies, settings.mass,
                                    settings.center_of_mass)
    support = settings.support_plane(surface.points) if with_support else None
    result = plan_antipodal(surface, DEFAULT_GRIPPER, settings, props, support,
                            samples=samples, approaches=approaches, seed=seed)
    return surface, settings, props, result


# -- pairs -------------------------------------------------------------------------------


@pytest.mark.parametrize("make", [box_mesh, cylinder_mesh])
def test_pairs_are_antipodal_within_the_cones_and_the_opening(make):
    mesh = make()
    pairs = antipodal_pairs(mesh, MU, OPENING, samples=200, seed=0)
    assert len(pairs) > 50 and pairs.samples == 200
    assert pairs.points.shape == pairs.normals.shape == (len(pairs), 2, 3)
    assert pairs.faces.shape == (len(pairs), 2) and pairs.faces.dtype.kind == "i"
    assert np.all((pairs.widths > 0) & (pairs.widths <= OPENING))
    assert np.all(cone_angles(pairs) <= np.degrees(np.arctan(MU)) + 1e-6)
    # The normals are the faces' outward normals, and each point lies on its face.
    assert np.allclose(pairs.normals, mesh.face_normals[pairs.faces], atol=1e-12)
    for k in range(2):
        corners = mesh.triangles[pairs.faces[:, k]]
        offsets = np.sum((pairs.points[:, k] - corners[:, 0]) * pairs.normals[:, k], axis=1)
        assert np.abs(offsets).max() < 1e-12
    # The references are unit and orthogonal to the closing line.
    assert np.allclose(np.linalg.norm(pairs.references, axis=1), 1.0)
    assert np.abs(np.sum(pairs.references * pairs.closing, axis=1)).max() < 1e-12


def test_a_box_pairs_every_sample_on_its_narrow_sides_with_the_opposite_face():
    mesh = box_mesh()
    pairs = antipodal_pairs(mesh, MU, OPENING, samples=300, seed=3)
    faces, points = sample_surface(np.asarray(mesh.triangles), 300, 3)
    on_sides = np.abs(mesh.face_normals[faces][:, 2]) < 0.5  # the z faces are 100 mm apart
    assert len(pairs) == on_sides.sum()
    assert np.array_equal(pairs.points[:, 0], points[on_sides])
    axis = np.argmax(np.abs(pairs.normals[:, 0]), axis=1)
    rows = np.arange(len(pairs))
    mirrored = pairs.points[:, 0].copy()
    mirrored[rows, axis] *= -1.0
    assert np.allclose(pairs.points[:, 1], mirrored, atol=1e-12)
    assert np.allclose(pairs.normals[:, 1], -pairs.normals[:, 0], atol=1e-12)
    # Exactly opposite faces: still pairs without friction.
    assert len(antipodal_pairs(mesh, 0.0, OPENING, samples=300, seed=3)) == len(pairs)


def test_the_cones_decide_on_a_tetrahedron():
    mesh = tetrahedron()  # every exit face is 70.5 degrees off the ray
    assert len(antipodal_pairs(mesh, MU, OPENING, samples=100)) == 0
    steep = antipodal_pairs(mesh, 3.0, OPENING, samples=100)  # atan 3 = 71.6 degrees
    assert len(steep) > 50
    assert np.allclose(cone_angles(steep)[:, 1], np.degrees(np.arccos(1 / 3)), atol=1e-6)


def test_the_opening_decides_on_a_box():
    wide = antipodal_pairs(box_mesh(), MU, 0.12, samples=200)
    narrow = antipodal_pairs(box_mesh(), MU, 0.04, samples=200)
    assert np.allclose(np.sort(np.unique(np.round(wide.widths, 9))), [0.03, 0.05, 0.1])
    assert np.allclose(np.unique(np.round(narrow.widths, 9)), [0.03])


def test_a_seed_gives_the_same_pairs_and_another_seed_others():
    mesh = cylinder_mesh()
    a, b = (antipodal_pairs(mesh, MU, OPENING, samples=120, seed=7) for _ in range(2))
    for name in ("points", "normals", "faces", "references"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    c = antipodal_pairs(mesh, MU, OPENING, samples=120, seed=8)
    assert not np.array_equal(a.points[:5], c.points[:5])


@pytest.mark.parametrize("make", [box_mesh, cylinder_mesh])
@pytest.mark.parametrize("seed", [0, 1])
def test_a_rigidly_moved_mesh_gives_the_moved_pairs_and_postures(make, seed):
    mesh = make()
    rotation = Rotation.random(random_state=seed).as_matrix()
    offset = np.array([0.4, -0.3, 0.2])
    pairs = antipodal_pairs(mesh, MU, OPENING, samples=150, seed=seed)
    there = antipodal_pairs(moved(mesh, rotation, offset), MU, OPENING, samples=150,
                            seed=seed)
    assert len(there) == len(pairs) > 0 and np.array_equal(there.faces, pairs.faces)
    assert np.allclose(there.points, pairs.points @ rotation.T + offset, atol=1e-12)
    assert np.allclose(there.normals, pairs.normals @ rotation.T, atol=1e-12)
    assert np.allclose(there.references, pairs.references @ rotation.T, atol=1e-9)
    for p, q in zip(antipodal_postures(pairs), antipodal_postures(there), strict=True):
        assert np.allclose(q.position, p.position @ rotation.T + offset, atol=1e-12)
        assert np.allclose(q.approach, p.approach @ rotation.T, atol=1e-9)
        assert np.allclose(q.closing, p.closing @ rotation.T, atol=1e-12)


def test_bad_input_names_the_argument():
    mesh = box_mesh()
    for kwargs, name in (({"mu": -0.1}, "mu"), ({"mu": "x"}, "mu"),
                         ({"max_opening": 0.0}, "max_opening"), ({"samples": 0}, "samples"),
                         ({"seed": -1}, "seed"), ({"mesh": np.zeros((3, 3))}, "mesh")):
        arguments = {"mesh": mesh, "mu": MU, "max_opening": OPENING, **kwargs}
        with pytest.raises(ValueError, match=f"^{name}"):
            antipodal_pairs(**arguments)
    pairs = antipodal_pairs(mesh, MU, OPENING, samples=10)
    with pytest.raises(ValueError, match="^approaches"):
        antipodal_postures(pairs, 0)


# -- postures ----------------------------------------------------------------------------


@pytest.mark.parametrize("approaches", [8, 3])
def test_postures_turn_evenly_about_the_closing_line(approaches):
    pairs = antipodal_pairs(cylinder_mesh(), MU, OPENING, samples=40, seed=2)
    postures = antipodal_postures(pairs, approaches)
    assert len(postures) == approaches * len(pairs)
    step = 2 * np.pi / approaches
    for i in range(len(pairs)):
        own = postures[i * approaches:(i + 1) * approaches]
        first = own[0]
        assert np.allclose(first.approach, pairs.references[i])
        for k, p in enumerate(own):
            assert (p.segment_id, p.surface, p.approach_axis, p.closing_axis) == (
                -1, ANTIPODAL, -1, -1)
            assert p.partner_id is None and p.height == 0.0
            assert np.array_equal(p.curvatures, np.zeros(2))
            # Finger 1 on the sampled point (+closing), finger 2 on the opposite one.
            assert np.allclose(p.position + p.half_width * p.closing, pairs.points[i, 0])
            assert np.allclose(p.position - p.half_width * p.closing, pairs.points[i, 1])
            assert abs(p.approach @ p.closing) < 1e-12
            assert np.linalg.norm(p.approach) == pytest.approx(1.0)
            turn = np.arctan2(np.cross(first.approach, p.approach) @ p.closing,
                              first.approach @ p.approach)
            assert np.mod(turn - k * step + 1e-9, 2 * np.pi) == pytest.approx(1e-9, abs=1e-8)


def test_only_opposite_approaches_share_their_pads():
    """The pads are rectangles: turned about the closing line they press other patches;
    reversing the approach only (k and k + 4 of 8) keeps them, as on the quadrics."""
    pairs = antipodal_pairs(box_mesh(), MU, OPENING, samples=30, seed=1)
    postures = antipodal_postures(pairs, 8)
    keys = [p.geometry_key for p in postures]
    assert len(set(keys)) == 4 * len(pairs)
    for i in range(len(pairs)):
        own = keys[8 * i:8 * i + 8]
        assert [own[k] == own[k + 4] for k in range(4)] == [True] * 4
        assert len(set(own)) == 4
        assert np.array_equal(postures[8 * i].approach, -postures[8 * i + 4].approach)
    assert len({p.geometry_key for p in antipodal_postures(pairs, 3)}) == 3 * len(pairs)


# -- plans -------------------------------------------------------------------------------


def test_the_box_is_best_grasped_across_opposite_faces_near_its_centre():
    surface, _, props, result = planned("box", samples=200, approaches=4)
    ok = [c for c in result.candidates if c.status == "ok"]
    assert ok and [c.index for c in result.ranked] == [
        c.index for c in sorted(ok, key=lambda c: (-result.point_epsilon[c.index], c.index))]
    assert [c.rank for c in result.ranked] == list(range(1, len(ok) + 1))
    best = result.ranked[0]
    pair = best.index // 4
    closing = result.pairs.closing
    assert np.isclose(np.max(np.abs(best.closing)), 1.0)  # along a box axis
    axis = int(np.argmax(np.abs(best.closing)))
    assert np.allclose(np.abs(result.pairs.points[pair][:, axis]), BOX[axis] / 2)
    assert result.pairs.points[pair][0, axis] == pytest.approx(
        -result.pairs.points[pair][1, axis])
    # The closing line passes near the centre: closer than 97 % of the pairs' lines.
    off = np.linalg.norm(np.cross(result.pairs.centers - props.center_of_mass, closing), axis=1)
    assert off[pair] < 0.008 and np.mean(off < off[pair]) < 0.03
    assert result.point_epsilon[best.index] == pytest.approx(np.nanmax(result.point_epsilon))
    # The planner's own candidates, evaluated on the mesh without a quadric patch.
    assert best.surface == ANTIPODAL and best.segment_id == -1 and best.quality is not None
    assert all(c.quadric is None and c.in_contact for c in best.contacts)
    assert best.quality.epsilon.value > 0 and best.opening <= OPENING
    assert np.all(np.isnan(result.point_epsilon[[c.status != "ok"
                                                 for c in result.candidates]]))
    assert {"pairs", "patches", "collision", "quality", "point_epsilon", "total"} <= set(
        result.timings)


def test_a_rigidly_moved_box_gets_the_same_candidates():
    surface, settings, props, result = planned("box", samples=40, approaches=4,
                                               with_support=False)
    rotation, offset = Rotation.random(random_state=5).as_matrix(), np.array([0.3, 0.1, -0.2])
    there = load_surface(moved(box_mesh(), rotation, offset), "m")
    props_there = there.mass_properties(settings.density, settings.bodies, settings.mass,
                                        settings.center_of_mass)
    other = plan_antipodal(there, DEFAULT_GRIPPER, settings, props_there, None, samples=40,
                           approaches=4)
    assert [c.status for c in other.candidates] == [c.status for c in result.candidates]
    assert np.allclose(other.point_epsilon, result.point_epsilon, rtol=1e-9, equal_nan=True)
    assert [c.index for c in other.ranked] == [c.index for c in result.ranked]


def test_a_box_wider_than_the_opening_gives_no_candidates_and_says_so():
    surface = load_surface(box_mesh((0.2, 0.15, 0.12)), "m")
    settings = PlanSettings()
    props = surface.mass_properties(settings.density)
    result = plan_antipodal(surface, DEFAULT_GRIPPER, settings, props,
                            settings.support_plane(surface.points))
    assert result.candidates == [] and result.ranked == [] and len(result.pairs) == 0
    assert result.pairs.points.shape == (0, 2, 3) and result.point_epsilon.shape == (0,)
    assert "no antipodal pair" in result.message and "85 mm" in result.message


def test_a_surface_without_triangles_or_a_quadric_model_is_refused():
    import dataclasses

    surface, settings, props, _ = planned("box", samples=40, approaches=4)
    with pytest.raises(ValueError, match="^settings.contact_model"):
        plan_antipodal(surface, DEFAULT_GRIPPER,
                       dataclasses.replace(settings, contact_model="quadric"), props, None)

    class NoMesh:
        contact_mesh = None

    with pytest.raises(ValueError, match="^surface"):
        plan_antipodal(NoMesh(), DEFAULT_GRIPPER, settings, props, None)  # type: ignore


def test_the_duck_gives_ok_candidates_that_rebuild_for_simulation():
    from softgrasp.simulate.rebuild import grasp_from_candidate

    surface, settings, props, result = planned("duck")
    assert len(result.ranked) >= 5, result.message
    assert np.all(np.diff(result.point_epsilon[[c.index for c in result.ranked]]) <= 1e-12)
    for candidate in result.ranked[:3]:
        grasp = grasp_from_candidate(candidate, surface, DEFAULT_GRIPPER, props, settings)
        assert len(grasp.scene.pads) == 2 and len(grasp.contacts) == 2
        assert grasp.rank == candidate.rank and grasp.index == candidate.index
        assert np.isfinite(grasp.min_grip_force) and grasp.min_grip_force > 0
