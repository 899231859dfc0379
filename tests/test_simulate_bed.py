"""The ``mujoco-bed`` engine: pads as Winkler beds of point contacts, e_n never read (issue 15).

Against closed forms (a square pad on a flat face), the Winkler prediction (an ellipsoid)
and its own exact Coulomb statics; the plan's e_n altered leaves it unchanged; fallbacks
and engines on the command line. Coarse beds: each test takes a few seconds.
Skipped when MuJoCo is not installed (the optional extra ``sim``).
"""

from __future__ import annotations

import importlib.util
import json
import math
from dataclasses import replace

import numpy as np
import pytest
import trimesh

mujoco = pytest.importorskip("mujoco", reason="MuJoCo is the optional extra 'sim': "
                             "pip install 'softgrasp[sim]'")

from softgrasp.cli import main  # noqa: E402
from softgrasp.cli_simulate import ENGINE_NAMES  # noqa: E402
from softgrasp.contact import Pad, contact_patch  # noqa: E402
from softgrasp.outputs import write_json  # noqa: E402
from softgrasp.plan_json import plan_to_dict  # noqa: E402
from softgrasp.planner import PlanSettings, plan  # noqa: E402
from softgrasp.quality import Contact  # noqa: E402
from softgrasp.simulate import (  # noqa: E402
    ENGINES,
    BedSettings,
    GraspScene,
    PadSpec,
    simulate_plan,
)
from softgrasp.simulate.bed import pad_bed  # noqa: E402
from softgrasp.simulate.bed_check import run_bed_tests  # noqa: E402
from softgrasp.simulate.rebuild import PlannedGrasp  # noqa: E402
from softgrasp.surface import load_surface  # noqa: E402
from tests.conftest import cylinder_mesh  # noqa: E402

MU, DEPTH, SQUEEZE, MASS = 0.5, 0.002, 5.0, 0.1
SQUARE_EN = (math.sqrt(2) + math.asinh(1)) / 6  # mean distance to the centre / side


def pinch(mesh: trimesh.Trimesh, half_width: float, side: float, height: float,
          en: float) -> PlannedGrasp:
    """Two pads of ``side`` x ``height`` squeezing ``mesh`` along x at +-``half_width``,
    planned with contacts of eccentricity ``en`` (the prediction's input only)."""
    pads, contacts = [], []
    for sign in (1.0, -1.0):
        normal = np.array([-sign, 0.0, 0.0])
        point = np.array([sign * half_width, 0.0, 0.0])
        pads.append(PadSpec(point, normal, np.array([0.0, 1.0, 0.0]), side, height, 0.006,
                            MU, en, point))
        contacts.append(Contact(point, normal, MU, en, "soft"))
    scene = GraspScene(MASS, np.zeros(3), MASS * 4e-4 * np.eye(3), np.array([0.0, 0.0, -1.0]),
                       tuple(pads), half_width, label="bed_pinch")
    return PlannedGrasp(scene, tuple(contacts), MASS * 9.80665 / (2 * MU), float("nan"),
                        1e-3, 30, 1, 0, "pinch", "m", (), ("mesh", "mesh"), (),
                        load_surface(mesh, "m"), DEPTH)


def test_a_square_pad_on_a_flat_face_resists_mu_P_en_with_en_0_3826_side():
    side = 0.02
    box = trimesh.creation.box([0.06, 0.06, 0.06])
    grasp = pinch(box, 0.03, side, side, SQUARE_EN * side)
    settings = BedSettings(resolution=8)
    torsion, = run_bed_tests(grasp, ("torsion",), SQUEEZE, settings)
    bed = torsion.details["bed"]
    # Uniform pressure: the bed is pressed the planned depth and its e_n is the grid's.
    assert bed["nodes"] == [64, 64]
    assert np.allclose(bed["press_m"], DEPTH, rtol=1e-3)
    assert np.allclose(bed["force_N"], SQUEEZE, rtol=1e-3)
    x = (np.arange(8) + 0.5) / 8 - 0.5
    grid_en = float(np.mean(np.hypot(*np.meshgrid(x, x)))) * side
    assert np.allclose(bed["en_m"], grid_en, rtol=1e-4)
    analytic = 2 * SQUEEZE * MU * SQUARE_EN * side
    assert torsion.predicted == pytest.approx(analytic)
    # 8 x 8 points stand for the square 0.57 % short; MuJoCo gives way 0.1-0.2 % early.
    assert torsion.ratio == pytest.approx(1.0, abs=0.012)
    assert torsion.simulated == pytest.approx(2 * SQUEEZE * MU * grid_en, rel=0.005)
    assert torsion.details["ratio_to_bed_limit"] == pytest.approx(1.0, abs=0.005)


