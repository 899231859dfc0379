"""Real objects at defaults: the household set plans, never from under the table, and the
result moves with the mesh."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from softgrasp.objects import builtin_object
from softgrasp.objects.household import household_names
from softgrasp.planner import PlanSettings, plan
from softgrasp.surface import load_mesh
from tests.test_golden import golden_document

REAL = [*household_names(), "pybullet_duck"]


def test_most_household_objects_get_a_grasp_and_none_from_below():
    """At least 85 % of the set gets an ok grasp at the defaults, with the table under the
    object (support auto): the best grasp's palm is never under the object."""
    planned = {}
    for name in REAL:
        document = golden_document(name)
        best = next((c for c in document["candidates"] if c["rank"] == 1), None)
        planned[name] = best
        if best is not None:
            assert best["approach"][2] < 0.5, (name, best["approach"])
            assert "support" not in best["collision_parts"]
    missing = [name for name, best in planned.items() if best is None]
    assert len(missing) <= 0.15 * len(REAL), f"no ok grasp: {missing}"


def moved_plan(name: str, seed: int):
    mesh = builtin_object(name)
    rotation = Rotation.random(random_state=seed).as_matrix()
    offset = np.random.default_rng(seed).uniform(-300.0, 300.0, 3)
    moved = trimesh.Trimesh(mesh.vertices @ rotation.T + offset, mesh.faces, process=False)
    gravity = rotation @ np.array([0.0, 0.0, -1.0])
    return (plan(load_mesh(mesh, "mm")),
            plan(load_mesh(moved, "mm"), settings=PlanSettings(gravity=gravity)), rotation)


@pytest.mark.parametrize("name", ["box", "milk_carton", "can", "lemon", "mug",
                                  "pybullet_duck"])
def test_a_rigid_motion_moves_the_grasps_with_the_mesh(name):
    """Turned and moved (gravity turned with it, so the table stays under it), the mesh
    gives the same grasps: counts within a few percent, the best epsilon within 1 %."""
    original, moved, rotation = moved_plan(name, seed=2)
    a, b = original.counts()["ok"], moved.counts()["ok"]
    assert abs(a - b) <= max(1, 0.05 * a), (a, b)
    assert moved.ranked and original.ranked
    best, best_moved = original.ranked[0], moved.ranked[0]
    assert best_moved.quality.epsilon.value == pytest.approx(best.quality.epsilon.value,
                                                             rel=1e-2)
    # The moved best is one of the original's grasps, turned with the mesh, with the same
    # epsilon (symmetric objects have several equally good grasps: any may come first).
    twins = [c for c in original.ranked
             if rotation @ c.approach @ best_moved.approach > 0.99
             and abs(rotation @ c.closing @ best_moved.closing) > 0.99]
    assert any(c.quality.epsilon.value == pytest.approx(best_moved.quality.epsilon.value,
                                                        rel=1e-2) for c in twins)


def lying_cylinder(turn_degrees: float = 11.25):
    """A 16-sided rod (radius 15 mm, 80 mm long) lying along y, turned about its axis so
    that no vertex is on top: its round frame, fixed by a vertex, points nowhere useful."""
    rod = trimesh.creation.cylinder(radius=15.0, height=80.0, sections=16)
    rod.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    rod.apply_transform(trimesh.transformations.rotation_matrix(np.radians(turn_degrees),
                                                                [0, 1, 0]))
    return rod


@pytest.mark.parametrize("gravity", [(0.0, 0.0, -1.0), (-1.0, 0.0, 0.0)])
def test_a_round_rod_on_a_table_is_grasped_from_above(gravity):
    result = plan(load_mesh(lying_cylinder(), "mm"), settings=PlanSettings(gravity=gravity))
    down = np.asarray(gravity)
    ok = [c for c in result.candidates if c.status == "ok"]
    assert any(c.approach @ down > 0.99 for c in ok), "a top grasp, along gravity"
    # The cylinder's postures lie along gravity or across it: none at a slant.
    on_rod = [c for c in result.candidates if c.surface == "elliptic_cylinder"]
    assert on_rod
    for c in on_rod:
        assert min(abs(c.approach @ down), 1 - abs(c.approach @ down)) < 1e-6
