"""Honest mass properties of meshes as they come: winding, open bodies, several bodies,
stray pieces, and the user's own mass and centre."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from softgrasp.cli import main
from softgrasp.objects import builtin_object
from softgrasp.planner import PlanSettings, plan
from softgrasp.segmentation import decompose
from softgrasp.surface import bodies as bodies_module
from softgrasp.surface import load_mesh
from softgrasp.surface.orientation import repair_orientation

SEMI = np.array([25.0, 18.0, 14.0])  # mm
FLOATING = PlanSettings(support="none")


def ellipsoid(subdivisions=3):
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    return trimesh.Trimesh(sphere.vertices * SEMI, sphere.faces, process=False)


def scrambled(mesh, share=0.5, seed=0):
    faces = mesh.faces.copy()
    flip = np.random.default_rng(seed).random(len(faces)) < share
    faces[flip] = faces[flip][:, ::-1]
    return trimesh.Trimesh(mesh.vertices, faces, process=False), int(flip.sum())


def test_mixed_winding_is_repaired_and_reported():
    clean = ellipsoid()
    mixed, flipped = scrambled(clean)
    assert abs(mixed.volume) < 0.1 * clean.volume  # what the physics would have used
    surface = load_mesh(mixed, units="mm")
    assert surface.orientation.rewound_faces == flipped
    assert np.array_equal(surface.mesh.faces, clean.faces)
    assert surface.summary()["rewound_faces"] == flipped
    assert f"{flipped} faces re-wound" in surface.describe()
    props = surface.mass_properties(1000.0)
    assert props.volume == pytest.approx(clean.volume * 1e-9, rel=1e-12)


def test_a_plan_on_mixed_winding_equals_the_plan_on_the_clean_mesh():
    clean, mixed = (plan(load_mesh(m, units="mm"), settings=FLOATING)
                    for m in (ellipsoid(), scrambled(ellipsoid())[0]))
    assert clean.object.mass == pytest.approx(mixed.object.mass, rel=1e-12)
    forces = [[c.quality.min_grip_force.value for c in r.ranked] for r in (clean, mixed)]
    assert forces[0] and np.allclose(forces[0], forces[1], rtol=1e-9)


def test_an_inside_out_body_is_turned_and_counted():
    outward = trimesh.creation.box((40.0, 30.0, 20.0))
    inside_out = outward.copy()
    inside_out.invert()
    assert inside_out.volume < 0
    surface = load_mesh(inside_out, units="mm")
    assert surface.orientation.inverted_bodies == 1
    assert surface.orientation.rewound_faces == 12
    assert surface.mesh.volume == pytest.approx(outward.volume * 1e-9)
    assert np.allclose(surface.mesh.face_normals, outward.face_normals)


def test_orientation_repair_leaves_a_flat_sheet_and_consistent_meshes_alone():
    sheet = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]],
                            [[0, 1, 2], [2, 1, 3]], process=False)
    assert repair_orientation(sheet).rewound_faces == 0
    box = trimesh.creation.box()
    before = box.faces.copy()
    repair = repair_orientation(box)
    assert not repair.changed and np.array_equal(box.faces, before)


def test_an_open_body_has_its_holes_filled_and_says_so():
    cut = ellipsoid(subdivisions=4)
    cut.update_faces(cut.triangles_center[:, 2] < 7.0)
    cut.remove_unreferenced_vertices()
    props = load_mesh(cut, units="mm").mass_properties(1000.0)
    # The solid of an ellipsoid below z = h: pi a b (h - h^3 / 3c^2 + 2c / 3), with h the
    # mean height of the (jagged) rim.
    a, b, c = SEMI
    rim = trimesh.grouping.group_rows(cut.edges_sorted, require_count=1)
    h = float(cut.vertices[np.unique(cut.edges_sorted[rim]), 2].mean())
    exact = math.pi * a * b * (h - h ** 3 / (3 * c * c) + 2 * c / 3) * 1e-9
    assert props.volume == pytest.approx(exact, rel=0.01)
    assert props.center_source == "filled" and props.mass_source == "filled"
    assert props.center_of_mass[2] < 0  # the missing cap was on top
    assert any("holes filled" in note for note in props.notes)


def test_an_open_body_that_cannot_be_closed_uses_its_hull_and_says_so(monkeypatch):
    cut = ellipsoid()
    cut.update_faces(cut.triangles_center[:, 2] < 7.0)
    monkeypatch.setattr(bodies_module.trimesh.repair, "fill_holes", lambda mesh, **kw: False)
    props = load_mesh(cut, units="mm").mass_properties(1000.0)
    assert props.center_source == "convex_hull" and props.mass_source == "convex_hull"
    assert any("convex hull stands in" in note and "give the mass" in note
               for note in props.notes)


def test_a_flat_sheet_has_no_mass_and_its_area_centroid():
    sheet = trimesh.Trimesh([[0, 0, 0], [10, 0, 0], [0, 10, 0], [10, 10, 0]],
                            [[0, 1, 2], [2, 1, 3]], process=False)
    props = load_mesh(sheet, units="mm").mass_properties(1000.0)
    assert props.center_source == "surface" and props.mass_source == "none"
    assert props.mass == 0.0
    assert np.allclose(props.center_of_mass, [0.005, 0.005, 0.0])
    assert any("no volume" in note for note in props.notes)


def test_the_mug_handle_is_counted_as_solid_not_the_convex_hull():
    mesh = load_mesh(builtin_object("mug"), units="mm").mesh
    cup, handle = sorted(mesh.split(only_watertight=False), key=lambda m: -len(m.faces))
    assert cup.is_watertight and not handle.is_watertight
    props = load_mesh(builtin_object("mug"), units="mm").mass_properties(1000.0)
    # The cup alone is 218.3 cm^3 and the handle a closed-up tube of 9.0 cm^3 minus the
    # part inside the cup wall; the hull would be 628 cm^3.
    assert cup.volume < props.volume < cup.volume + 9.1e-6  # m^3
    assert props.volume < 0.4 * mesh.convex_hull.volume
    assert props.bodies == props.bodies_used == 2


def test_overlapping_bodies_are_a_union_counted_once():
    r, d = 10.0, 10.0  # two spheres of radius r, centres d apart: lens volume known
    a = trimesh.creation.icosphere(subdivisions=5, radius=r)
    b = a.copy()
    b.apply_translation([d, 0, 0])
    props = load_mesh(trimesh.util.concatenate([a, b]), units="mm").mass_properties(1000.0)
    lens = math.pi * (4 * r + d) * (2 * r - d) ** 2 / 12
    exact = (2 * a.volume - lens) * 1e-9  # the mesh's own sphere, not the ideal one
    assert props.center_source == "union"
    assert props.volume == pytest.approx(exact, rel=2e-3)
    assert props.center_of_mass == pytest.approx([d / 2 * 1e-3, 0, 0], abs=1e-7)


def stray_triangle_scene():
    box = trimesh.creation.box((40.0, 30.0, 20.0))
    stray = trimesh.Trimesh([[3000, 0, 0], [3001, 0, 0], [3000, 1, 0]], [[0, 1, 2]])
    return box, trimesh.util.concatenate([box, stray])


def two_boxes_scene():
    box = trimesh.creation.box((40.0, 30.0, 20.0))
    other = trimesh.creation.box((10.0, 10.0, 10.0))
    other.apply_translation([200.0, 0.0, 0.0])  # apart, and 8 % of the area: not stray
    return box, trimesh.util.concatenate([box, other])


def test_a_stray_triangle_is_dropped_on_loading_and_reported():
    box, scene = stray_triangle_scene()
    surface = load_mesh(scene, units="mm")
    assert len(surface.mesh.faces) == len(box.faces)
    assert surface.summary()["dropped_stray_faces"] == 1
    assert "1 faces of stray pieces dropped" in surface.describe()
    alone = load_mesh(box, units="mm").mass_properties(1000.0)
    props = surface.mass_properties(1000.0)
    assert props.torque_scale == pytest.approx(alone.torque_scale)
    assert props.mass == pytest.approx(alone.mass)
    # Nor does the speck set the default threshold (it scales with the object's size).
    assert decompose(surface).threshold == pytest.approx(
        decompose(load_mesh(box, units="mm")).threshold)


def test_a_second_body_apart_is_left_out_of_the_mass_and_reported():
    box, scene = two_boxes_scene()
    surface = load_mesh(scene, units="mm")
    assert surface.dropped_stray == 0  # too large to be a speck: kept in the surface
    alone = load_mesh(box, units="mm").mass_properties(1000.0)
    props = surface.mass_properties(1000.0)
    assert (props.bodies, props.bodies_used) == (2, 1)
    assert props.torque_scale == pytest.approx(alone.torque_scale)
    assert props.mass == pytest.approx(alone.mass)
    assert any("1 of 2 bodies (12 faces)" in note for note in props.notes)
    everything = surface.mass_properties(1000.0, bodies="all")
    assert everything.bodies_used == 2 and everything.mass == pytest.approx(0.025)
    assert everything.torque_scale > 0.15


def test_the_plan_json_says_where_mass_and_centre_came_from(tmp_path, capsys):
    _, scene = two_boxes_scene()
    path = tmp_path / "two_boxes.stl"
    scene.export(path)
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "--units", "mm", "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    obj = data["object"]
    assert obj["center_source"] == "volume" and obj["mass_source"] == "volume"
    assert (obj["bodies"], obj["bodies_used"]) == (2, 1)
    assert obj["mass"] == pytest.approx(0.024, rel=1e-9)  # 24 cm^3 of water
    assert any("left out of its mass" in w for w in data["warnings"])
    assert main(["plan", str(path), "--units", "mm", "--json", str(out), "--force",
                 "--quiet", "--mass", "0.3", "--com", "1", "2", "3"]) == 0
    data = json.loads(out.read_text())
    obj = data["object"]
    assert obj["mass"] == pytest.approx(0.3) and obj["mass_source"] == "given"
    assert obj["center_source"] == "given"
    assert obj["center_of_mass"] == pytest.approx([1.0, 2.0, 3.0])  # input units, mm
    assert main(["plan", str(path), "--units", "mm", "--mass", "-1", "--quiet"]) == 2
    assert "mass" in capsys.readouterr().err


def test_a_given_mass_scales_the_grip_force():
    surface = load_mesh(ellipsoid(), units="mm")
    base = plan(surface, settings=FLOATING)
    heavy = plan(surface, settings=PlanSettings(support="none", mass=10 * base.object.mass))
    for light, weighty in zip(base.ranked, heavy.ranked, strict=True):
        assert weighty.quality.min_grip_force.value == pytest.approx(
            10 * light.quality.min_grip_force.value, rel=1e-3)