def test_the_bed_is_pressed_by_physical_springs_whatever_the_masses():
    """k = F / V sets the press; MuJoCo's mass-normalised impedance is undone."""
    box = trimesh.creation.box([0.06, 0.06, 0.06])
    grasp = pinch(box, 0.03, 0.02, 0.03, 0.008)
    heavy = replace(grasp, scene=replace(grasp.scene, mass=2.0))
    for g in (grasp, heavy):
        torsion, = run_bed_tests(g, ("torsion",), 3.0, BedSettings(resolution=6))
        assert np.allclose(torsion.details["bed"]["press_m"], DEPTH, rtol=2e-3)
        assert np.allclose(torsion.details["bed"]["force_N"], 3.0, rtol=1e-3)


def test_on_an_ellipsoid_the_bed_meets_the_winkler_prediction_within_its_band():
    """Semi-axes 40/30/50 mm pressed 2 mm along the 40 mm one: the plan's Winkler e_n
    (projected area) against the bed's torsion, which friction on the curved surface
    raises by about 1/cos (Drake measured +2.25 % here)."""
    ellipsoid = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    ellipsoid.vertices *= [0.040, 0.030, 0.050]
    pad = Pad([0.040, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.022, 0.038)
    en = contact_patch(ellipsoid, pad, DEPTH, 128).eccentricity
    grasp = pinch(ellipsoid, 0.040, 0.022, 0.038, en)
    torsion, = run_bed_tests(grasp, ("torsion",), SQUEEZE, BedSettings(resolution=12))
    bed = torsion.details["bed"]
    assert np.allclose(bed["winkler_en_m"], en, rtol=0.01)  # the grid's own Winkler e_n
    assert np.allclose(bed["en_m"], en, rtol=0.01)  # MuJoCo's pressure field
    # Friction on the curved surface: 2.2-2.6 % above the projected-area prediction at
    # resolutions 12-32, as Drake's hydroelastic contact (+2.25 %).
    assert np.all(np.array(bed["friction_en_m"]) / en > 1.015)
    assert 1.01 < torsion.ratio < 1.04
    # MuJoCo against the exact Coulomb limit of its own field: the rest is the model.
    assert torsion.details["ratio_to_bed_limit"] == pytest.approx(1.0, abs=0.01)


# --- from a plan JSON -----------------------------------------------------------------


@pytest.fixture(scope="module")
def ball_plan(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bed_ball")
    path = folder / "ball.stl"
    ball = trimesh.creation.icosphere(subdivisions=3, radius=15.0)
    ball.vertices[:, 2] *= 1.1
    ball.export(path)
    result = plan(str(path), units="mm", settings=PlanSettings(support="none"))
    out = folder / "ball_plan.json"
    write_json(plan_to_dict(result), str(out))
    return result, out


def test_the_plans_en_is_never_read(ball_plan):
    _, path = ball_plan
    data = json.loads(path.read_text())
    altered = json.loads(path.read_text())
    for contact in next(c for c in altered["candidates"] if c["rank"] == 1)["contacts"]:
        contact["en"] *= 1.3
    coarse = BedSettings(resolution=6)
    runs = {}
    for name, plan_data in (("plan", data), ("altered", altered)):
        runs[name, "bed"] = simulate_plan(plan_data, 1, ("grip", "torsion"),
                                          engine="mujoco-bed", settings=coarse)
        runs[name, "mujoco"] = simulate_plan(plan_data, 1, "torsion", pieces="probe")
    bed, bed_altered = runs["plan", "bed"].tests, runs["altered", "bed"].tests
    for before, after in zip(bed, bed_altered, strict=True):
        assert after.simulated == before.simulated  # bit for bit: nothing reads e_n
    assert bed_altered[1].predicted == pytest.approx(1.3 * bed[1].predicted)
    one, one_altered = runs["plan", "mujoco"].tests[0], runs["altered", "mujoco"].tests[0]
    assert one_altered.simulated == pytest.approx(1.3 * one.simulated, rel=0.01)
    report = runs["plan", "bed"].to_dict()
    assert report["engine"] == "mujoco-bed" and report["pieces_used"] == ["mesh", "mesh"]
    assert report["fallbacks"] == [] and report["mujoco_version"] == mujoco.__version__


def test_a_fallback_to_probes_is_in_the_json_and_on_the_console(tmp_path, capsys):
    path = tmp_path / "cylinder.stl"
    (cylinder_mesh((0.02, 0.02), 0.08, sections=48)).export(path)
    result = plan(str(path), settings=PlanSettings(support="none"))
    cylinder = next(c for c in result.ranked if c.surface == "elliptic_cylinder")
    plan_path = tmp_path / "plan.json"
    write_json(plan_to_dict(result), str(plan_path))
    out = tmp_path / "sim.json"
    assert main(["simulate", str(plan_path), "--candidate", str(cylinder.rank), "--test",
                 "torsion", "--json", str(out)]) == 0
    captured = capsys.readouterr()
    data = json.loads(out.read_text())
    assert data["engine"] == "mujoco" and data["pieces"] == "mesh"
    assert "probe" in data["pieces_used"] and len(data["fallbacks"]) >= 1
    assert all("fell back to a probe sphere" in line for line in data["fallbacks"])
    assert all(line.split("sphere: ", 1)[1] for line in data["fallbacks"])  # and why
    for line in data["fallbacks"]:
        assert f"warning: {line}" in captured.err
    assert "probe" in captured.out.splitlines()[0]  # the header names what was used


def test_engines_on_the_command_line(ball_plan, tmp_path, capsys, monkeypatch):
    _, path = ball_plan
    assert ENGINE_NAMES == tuple(ENGINES)
    assert main(["simulate", str(path), "--candidate", "1", "--engine", "bullet"]) == 2
    assert "bullet" in capsys.readouterr().err
    assert main(["simulate", str(path), "--candidate", "1", "--engine", "mujoco-bed",
                 "--pieces", "probe"]) == 2
    assert "--engine mujoco" in capsys.readouterr().err
    # Drake missing (its module, or pydrake): one line naming the extra, status 2.
    real = importlib.util.find_spec
    for hidden in ("softgrasp.simulate.drake_engine", "pydrake"):
        monkeypatch.setattr(importlib.util, "find_spec",
                            lambda name, *a, hidden=hidden: None if name == hidden
                            else real(name, *a))
        assert main(["simulate", str(path), "--candidate", "1", "--engine", "drake"]) == 2
        err = capsys.readouterr().err
        assert "pip install 'softgrasp[drake]'" in err and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1


def test_a_mesh_is_needed_and_bad_settings_are_named():
    box = trimesh.creation.box([0.06, 0.06, 0.06])
    grasp = pinch(box, 0.03, 0.02, 0.02, 0.008)
    no_mesh = replace(grasp, surface=None)
    with pytest.raises(ValueError, match="mesh"):
        run_bed_tests(no_mesh, ("torsion",), 1.0)
    with pytest.raises(ValueError, match="resolution"):
        BedSettings(resolution=1)
    with pytest.raises(ValueError, match="impedance"):
        BedSettings(impedance=0.5e-4)
    with pytest.raises(ValueError, match="grip_force"):
        run_bed_tests(grasp, ("torsion",), -1.0)
    far = pinch(box, 0.03, 0.02, 0.02, 0.008).scene.pads[0]
    with pytest.raises(ValueError, match="does not come within"):
        pad_bed(box, far.face_center - 0.05 * far.normal, -far.normal, far.across,
                far.width, far.height, DEPTH)
