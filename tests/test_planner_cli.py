"""``softgrasp plan`` end to end: JSON output, overwrite protection, bad input."""

from __future__ import annotations

import json

import pytest
import trimesh

from softgrasp.cli import main
from softgrasp.planner import STATUSES


def test_plan_on_a_built_in_object_writes_the_json(tmp_path, capsys):
    out = tmp_path / "plan.json"
    figure = tmp_path / "plan.png"
    status = main(["plan", "snack_bottle", "--json", str(out), "--figure", str(figure),
                   "--top", "2"])
    assert status == 0
    printed = capsys.readouterr().out
    assert "snack_bottle" in printed and f"wrote {out}" in printed
    data = json.loads(out.read_text())
    assert data["units"] == "mm" and data["gripper"]["max_opening"] == pytest.approx(85.0)
    assert data["candidates"], "the snack bottle has graspable regions"
    assert {c["status"] for c in data["candidates"]} <= set(STATUSES)
    ranked = sorted((c for c in data["candidates"] if c["rank"] is not None),
                    key=lambda c: c["rank"])
    assert ranked and [c["rank"] for c in ranked] == list(range(1, len(ranked) + 1))
    eps = [c["quality"]["epsilon"] for c in ranked]
    assert eps == sorted(eps, reverse=True)
    assert figure.stat().st_size > 10_000
    # A second run refuses to overwrite without --force, before doing any work.
    assert main(["plan", "snack_bottle", "--json", str(out), "--quiet"]) == 2
    assert "already exists" in capsys.readouterr().err


def test_options_reach_the_plan(tmp_path):
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=15.0)
    path = tmp_path / "ball.stl"
    mesh.export(path)
    out = tmp_path / "ball.json"
    assert main(["plan", str(path), "--units", "mm", "--mu", "0.8", "--depth", "1.5",
                 "--density", "500", "--support", "none", "--json", str(out), "--quiet"]) == 0
    data = json.loads(out.read_text())
    assert data["gripper"]["mu"] == pytest.approx(0.8)
    assert data["gripper"]["press_depth"] == pytest.approx(1.5)
    assert data["object"]["density"] == pytest.approx(500.0)
    ok = [c for c in data["candidates"] if c["status"] == "ok"]
    assert ok and all(c["opening"] == pytest.approx(30.0, rel=0.02) for c in ok)


def test_no_graspable_region_exits_0_with_a_message(tmp_path, capsys):
    path = tmp_path / "box.stl"
    # Every pair of opposite faces is wider than the gripper opens.
    trimesh.creation.box(extents=(200.0, 150.0, 120.0)).export(path)
    out = tmp_path / "box.json"
    assert main(["plan", str(path), "--units", "mm", "--json", str(out)]) == 0
    assert "no graspable region" in capsys.readouterr().out
    assert json.loads(out.read_text())["candidates"] == []


def test_a_bad_gripper_file_is_one_line_naming_the_field(tmp_path, capsys):
    gripper = tmp_path / "g.toml"
    gripper.write_text("max_opening = 85\npad_width = -22\n")
    assert main(["plan", "snack_bottle", "--gripper", str(gripper), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pad_width" in err and "Traceback" not in err
    assert main(["plan", "snack_bottle", "--top", "0", "--quiet"]) == 2
    assert "--top" in capsys.readouterr().err


def test_units_that_make_the_object_implausible_are_warned_with_a_guess(tmp_path, capsys):
    path = tmp_path / "box.stl"
    trimesh.creation.box(extents=(60.0, 40.0, 20.0)).export(path)  # millimetres
    out = tmp_path / "box.json"
    assert main(["plan", str(path), "--json", str(out), "--figure",
                 str(tmp_path / "box.png")]) == 0
    captured = capsys.readouterr()
    # Read as metres the box is 75 m across: the plan says so and guesses the unit.
    assert "did you mean --units mm?" in captured.err
    data = json.loads(out.read_text())
    assert data["warnings"] and "--units mm" in data["warnings"][0]
    assert "try:" in captured.out  # nothing planned: what to change is suggested
    assert (tmp_path / "box.png").stat().st_size > 10_000  # the object, drawn with why
    assert main(["plan", str(path), "--units", "mm", "--json", str(out), "--force",
                 "--quiet"]) == 0
    assert json.loads(out.read_text())["warnings"] == []
