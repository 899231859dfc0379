"""The collision rule judges geometry, not region labels; the support plane and gravity."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from softgrasp.cli import main
from softgrasp.gripper import DEFAULT_GRIPPER, gripper_boxes
from softgrasp.plan_json import plan_to_dict
from softgrasp.planner import PlanSettings, check_gripper, plan
from softgrasp.planner.collide import below_support
from softgrasp.surface import MeshCollider, load_mesh

DEPTH = DEFAULT_GRIPPER.press_depth


def plate(size=0.05, z=0.0, cells=8):
    """A flat square of triangles in the plane z, facing +z."""
    grid = trimesh.creation.box([size, size, 1e-9]).subdivide_to_size(size / cells)
    grid.update_faces(grid.face_normals[:, 2] > 0.5)
    grid.remove_unreferenced_vertices()
    return trimesh.Trimesh(grid.vertices + [0, 0, z], grid.faces, process=False)


def boxes_pressing_down(face_z):
    """The gripper closing along z with pad 1's face at ``face_z`` above the origin (the
    plate at z = 0 pushes into it when face_z < 0), pad 2 far below."""
    return gripper_boxes(DEFAULT_GRIPPER, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0],
                         [face_z, -0.08])


def test_a_pad_pressing_a_surface_does_not_collide_whatever_region_it_is():
    collider = MeshCollider(plate())
    pressed = check_gripper(collider, boxes_pressing_down(-DEPTH), DEPTH, 0.5 * DEPTH)
    assert not pressed.collided, pressed.parts
    # Pressed 2.5 times as deep, the surface reaches past the press: the pad collides.
    deep = check_gripper(collider, boxes_pressing_down(-2.5 * DEPTH), DEPTH, 0.5 * DEPTH)
    assert deep.collided and deep.parts == ("pad1",)


def test_fingers_and_palm_collide_with_any_surface():
    # A wall standing where finger 1 runs back toward the palm, clear of the pad.
    wall = trimesh.creation.box([0.01, 0.03, 0.03])
    wall.apply_translation([-0.03, 0.0, 0.015])
    collider = MeshCollider(trimesh.util.concatenate([plate(), wall]))
    report = check_gripper(collider, boxes_pressing_down(-DEPTH), DEPTH, 0.5 * DEPTH)
    assert report.collided and "finger1" in report.parts and "pad1" not in report.parts


def test_a_seam_under_the_pads_is_not_a_collision():
    """Two half-spheroids of different heights meet at the equator: two regions, and the
    pads of side grasps straddle the seam. The old label rule rejected every one."""
    sphere = trimesh.creation.icosphere(subdivisions=4)
    v = sphere.vertices * 30.0
    v[:, 2] *= np.where(v[:, 2] > 0, 40.0 / 30.0, 1.0)
    lemon = trimesh.Trimesh(v, sphere.faces, process=False)
    result = plan(lemon, units="mm", settings=PlanSettings(support="none"))
    assert len([s for s in result.segmentation.by_type("ellipsoid") if s.level == 0]) == 2
    straddling = [c for c in result.candidates if abs(c.closing[2]) < 0.1
                  and abs(c.position[2]) < 0.005 and c.status not in ("too_wide",
                                                                       "too_sharp")]
    assert straddling and all(c.status == "ok" for c in straddling), [
        (c.index, c.status, c.reason) for c in straddling]


def test_support_plane_below_the_object_blocks_grasps_from_below():
    box = trimesh.creation.box([0.03, 0.03, 0.03])
    boxes = gripper_boxes(DEFAULT_GRIPPER, [0.0, 0.0, 0.0], [0.0, 0.0, 1.0],
                          [1.0, 0.0, 0.0], [0.014, -0.014])  # approaching from below
    table = np.array([0.0, 0.0, 1.0, 0.015])  # z = -0.015, the box's underside
    assert below_support(boxes, table)
    from_above = gripper_boxes(DEFAULT_GRIPPER, [0.0, 0.0, 0.05], [0.0, 0.0, -1.0],
                               [1.0, 0.0, 0.0], [0.014, -0.014])
    assert not below_support(from_above, table)
    report = check_gripper(MeshCollider(box), boxes, DEPTH, 0.5 * DEPTH, table)
    assert report.collided and "support" in report.parts


def test_auto_support_follows_gravity_and_no_best_grasp_comes_from_below():
    ellipsoid = trimesh.creation.icosphere(subdivisions=3)
    ellipsoid.vertices[:] *= [25.0, 20.0, 30.0]
    settings = PlanSettings()
    plane = settings.support_plane(ellipsoid.vertices * 1e-3)
    assert np.allclose(plane, [0, 0, 1, 0.030])
    sideways = PlanSettings(gravity=[0.0, -1.0, 0.0]).support_plane(ellipsoid.vertices * 1e-3)
    assert np.allclose(sideways, [0, 1, 0, 0.020])
    result = plan(ellipsoid, units="mm")
    assert result.ranked and all(c.approach[2] < 0.9 for c in result.ranked)
    blocked = [c for c in result.candidates if "support" in c.collision_parts]
    assert blocked and all("support plane" in c.reason for c in blocked)
    paper = plan(result.segmentation, settings=PlanSettings(support="none"))
    assert paper.support is None and paper.counts()["ok"] > result.counts()["ok"]


def test_support_and_gravity_reach_the_json_and_the_command_line(tmp_path):
    path = tmp_path / "ball.stl"
    trimesh.creation.icosphere(subdivisions=3, radius=20.0).export(path)
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "--units", "mm", "--gravity", "0", "-1", "0",
                 "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["gravity"] == pytest.approx([0.0, -1.0, 0.0])
    assert data["support"]["mode"] == "auto"
    assert data["support"]["plane"] == pytest.approx([0.0, 1.0, 0.0, 20.0], abs=1e-6)
    assert main(["plan", str(path), "--units", "mm", "--support", "0 0 2 10", "--json",
                 str(out), "--force", "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["support"] == {"mode": "plane", "plane": pytest.approx([0, 0, 1, 5.0])}
    assert main(["plan", str(path), "--support", "table", "--quiet"]) == 2
    with pytest.raises(ValueError, match="support"):
        PlanSettings(support=(0.0, 0.0, 0.0, 1.0))


def test_plan_json_of_a_surface_with_no_table():
    result = plan(load_mesh(trimesh.creation.icosphere(radius=20.0), "mm"),
                  settings=PlanSettings(support="none"))
    assert plan_to_dict(result)["support"] == {"mode": "none", "plane": None}
