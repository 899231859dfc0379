"""Outputs are checked before any work and written whole or not at all."""

from __future__ import annotations

import json
import os
import stat

import pytest
import trimesh

from softgrasp.cli import main
from softgrasp.outputs import atomic_output, check_outputs, stale_temporary, write_json


@pytest.fixture
def ball(tmp_path):
    path = tmp_path / "ball.stl"
    trimesh.creation.icosphere(subdivisions=2, radius=15.0).export(path)
    return path


def leftovers(folder):
    return [n for n in os.listdir(folder) if ".tmp-" in n]


def test_a_failed_write_leaves_the_previous_file_and_no_temporary(tmp_path):
    path = tmp_path / "plan.json"
    write_json({"good": 1}, str(path))
    with pytest.raises(TypeError):
        write_json({"bad": object()}, str(path), overwrite=True)
    assert json.loads(path.read_text()) == {"good": 1}

    with pytest.raises(RuntimeError), atomic_output(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write('{"half": ')
        raise RuntimeError("interrupted")  # as a signal or a full disk would
    assert json.loads(path.read_text()) == {"good": 1}
    assert leftovers(tmp_path) == []


def test_an_empty_write_is_refused(tmp_path):
    path = tmp_path / "out.ply"
    with pytest.raises(ValueError, match="empty file"), atomic_output(path):
        pass
    assert not path.exists() and leftovers(tmp_path) == []


def test_written_files_get_the_usual_permissions(tmp_path):
    path = tmp_path / "plan.json"
    write_json({"a": 1}, str(path))
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask


@pytest.mark.parametrize("argv, message", [
    (["--figure", "{tmp}/plan"], "unsupported output suffix '(none)'"),
    (["--figure", "{tmp}/plan.jpgx"], "unsupported output suffix '.jpgx'"),
    (["--json", "{tmp}"], "is a folder"),
    (["--json", "{tmp}/missing/plan.json"], "does not exist"),
    (["--json", "{tmp}/same.png", "--figure", "{tmp}/same.png"], "given for two outputs"),
    (["--json", "{input}", "--force"], "is the input file"),
])
def test_plan_outputs_are_checked_before_any_work(tmp_path, ball, capsys, argv, message):
    argv = [a.format(tmp=tmp_path, input=ball) for a in argv]
    before = ball.read_bytes()
    assert main(["plan", str(ball), "--units", "mm", "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert ball.read_bytes() == before


def test_decompose_checks_the_colored_mesh_suffix_up_front(tmp_path, ball, capsys):
    out = tmp_path / "regions.xyz"  # a point-cloud format for a mesh
    assert main(["decompose", str(ball), "--units", "mm", "--colored-mesh", str(out)]) == 2
    assert "unsupported output suffix '.xyz'" in capsys.readouterr().err
    assert not out.exists()
    good = tmp_path / "regions.ply"
    assert main(["decompose", str(ball), "--units", "mm", "--colored-mesh", str(good),
                 "--quiet"]) == 0
    assert good.stat().st_size > 0 and leftovers(tmp_path) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_refused_before_the_work(tmp_path, ball, capsys):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        assert main(["plan", str(ball), "--units", "mm", "--json",
                     str(folder / "plan.json")]) == 2
        assert "is not writable" in capsys.readouterr().err
    finally:
        folder.chmod(0o700)


def test_an_os_error_during_writing_is_one_line(tmp_path, ball, capsys, monkeypatch):
    import softgrasp.outputs as outputs

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device", str(tmp_path / "plan.json"))

    monkeypatch.setattr(outputs.os, "replace", full_disk)
    assert main(["plan", str(ball), "--units", "mm", "--quiet", "--json",
                 str(tmp_path / "plan.json")]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and "plan.json" in err
    assert len(err.strip().splitlines()) == 1
    assert leftovers(tmp_path) == [] and not (tmp_path / "plan.json").exists()


def test_only_temporaries_of_ended_processes_are_stale(tmp_path):
    mine = f".plan.json.tmp-{os.getpid()}-abc.json"
    assert not stale_temporary(mine)  # this process is alive: a write in progress
    assert stale_temporary(".plan.json.tmp-999999999-abc.json")
    assert not stale_temporary("plan.json")


def test_check_outputs_accepts_distinct_new_files(tmp_path):
    check_outputs([(str(tmp_path / "a.json"), ()), (str(tmp_path / "a.png"), (".png",)),
                   (None, (".ply",))], overwrite=False)
