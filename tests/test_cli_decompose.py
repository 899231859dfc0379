"""`softgrasp decompose` end to end: the JSON contract, outputs, and user mistakes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import trimesh

from softgrasp.cli import main


@pytest.fixture
def capsule_stl(tmp_path):
    path = tmp_path / "capsule.stl"
    trimesh.creation.capsule(height=60.0, radius=15.0, count=[32, 32]).export(path)
    return path


def test_json_contract_figure_and_colored_mesh(tmp_path, capsule_stl):
    out = tmp_path / "segments.json"
    png = tmp_path / "segments.png"
    ply = tmp_path / "segments.ply"
    argv = ["decompose", str(capsule_stl), "--units", "mm", "--json", str(out),
            "--figure", str(png), "--colored-mesh", str(ply), "--quiet"]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["units"] == "mm"
    segments = data["segments"]
    assert sorted(s["type"] for s in segments) == ["ellipsoid", "ellipsoid", "elliptic_cylinder"]
    for s in segments:
        assert {"id", "type", "center", "axes", "semi_axes", "area", "fit_error",
                "face_count"} <= set(s)
        assert len(s["center"]) == 3 and len(s["axes"]) == 3 and len(s["semi_axes"]) == 3
    cyl = next(s for s in segments if s["type"] == "elliptic_cylinder")
    assert cyl["semi_axes"][2] is None
    assert cyl["semi_axes"][0] == pytest.approx(15.0, rel=0.01)  # millimetres, as input
    assert cyl["length"] == pytest.approx(60.0, rel=0.02)
    assert sum(s["face_count"] for s in segments) == data["mesh"]["faces"]
    assert png.stat().st_size > 10_000
    colored = trimesh.load(ply, process=False)
    assert len(colored.faces) == data["mesh"]["faces"]
    assert len({tuple(c) for c in colored.visual.face_colors[:, :3]}) == 3


def test_refuses_to_overwrite_without_force(tmp_path, capsule_stl, capsys):
    out = tmp_path / "segments.json"
    out.write_text("precious")
    code = main(["decompose", str(capsule_stl), "--units", "mm", "--json", str(out), "--quiet"])
    assert code == 2
    assert "already exists" in capsys.readouterr().err
    assert out.read_text() == "precious"
    assert main(["decompose", str(capsule_stl), "--units", "mm", "--json", str(out),
                 "--quiet", "--force"]) == 0
    assert json.loads(out.read_text())["units"] == "mm"


def test_bad_input_is_one_line_without_traceback(tmp_path):
    bad = tmp_path / "broken.stl"
    bad.write_text("solid nothing\nendsolid\n")
    proc = subprocess.run(
        [sys.executable, "-m", "softgrasp", "decompose", str(bad)],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 2
    assert str(bad) in proc.stderr
    assert "Traceback" not in proc.stderr


def test_bad_threshold_names_the_option(capsule_stl, capsys):
    assert main(["decompose", str(capsule_stl), "--threshold", "-3", "--quiet"]) == 2
    assert "threshold" in capsys.readouterr().err


def test_objects_lists_builtins(capsys):
    assert main(["objects"]) == 0
    names = capsys.readouterr().out.split()
    assert "duck" in names and "pet_bottle" in names


def test_lengths_of_an_input_in_metres_print_in_millimetres(tmp_path, capsys):
    path = tmp_path / "capsule_m.stl"
    capsule = trimesh.creation.capsule(height=0.060, radius=0.015, count=[32, 32])
    capsule.export(path)
    assert main(["decompose", str(path)]) == 0
    printed = capsys.readouterr().out
    assert "lengths in mm" in printed
    cylinder = next(line for line in printed.splitlines() if "elliptic_cylinder" in line)
    # 15 mm reads with three significant figures, not as "0.01" or "0.02".
    assert "15.0, 15.0" in cylinder or "14.9, 14.9" in cylinder
    assert "RMS" in printed and "mm)" in printed
    assert main(["plan", str(path), "--top", "1"]) == 0
    printed = capsys.readouterr().out
    assert "lengths in mm" in printed
    row = printed.splitlines()[-1]
    assert float(row.split()[8]) == pytest.approx(30.0, rel=0.02)  # the opening, mm
    assert "30.0" in row.split()[8]  # three significant figures at least
