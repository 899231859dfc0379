"""Drake hydroelastic slip tests against the Winkler contact and the soft cone.

Skipped when pydrake is not installed (the optional extra ``drake``). Coarse settings: a
few seconds per test.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys

import numpy as np
import pytest
import trimesh

pytest.importorskip("pydrake.all", reason="pydrake is the optional extra 'drake': "
                    "pip install 'softgrasp[drake]'")

from softgrasp.contact import Pad, quadric_contact_patch  # noqa: E402
from softgrasp.gripper import DEFAULT_GRIPPER  # noqa: E402
from softgrasp.planner import plan  # noqa: E402
from softgrasp.quality import Contact  # noqa: E402
from softgrasp.simulate import GraspScene, PadSpec, grasp_from_candidate  # noqa: E402
from softgrasp.simulate.drake_engine import run_drake_tests  # noqa: E402
from softgrasp.simulate.drake_model import (  # noqa: E402
    DrakeSettings,
    DrakeUnavailable,
    import_pydrake,
    limit_load,
)
from softgrasp.simulate.drake_rig import DrakeRig  # noqa: E402
from softgrasp.simulate.rebuild import PlannedGrasp  # noqa: E402
from softgrasp.surface import load_surface  # noqa: E402

G = 9.80665
AXES = np.array([0.040, 0.030, 0.050])  # the ellipsoid, m
MU, MASS, DEPTH = 0.5, 0.2, 0.002
COARSE = DrakeSettings(time_step=2e-3, settle_time=0.04, gravity_time=0.06, hold_time=0.12,
                       ramp_time=0.4)


def ellipsoid_grasp(en_scale: float = 1.0) -> PlannedGrasp:
    """The 40/30/50 mm ellipsoid pinched along x by the default pads, pressed 2 mm; the
    weight along -z, so the grip holds it by friction alone (``m g / (2 mu)`` per pad).
    ``en_scale`` multiplies the planned e_n (which Drake must not read)."""
    mesh = trimesh.creation.icosphere(subdivisions=5)
    mesh.vertices *= AXES
    surface = load_surface(mesh, "m")
    quadric = np.r_[1.0 / AXES**2, 0, 0, 0, 0, 0, 0, -1.0]
    g = DEFAULT_GRIPPER
    pads, contacts = [], []
    for side in (1.0, -1.0):
        normal = np.array([-side, 0.0, 0.0])
        across = np.array([0.0, 1.0, 0.0])
        patch = quadric_contact_patch(quadric, Pad(np.array([side * 0.06, 0, 0]), normal,
                                                   across, g.pad_width, g.pad_height),
                                      DEPTH, 128)
        en = float(patch.eccentricity) * en_scale
        point = np.asarray(patch.center_of_pressure, dtype=float)
        pads.append(PadSpec(np.array([side * (AXES[0] - DEPTH), 0, 0]), normal, across,
                            g.pad_width, g.pad_height, g.pad_thickness, MU, en, point))
        contacts.append(Contact(point, normal, MU, en, "soft"))
    inertia = MASS / 5 * np.diag([AXES[1]**2 + AXES[2]**2, AXES[0]**2 + AXES[2]**2,
                                  AXES[0]**2 + AXES[1]**2])
    scene = GraspScene(MASS, np.zeros(3), inertia, np.array([0.0, 0.0, -1.0]), tuple(pads),
                       float(AXES.max()), label="ellipsoid")
    return PlannedGrasp(scene, tuple(contacts), MASS * G / (2 * MU), math.nan, 1e-3, 30, 1,
                        0, "ellipsoid", "m", (), surface=surface, gripper=g)


@pytest.fixture(scope="module")
def grasp():
    return ellipsoid_grasp()


def test_the_contact_surface_integrates_to_the_winkler_en(grasp):
    # The static check: a compliant box pressed 2 mm into the rigid ellipsoid
    # carries the Winkler force with the Winkler e_n (0.03 % measured there).
    force = 5.0
    rig = DrakeRig(grasp, force, DrakeSettings(settle_time=0.1))
    rig.reset(force)
    surfaces = rig.surfaces()
    for pad, found, planned in zip(rig.pads, surfaces, grasp.contacts, strict=True):
        assert found["normal_force"] == pytest.approx(force, rel=2e-3)
        assert found["en"] == pytest.approx(pad.winkler_en, rel=2e-3)  # the same mesh
        assert found["en"] == pytest.approx(planned.en, rel=5e-3)  # the exact quadric
        # Friction acts on the curved surface: its pressure integral exceeds the force.
        assert 1.005 < found["pressure_integral"] / found["normal_force"] < 1.05
    assert np.allclose(rig.travel(), 0.0, atol=0.02 * DEPTH)  # pressed to the plan's depth
    assert np.allclose(rig.read().normal_forces, force, rtol=2e-3)


def test_torsion_and_grip_agree_with_the_soft_cone(grasp):
    torsion, grip = run_drake_tests(grasp, ("torsion", "grip"), 5.0, COARSE)
    assert torsion.outcome == "slipped" and grip.outcome == "slipped"
    # Friction on the curved patch resists a little more than F mu (e_n1 + e_n2), and the
    # prediction redone on Drake's own surface accounts for it.
    assert 1.005 < torsion.ratio < 1.04
    assert torsion.simulated == pytest.approx(torsion.details["predicted_on_drake_surface"],
                                              rel=5e-3)
    assert grip.ratio == pytest.approx(1.0, abs=0.03)
    assert grip.simulated == pytest.approx(grip.details["predicted_on_drake_surface"],
                                           rel=0.01)
    for test in (torsion, grip):
        # Drake's value is the exact Coulomb limit of its own contact surface.
        assert test.simulated == pytest.approx(test.details["predicted_by_limit_surface"],
                                               rel=0.01)
    # For pure torsion the soft cone is exact on the plan's own (Winkler) patch.
    assert torsion.details["predicted_by_winkler_limit"] == pytest.approx(
        torsion.predicted, rel=5e-3)
    assert grip.held_at_1_1 is True and grip.slipped_at_0_9 is True
    for test in (torsion, grip):
        assert test.details["engine"] == "drake"
        json.dumps(test.to_dict())  # the JSON contract of the MuJoCo tests


def test_nothing_reads_the_planned_en():
    # Doubling the planned e_n doubles the prediction; the ramp is kept the same (half the
    # overshoot), so Drake's run is identical to the last bit.
    runs = []
    for scale, overshoot in ((1.0, 4.0), (2.0, 2.0)):
        settings = dataclasses.replace(COARSE, ramp_overshoot=overshoot)
        (test,) = run_drake_tests(ellipsoid_grasp(scale), ("torsion",), 5.0, settings)
        runs.append(test)
    assert runs[1].predicted == pytest.approx(2 * runs[0].predicted, rel=1e-12)
    assert runs[1].simulated == runs[0].simulated
    assert math.isfinite(runs[0].simulated)


def test_a_planned_box_grasp_holds_as_predicted():
    result = plan("box")
    candidate = result.ranked[0]
    grasp = grasp_from_candidate(candidate, result.surface, result.gripper, result.object,
                                 result.settings, "probe")
    (torsion,) = run_drake_tests(grasp, ("torsion",), 2 * grasp.min_grip_force, COARSE)
    # A flat face under the whole pad: the Winkler bed, with the pad's sharp edges.
    assert torsion.ratio == pytest.approx(1.0, abs=0.02)
    assert torsion.details["drake_en_m"] == pytest.approx(
        [c.en for c in candidate.contacts], rel=5e-3)


def test_the_exact_limit_of_a_uniform_disk():
    # Two pads, each a uniform disk of radius 10 mm carrying 1 N along -/+x, mu 0.5: the
    # limits of pure sliding (2 mu) and of pure torsion (2 mu e_n, e_n = 2R/3) are the
    # soft cone's; combined, the true limit lies inside its ellipse (Goyal et al.).
    r = 0.01
    xy = np.stack(np.meshgrid(np.linspace(-r, r, 61), np.linspace(-r, r, 61)), -1)
    xy = xy.reshape(-1, 2)[np.hypot(*xy.reshape(-1, 2).T) <= r]
    surfaces = []
    for side in (1.0, -1.0):
        points = np.c_[np.full(len(xy), side * 0.02), xy]
        normals = np.tile([-side, 0.0, 0.0], (len(xy), 1))
        surfaces.append({"samples": (points, np.full(len(xy), 1.0 / len(xy)), normals)})
    c = np.array([1.0, 0.0, 0.0])
    en = float(np.mean(np.hypot(*xy.T)))
    assert en == pytest.approx(2 * r / 3, rel=0.01)
    assert limit_load(surfaces, 0.5, np.r_[0, 0, 1.0, 0, 0, 0], np.zeros(3), c) == \
        pytest.approx(1.0, rel=1e-4)
    assert limit_load(surfaces, 0.5, np.r_[0, 0, 0, c], np.zeros(3), c) == \
        pytest.approx(en, rel=1e-3)
    both = limit_load(surfaces, 0.5, np.r_[0, 0, 1.0, c * en], np.zeros(3), c)
    assert 0.6 < both < 1 / math.sqrt(2)  # the soft cone's ellipse: 1/sqrt(2)
    assert limit_load(surfaces, 0.5, np.r_[c, 0, 0, 0], np.zeros(3), c) == math.inf


def test_bad_input_is_an_error_that_names_it(grasp):
    with pytest.raises(ValueError, match="test: must be one of"):
        run_drake_tests(grasp, ("spin",), 5.0)
    with pytest.raises(ValueError, match="grip_force: must be a positive number"):
        run_drake_tests(grasp, ("torsion",), -1.0)
    with pytest.raises(ValueError, match="time_step: must be a positive number"):
        DrakeSettings(time_step=0.0)
    with pytest.raises(ValueError, match="slip_speed: must be at least ten times"):
        DrakeSettings(slip_speed=1e-5)
    with pytest.raises(ValueError, match="pad_thickness: must exceed twice the press"):
        DrakeRig(grasp, 5.0, DrakeSettings(pad_thickness=0.003))
    bare = dataclasses.replace(grasp, surface=None)
    with pytest.raises(ValueError, match="needs the planned object and gripper"):
        run_drake_tests(bare, ("torsion",), 5.0)
    away = dataclasses.replace(grasp.scene, pads=tuple(
        dataclasses.replace(p, face_center=p.face_center + np.array([0, 0.2, 0]))
        for p in grasp.scene.pads))
    with pytest.raises(ValueError, match="pad 1: its Winkler patch on the mesh is empty"):
        DrakeRig(dataclasses.replace(grasp, scene=away), 5.0)


def test_without_pydrake_the_error_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pydrake.all", None)
    with pytest.raises(DrakeUnavailable, match=r"pip install 'softgrasp\[drake\]'"):
        import_pydrake()
    assert issubclass(DrakeUnavailable, ImportError)
