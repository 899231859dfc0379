"""The lift-and-shake execution test (issue 16): close, lift, hold, shake; did it hold?

Against the closed form of a flat pinch (the squeeze that carries ``m (g + a)``), invariance
under a rigid motion of the whole scene, the trajectory's continuity, the settings file,
and the command line's JSON contract. Each simulated trial takes well under a second.
Skipped when MuJoCo is not installed (the optional extra ``sim``).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

pytest.importorskip("mujoco", reason="MuJoCo is the optional extra 'sim': "
                    "pip install 'softgrasp[sim]'")

from softgrasp.cli import main  # noqa: E402
from softgrasp.outputs import write_json  # noqa: E402
from softgrasp.plan_json import plan_to_dict  # noqa: E402
from softgrasp.planner import PlanSettings, plan  # noqa: E402
from softgrasp.quality import Contact  # noqa: E402
from softgrasp.simulate import GraspScene, PadSpec, simulate_plan  # noqa: E402
from softgrasp.simulate.lift import (  # noqa: E402
    LIFT_PHASES,
    LiftSettings,
    hand_target,
    lift_settings,
    lift_test,
    load_lift_settings,
)
from softgrasp.simulate.rebuild import PlannedGrasp  # noqa: E402
from softgrasp.surface import load_surface  # noqa: E402

MU, MASS, G = 0.5, 0.1, 9.80665
QUIET = {"shake_translation": 0.0, "shake_rotation": 0.0}


def pinch(rotation=None, shift=None) -> PlannedGrasp:
    """A 6 cm cube of 100 g squeezed across x by two 2 cm pads, gravity along -z; the
    whole scene (mesh, pads, gravity) turned by ``rotation`` and moved by ``shift``."""
    rotation = np.eye(3) if rotation is None else rotation
    shift = np.zeros(3) if shift is None else shift
    box = trimesh.creation.box([0.06, 0.06, 0.06])
    box.apply_transform(np.block([[rotation, shift[:, None]], [np.zeros((1, 3)), 1.0]]))
    com = rotation @ np.zeros(3) + shift
    pads, contacts = [], []
    for sign in (1.0, -1.0):
        normal = rotation @ np.array([-sign, 0.0, 0.0])
        point = rotation @ np.array([sign * 0.03, 0.0, 0.0]) + shift
        pads.append(PadSpec(point, normal, rotation @ np.array([0.0, 1.0, 0.0]), 0.02, 0.02,
                            0.006, MU, 0.0077, point))
        contacts.append(Contact(point, normal, MU, 0.0077, "soft"))
    gravity = rotation @ np.array([0.0, 0.0, -1.0])
    scene = GraspScene(MASS, com, MASS * 6e-4 * np.eye(3), gravity, tuple(pads), 0.03,
                       label="lift_pinch")
    return PlannedGrasp(scene, tuple(contacts), MASS * G / (2 * MU), float("nan"), 1e-3, 30,
                        1, 0, "pinch", "m", (), ("mesh", "mesh"), (), load_surface(box, "m"),
                        0.002)


def test_a_box_squeezed_at_twice_its_min_grip_is_lifted_and_shaken_in_hand():
    trial = lift_test(pinch())
    assert trial.success and trial.outcome == "held" and trial.phase is None
    assert trial.grip_force == pytest.approx(2 * MASS * G / (2 * MU))
    assert trial.lifted == pytest.approx(0.1, abs=0.003)  # the hand's rise: it came along
    assert trial.max_translation < 0.005 and trial.max_rotation < 0.0873
    assert trial.simulated_time == pytest.approx(LiftSettings().phase_ends()[-1], abs=2e-3)
    assert trial.details["nodes"] == [64, 64]


@pytest.mark.parametrize("acceleration", [5.0, 1.0])
def test_the_squeeze_that_lifts_is_m_g_plus_a_over_2_mu(acceleration):
    # Two flat pads carry the weight and the inertia of the lift by friction alone.
    needed = (G + acceleration) / G  # as a multiple of min_grip_force = m g / (2 mu)
    grasp = pinch()
    low = lift_test(grasp, LiftSettings(grip_multiple=0.9 * needed,
                                        lift_acceleration=acceleration, **QUIET))
    high = lift_test(grasp, LiftSettings(grip_multiple=1.1 * needed,
                                         lift_acceleration=acceleration, **QUIET))
    assert not low.success and low.outcome == "slipped" and low.phase == "lift"
    assert low.lifted < 0.05
    assert high.success and high.lifted == pytest.approx(0.1, abs=0.003)


def test_a_fixed_squeeze_replaces_the_multiple():
    weak = lift_test(pinch(), LiftSettings(grip_force=0.2))
    assert weak.grip_force == 0.2 and not weak.success
    argument = lift_test(pinch(), LiftSettings(grip_force=0.2), grip_force=3.0)
    assert argument.grip_force == 3.0 and argument.success
    with pytest.raises(ValueError, match="grip_force"):
        lift_test(pinch(), grip_force=-1.0)


def test_the_trial_does_not_depend_on_where_the_scene_is_or_how_it_is_turned():
    angle = 0.7
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    rotation = trimesh.transformations.rotation_matrix(angle, axis)[:3, :3]
    scenes = (pinch(shift=np.array([0.4, -0.3, 0.8])), pinch(rotation, np.zeros(3)),
              pinch(rotation, np.array([-0.2, 0.5, 0.1])))
    # On a frictionless table its motion in the hand is the same to micrometres.
    smooth = LiftSettings(table_friction=0.0)
    reference = lift_test(pinch(), smooth)
    for moved in scenes:
        trial = lift_test(moved, smooth)
        assert trial.success == reference.success and trial.outcome == reference.outcome
        assert trial.lifted == pytest.approx(reference.lifted, abs=2e-4)
        assert trial.max_translation == pytest.approx(reference.max_translation, abs=2e-5)
    # With table friction the pads' settling against it breaks the pinch's symmetry one
    # way or the other by rounding, a few tenths of a millimetre: far inside the tolerance.
    reference = lift_test(pinch())
    for moved in scenes:
        trial = lift_test(moved)
        assert trial.success == reference.success and trial.outcome == reference.outcome
        assert trial.lifted == pytest.approx(reference.lifted, abs=5e-4)
        assert trial.max_translation < 0.3 * LiftSettings().max_translation


def test_the_hand_moves_continuously_and_each_shake_starts_and_ends_at_rest():
    s = LiftSettings()
    ends = s.phase_ends()
    up = np.array([0.0, 0.0, 1.0])
    axes = trimesh.transformations.rotation_matrix(0.4, [0, 1, 1])[:3, :3]
    assert len(ends) == len(LIFT_PHASES)
    h = 1e-6

    def pose(t):
        offset, quaternion, _ = hand_target(t, s, up, ends, axes)
        return np.r_[offset, quaternion]

    for boundary in ends[:-1]:
        before, after = pose(boundary - h), pose(boundary + h)
        assert np.allclose(before, after, atol=1e-5)  # no jump
        speed_before = (pose(boundary - h) - pose(boundary - 2 * h)) / h
        speed_after = (pose(boundary + 2 * h) - pose(boundary + h)) / h
        assert np.allclose(speed_before, speed_after, atol=1e-3)  # no jerk in speed
    offset, quaternion, phase = hand_target(ends[2] + 0.5 * s.shake_time / 2, s, up, ends, axes)
    assert LIFT_PHASES[phase] == "shake closing"
    lateral = offset - s.lift_height * up
    assert np.allclose(np.cross(lateral, axes[:, 0]), 0.0, atol=1e-12)  # along the closing
    offset, quaternion, phase = hand_target(ends[5] + 0.3 * s.shake_time, s, up, ends, axes)
    assert LIFT_PHASES[phase] == "turn closing"
    assert np.allclose(np.cross(quaternion[1:], axes[:, 0]), 0.0, atol=1e-12)
    assert np.linalg.norm(quaternion) == pytest.approx(1.0)
    lift_end = hand_target(ends[1], s, up, ends)[0]
    assert np.allclose(lift_end, s.lift_height * up)


def test_settings_are_validated_and_read_from_toml(tmp_path):
    with pytest.raises(ValueError, match=r"lift.lift_height: must be a positive number"):
        LiftSettings(lift_height=0.0)
    with pytest.raises(ValueError, match=r"lift.resolution: must be an integer >= 2"):
        LiftSettings(resolution=1)
    with pytest.raises(ValueError, match=r"lift.shake_rotation: must be a number >= 0"):
        LiftSettings(shake_rotation=float("nan"))
    with pytest.raises(ValueError, match=r"unknown lift setting\(s\) \['lift_hieght'\]"):
        lift_settings({"lift_hieght": 0.1})
    path = tmp_path / "lift.toml"
    path.write_text("[lift]\ngrip_multiple = 3\nshake_cycles = 2.0\nresolution = 6\n")
    s = load_lift_settings(str(path))
    assert (s.grip_multiple, s.shake_cycles, s.resolution) == (3, 2, 6)
    assert s.shake_time == pytest.approx(1.0)
    path.write_text("lift_height = 0.05\nbogus = 1\n")
    with pytest.raises(ValueError, match=rf"{path}: unknown lift setting\(s\) \['bogus'\]"):
        load_lift_settings(str(path))
    path.write_text("lift_height = \n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_lift_settings(str(path))
    with pytest.raises(ValueError, match="cannot read"):
        load_lift_settings(str(tmp_path / "missing.toml"))


# --- from a plan JSON -----------------------------------------------------------------


@pytest.fixture(scope="module")
def box_plan(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lift_box")
    path = folder / "box.stl"
    trimesh.creation.box([0.05, 0.04, 0.07]).export(path)
    result = plan(str(path), settings=PlanSettings())
    out = folder / "box_plan.json"
    write_json(plan_to_dict(result), str(out))
    return result, out


def test_simulate_lift_on_the_command_line_writes_the_contract(box_plan, tmp_path, capsys):
    _, path = box_plan
    out = tmp_path / "lift.json"
    assert main(["simulate", str(path), "--candidate", "1", "--test", "lift",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    entry, = data["tests"]
    assert entry["test"] == "lift" and isinstance(entry["success"], bool)
    assert entry["success"] and entry["outcome"] == "held"
    assert data["engine"] == "mujoco-bed"
    assert data["settings"]["grip_multiple"] == 2.0
    printed = capsys.readouterr().out
    assert "lift" in printed and "held" in printed
    # A squeeze far below the weight drops it, and the CLI says so (not an error).
    weak = tmp_path / "weak.json"
    assert main(["simulate", str(path), "--candidate", "1", "--test", "lift",
                 "--grip-multiple", "0.3", "--json", str(weak)]) == 0
    entry, = json.loads(weak.read_text())["tests"]
    assert entry["success"] is False and entry["outcome"] == "slipped"


def test_lift_options_are_checked(box_plan, tmp_path, capsys):
    _, path = box_plan
    assert main(["simulate", str(path), "--candidate", "1", "--test", "lift",
                 "--engine", "mujoco"]) == 2
    assert "mujoco-bed" in capsys.readouterr().err
    assert main(["simulate", str(path), "--candidate", "1", "--test", "torsion",
                 "--grip-multiple", "3"]) == 2
    assert "--test lift" in capsys.readouterr().err
    config = tmp_path / "bad.toml"
    config.write_text("[lift]\nhold = 1\n")
    assert main(["simulate", str(path), "--candidate", "1", "--test", "lift",
                 "--lift-config", str(config)]) == 2
    err = capsys.readouterr().err
    assert str(config) in err and "hold" in err and "Traceback" not in err


def test_simulate_plan_runs_the_lift_with_its_settings(box_plan):
    result, _ = box_plan
    report = simulate_plan(result, 1, "lift", settings=LiftSettings(**QUIET, hold_time=0.05))
    trial, = report.tests
    assert report.engine == "mujoco-bed" and trial.test == "lift" and trial.success
    assert math.isclose(trial.grip_force, 2 * result.ranked[0].quality.min_grip_force.value)
    with pytest.raises(ValueError, match="runs alone"):
        simulate_plan(result, 1, ("lift", "grip"))
