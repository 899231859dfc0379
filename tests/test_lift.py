"""The lift-and-shake execution test (issue 16): close, lift, hold, shake; did it hold?

Against the closed form of a flat pinch (the squeeze that carries ``m (g + a)``), invariance
under a rigid motion of the whole scene, the trajectory's continuity, the settings file,
and the command line's JSON contract. Each simulated trial takes well under a second.
Skipped when MuJoCo is not installed (the optional extra ``sim``).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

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
from softgrasp.simulate.bed_check import _scene as bed_scene_for  # noqa: E402
from softgrasp.simulate.bed_check import lay_beds  # noqa: E402
from softgrasp.simulate.lift import (  # noqa: E402
    LIFT_PHASES,
    LiftSettings,
    hand_target,
    lift_settings,
    lift_test,
    load_lift_settings,
)
from softgrasp.simulate.lift_study import (  # noqa: E402
    SAME_PLACEMENT,
    LiftStudy,
    lift_study,
    placement_ranks,
    placements,
    planner_orders,
    study_rows,
)
from softgrasp.simulate.lift_table import (  # noqa: E402
    benchmark_rows,
    min_squeeze_correlation,
    wilson_interval,
)
from softgrasp.simulate.rebuild import PlannedGrasp  # noqa: E402
from softgrasp.surface import load_surface  # noqa: E402
from softgrasp.sweep import load_config  # noqa: E402
from softgrasp.sweep.analysis import read_table  # noqa: E402
from softgrasp.sweep.config import expand_points  # noqa: E402
from softgrasp.sweep.parameters import ConfigError  # noqa: E402

MU, MASS, G = 0.5, 0.1, 9.80665
QUIET = {"shake_translation": 0.0, "shake_rotation": 0.0}


def pinch(rotation=None, shift=None, mass=MASS, gravity=None) -> PlannedGrasp:
    """A 6 cm cube of ``mass`` kg squeezed across x by two 2 cm pads, gravity along -z; the
    whole scene (mesh, pads, gravity) turned by ``rotation`` and moved by ``shift``
    (``gravity``, given, stays as it is)."""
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
    gravity = rotation @ np.array([0.0, 0.0, -1.0]) if gravity is None else gravity
    scene = GraspScene(mass, com, mass * 6e-4 * np.eye(3), gravity, tuple(pads), 0.03,
                       label="lift_pinch")
    return PlannedGrasp(scene, tuple(contacts), mass * G / (2 * MU), float("nan"), 1e-3, 30,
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
    # On a frictionless table the trial is the same to rounding.
    smooth = LiftSettings(table_friction=0.0)
    reference = lift_test(pinch(), smooth)
    for moved in scenes:
        trial = lift_test(moved, smooth)
        assert trial.success == reference.success and trial.outcome == reference.outcome
        assert trial.lifted == pytest.approx(reference.lifted, abs=1e-6)
        assert trial.max_translation == pytest.approx(reference.max_translation, abs=1e-6)
    # With table friction the pads' settling against it breaks the pinch's symmetry one
    # way or the other by rounding: some hundredths of a millimetre.
    reference = lift_test(pinch())
    for moved in scenes:
        trial = lift_test(moved)
        assert trial.success == reference.success and trial.outcome == reference.outcome
        assert trial.lifted == pytest.approx(reference.lifted, abs=5e-5)
        assert trial.max_translation == pytest.approx(reference.max_translation, abs=5e-5)


def test_a_heavy_object_on_a_stiff_bed_is_held_not_thrown():
    # 20 kg: a 392 N squeeze on a 2 mm press; 0.05 kg pads would bounce off at 1 ms steps.
    trial = lift_test(pinch(mass=20.0))
    assert trial.success and trial.outcome == "held"
    assert trial.lifted == pytest.approx(0.1, abs=0.003)


def test_an_object_that_would_not_rest_in_its_pose_is_held_until_the_pads_touch():
    # Tilted 30 degrees on its edge the cube would topple; the trial grasps it as planned.
    tilt = trimesh.transformations.rotation_matrix(math.radians(30), [1, 0, 0])[:3, :3]
    trial = lift_test(pinch(tilt @ np.eye(3), gravity=np.array([0.0, 0.0, -1.0])))
    assert trial.details["touched_s"] is not None and trial.details["touched_s"] < 0.3
    assert trial.outcome != "squeezed_out"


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


# --- the study: planners' orders, placements, the sweep's [lift] table, the benchmark ------


def test_placements_merge_mirror_twins_and_orders_follow_each_metric(box_plan):
    result, _ = box_plan
    ranked = list(result.ranked)
    ids = placements(ranked)
    assert ids[0] == 0 and set(ids) == set(range(ids.max() + 1))
    for i, c in enumerate(ranked):
        for j, other in enumerate(ranked):
            points = np.array([ct.point for ct in c.contacts])
            theirs = np.array([ct.point for ct in other.contacts])
            near = min(np.abs(points - theirs).max(), np.abs(points[::-1] - theirs).max())
            parallel = abs(float(c.across @ other.across)) >= 0.999
            assert (ids[i] == ids[j]) == (near <= SAME_PLACEMENT and parallel)
    point = np.arange(len(ranked), dtype=float)[::-1].copy()  # a known point order
    orders = planner_orders(ranked, point, ids, seed=3)
    assert list(orders["ours"]) == list(range(len(ranked)))
    assert list(orders["point"]) == list(range(len(ranked)))
    area = [ranked[i].quality.epsilon_ciocarlie.value for i in orders["area"]]
    assert area == sorted(area, reverse=True)
    again = planner_orders(ranked, point, ids, seed=3)["random"]
    assert list(again) == list(orders["random"])
    assert sorted(orders["random"]) == list(range(len(ranked)))
    others = {tuple(planner_orders(ranked, point, ids, seed=s)["random"]) for s in range(6)}
    assert len(others) > 1  # the seed matters
    ranks = placement_ranks(orders["random"], ids)
    assert ranks.min() == 1 and all(np.ptp(ranks[ids == p]) == 0 for p in set(ids))


def test_the_study_runs_each_placement_once_and_bisects_the_least_squeeze(box_plan):
    result, _ = box_plan
    study = LiftStudy(top=2, planners=("ours", "area", "random"))
    rows = study_rows(result, study, seed=1)
    assert len(rows) == len(result.ranked)
    tried = [r for r in rows if r["lift_tried"]]
    assert {r["placement"] for r in tried} == {
        r["placement"] for r in rows if min(r["rank_ours"], r["rank_area"],
                                             r["rank_random"]) <= 2}
    assert all(r["rank_point"] is None and r["rank_antipodal"] is None for r in rows)
    first = rows[0]
    assert first["rank_ours"] == 1 and first["lift_success"] is True
    # The box held by friction alone: the least squeeze carries m (g + a), the lift's
    # acceleration on top of the weight the prediction is for (shakes add a little).
    needed = (G + LiftSettings().lift_acceleration) / G
    assert needed * 0.95 <= first["min_squeeze_multiple"] <= needed * 1.25
    assert first["min_squeeze_trials"] == 6
    assert all(r["min_squeeze_multiple"] is None for r in rows if r["placement"] != 0)


def test_lift_study_settings_name_their_mistakes():
    study = lift_study({"top": 3, "planners": ["ours", "random"], "grip_multiple": 1.5})
    assert study.top == 3 and study.planners == ("ours", "random")
    assert study.lift.grip_multiple == 1.5
    with pytest.raises(ValueError, match=r"unknown lift setting\(s\) \['topp'\].*study"):
        lift_study({"topp": 3})
    with pytest.raises(ValueError, match="lift.planners"):
        lift_study({"planners": ["ours", "dexnet"]})
    with pytest.raises(ValueError, match="lift.squeeze_range"):
        lift_study({"squeeze_range": [2.0, 1.0]})
    with pytest.raises(ValueError, match="lift.top: must be an integer >= 1"):
        lift_study({"top": 0})


def test_wilson_interval_matches_the_textbook():
    low, high = wilson_interval(8, 10)
    assert (low, high) == pytest.approx((0.4902, 0.9433), abs=5e-5)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_the_benchmark_table_counts_first_placements_and_bootstraps_objects():
    # Two objects: planner "ours" holds at rank 1 on both, "area" on one; twins share ranks.
    table = {"point_id": ["a", "a", "a", "b", "b", "c"], "object": ["a", "a", "a", "b", "b", "c"],
             "rank_ours": [1, 1, 2, 1, 2, None], "rank_area": [2, 2, 1, 2, 1, None],
             "lift_tried": [True, True, True, True, True, False],
             "lift_success": [True, True, False, True, True, None],
             "lift_seconds": [0.2, 0.2, 0.1, 0.3, 0.3, None]}
    rows = {r["planner"]: r for r in benchmark_rows(table, top=5, planners=("ours", "area"))}
    ours, area = rows["ours"], rows["area"]
    assert (ours["objects"], ours["trials"], ours["objects_total"]) == (2, 4, 3)
    assert ours["top1_success"] == 1.0 and area["top1_success"] == 0.5
    assert ours["top5_success"] == pytest.approx(0.75) == area["top5_success"]
    assert ours["top1_of_all"] == pytest.approx(2 / 3) and ours["coverage"] == pytest.approx(2 / 3)
    assert ours["top5_low"] <= ours["top5_success"] <= ours["top5_high"]
    assert (ours["top1_low"], ours["top1_high"]) == wilson_interval(2, 2)
    assert list(ours)[:10] == ["planner", "objects", "trials", "top1_success", "top1_low",
                               "top1_high", "top5_success", "top5_low", "top5_high",
                               "seconds_per_trial"]
    table["lift_tried"][2] = False
    with pytest.raises(ValueError, match="no trial"):
        benchmark_rows(table, top=5, planners=("ours",))


def test_a_sweep_with_a_lift_table_writes_the_study_rows(tmp_path):
    trimesh.creation.box([0.05, 0.04, 0.07]).export(tmp_path / "box.stl")
    plain = "objects = [\"box.stl\"]\n"
    (tmp_path / "plain.toml").write_text(plain)
    (tmp_path / "lift.toml").write_text(plain + "[lift]\ntop = 1\nplanners = [\"ours\", "
                                        "\"polyhedral\"]\nmin_squeeze = false\n")
    before = expand_points(load_config(tmp_path / "plain.toml"))[0]
    lifted = expand_points(load_config(tmp_path / "lift.toml"))[0]
    assert before.lift is None and lifted.lift is not None
    assert before.point_id != lifted.point_id
    assert main(["sweep", str(tmp_path / "lift.toml"), "--out", str(tmp_path / "run"),
                 "--quiet"]) == 0
    table = read_table(str(tmp_path / "run" / "results.csv"))
    assert set(table["family"]) == {"softgrasp"}
    best = [i for i, r in enumerate(table["rank_ours"]) if r == 1]
    assert best and all(table["lift_success"][i] for i in best)
    rows = benchmark_rows(table, top=1, planners=("ours", "polyhedral"))
    assert [r["objects"] for r in rows] == [1, 1]
    (tmp_path / "bad.toml").write_text(plain + "[lift]\nlift_hieght = 0.1\n")
    with pytest.raises(ConfigError, match=r"bad.toml \[lift\].*lift_hieght"):
        load_config(tmp_path / "bad.toml")


def test_the_antipodal_baseline_is_executed_on_its_own_candidates(box_plan):
    result, _ = box_plan
    study = LiftStudy(top=2, planners=("ours", "antipodal"), min_squeeze=False,
                      antipodal_samples=60, antipodal_approaches=4)
    rows = study_rows(result, study, seed=0)
    mine = [r for r in rows if r["family"] == "antipodal"]
    assert mine and all(r["rank_ours"] is None and r["rank_antipodal"] >= 1 for r in mine)
    assert sorted({r["rank_antipodal"] for r in mine if r["lift_tried"]}) == [1, 2]
    first = next(r for r in mine if r["rank_antipodal"] == 1)
    # Sampled across the box's faces, the best pair squeezes two opposite faces and holds.
    assert first["lift_success"] is True
    assert all(r["family"] == "softgrasp" for r in rows if r["rank_ours"] is not None)


def test_the_least_squeeze_correlation_counts_each_object_once():
    table = {"point_id": ["a", "a", "b", "c", "d", "e", "e"],
             "min_squeeze_multiple": [1.5, 1.5, 1.6, math.inf, math.nan, 1.7, None],
             "min_grip_force": [1.0, 1.0, 2.0, 3.0, 4.0, 5.0, 5.0]}
    found = min_squeeze_correlation(table)
    assert (found["objects"], found["held_in_range"], found["never_held"]) == (4, 3, 1)
    assert found["median_ratio"] == pytest.approx(1.6)
    assert found["spearman_rho"] == pytest.approx(1.0)


def test_a_bed_that_cannot_be_laid_is_a_named_error_not_a_division_by_zero():
    grasp = pinch()
    settings = LiftSettings().bed
    beds = lay_beds(grasp, settings)
    # Pressed no deeper than the nearest node's gap: no node carries load.
    shallow = replace(grasp, press_depth=float(min(b.gaps.min() for b in beds)))
    with pytest.raises(ValueError, match=r"pad 1: no node of its bed \(64 nodes\) is pressed"):
        bed_scene_for(shallow, beds, 1.0, settings)
