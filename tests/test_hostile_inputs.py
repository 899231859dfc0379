"""Degenerate input gets a result or a one-line error naming it, never a traceback."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from softgrasp.cli import main


@pytest.fixture
def files(tmp_path):
    trimesh.Trimesh([[0, 0, 0], [10, 0, 0], [0, 10, 0]], [[0, 1, 2]]).export(
        tmp_path / "one_face.stl")
    rng = np.random.default_rng(0)
    planar = np.c_[rng.uniform(0, 50, (2000, 2)), np.zeros(2000)]
    np.savetxt(tmp_path / "planar.xyz", planar)
    (tmp_path / "gripper_folder").mkdir()
    return tmp_path


def run(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "QH6" not in captured.err
    return code, captured.out, captured.err


@pytest.mark.parametrize("command", ["plan", "decompose"])
def test_a_single_face_is_planned_on_and_its_missing_volume_said(files, capsys, command):
    code, out, err = run(capsys, [command, str(files / "one_face.stl"), "--units", "mm"])
    assert code == 0
    if command == "plan":
        assert "no graspable region" in out and "no volume" in err


@pytest.mark.parametrize("command", ["plan", "decompose"])
def test_a_flat_cloud_is_a_plane_not_a_qhull_error(files, capsys, command):
    code, out, err = run(capsys, [command, str(files / "planar.xyz"), "--units", "mm"])
    assert code == 0
    if command == "plan":
        assert "one plane" in err and "no mass" in err
    else:
        assert "plane" in out


def test_an_absurd_view_resolution_is_refused_before_allocating(files, capsys):
    code, _, err = run(capsys, ["view", "duck", "--out", str(files / "v.ply"),
                                "--resolution", "100000", "100000"])
    assert code == 2 and "100000 x 100000 pixels" in err
    assert len(err.strip().splitlines()) == 1


def test_a_folder_as_gripper_file_is_one_line(files, capsys):
    code, _, err = run(capsys, ["plan", "duck", "--gripper", str(files / "gripper_folder")])
    assert code == 2 and "gripper_folder" in err and len(err.strip().splitlines()) == 1
