"""The scripts of paper_repro/ and experiments/: a command line each, outputs where asked.

Every script answers --help at once (its command line is parsed before the numerical
imports), writes into --out (default out/<script>/ under the current folder, never the
repository's figures/), and refuses to replace an output that exists unless --force,
before doing any work.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Every script; modules named _* are their shared helpers, not scripts.
SCRIPTS = sorted(p for p in [*ROOT.glob("paper_repro/*.py"), *ROOT.glob("experiments/*.py")]
                 if not p.name.startswith("_"))

# One output of each script (the refusal test puts a file there first).
AN_OUTPUT = {
    "fig8_eccentricity": "fig8_eccentricity.csv",
    "fig9_decomposition": "fig9_summary.md",
    "fig10_results": "fig10_candidates.csv",
    "stress_model_study": "stress_model_study.csv",
    "contact_models": "contact_models_summary.csv",
    "decomposition_threshold": "decomposition_threshold.png",
    "friction_depth": "friction_depth_summary.csv",
    "pad_size": "pad_size.png",
    "scale": "scale_summary.csv",
    "physics_check": "physics_check.md",
    "bed_check": "bed_check.md",
    "drake_check": "drake_check.md",
    "en_check": "en_check.csv",
    "fem_pad_study": "fem_pad_study.csv",
    "pointcloud_robustness": "pointcloud_robustness.csv",
    "lift_benchmark": "lift_benchmark.csv",
}


def run(script: Path, *argv: str, cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(script), *argv], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def test_every_script_is_listed():
    assert {s.stem for s in SCRIPTS} == set(AN_OUTPUT)


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda s: s.stem)
def test_help(script, tmp_path):
    done = run(script, "--help", cwd=tmp_path, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "--out DIR" in done.stdout and "--force" in done.stdout
    assert list(tmp_path.iterdir()) == []  # --help writes nothing


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda s: s.stem)
def test_refuses_to_overwrite_without_force(script, tmp_path):
    out = tmp_path / "results"
    out.mkdir()
    existing = out / AN_OUTPUT[script.stem]
    existing.write_text("precious")
    done = run(script, "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "already exists; pass --force" in done.stderr
    assert existing.read_text() == "precious"
    assert sorted(p.name for p in out.iterdir()) == [existing.name]  # no work was done


def test_fig8_writes_into_out_by_default_and_force_replaces(tmp_path):
    script = ROOT / "paper_repro" / "fig8_eccentricity.py"
    done = run(script, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "out" / "fig8_eccentricity"
    assert sorted(p.name for p in out.iterdir()) == ["fig8_eccentricity.csv",
                                                     "fig8_eccentricity.png"]
    again = run(script, cwd=tmp_path)
    assert again.returncode == 2 and "already exists" in again.stderr
    (out / "fig8_eccentricity.csv").write_text("stale")
    forced = run(script, "--force", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert (out / "fig8_eccentricity.csv").read_text().startswith("patch,")
    assert not any(p.name.startswith(".") for p in out.iterdir())  # no temporary left


def test_fig9_one_object(tmp_path):
    out = tmp_path / "fig9"
    done = run(ROOT / "paper_repro" / "fig9_decomposition.py", "--objects", "duck",
               "--rms-factors", "0.5", "1", "16", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "fig9_decomposition.png", "fig9_duck.png", "fig9_levels.csv", "fig9_regions.csv",
        "fig9_summary.md"]
    assert (out / "fig9_duck.png").stat().st_size > 20_000
    with open(out / "fig9_levels.csv", newline="") as fh:
        levels = list(csv.DictReader(fh))
    assert [row["rms_factor"] for row in levels] == ["0.5", "1", "16"]
    assert [row["reference"] for row in levels] == ["False", "True", "False"]
    counts = [int(row["regions"]) for row in levels]
    assert counts == sorted(counts, reverse=True)  # coarser cuts merge regions
    reference = levels[1]
    assert int(reference["regions"]) == int(reference["ellipsoid"]) == 3  # body, head, beak
    with open(out / "fig9_regions.csv", newline="") as fh:
        body = next(csv.DictReader(fh))
    a, b, c = (float(v) for v in body["semi_axes_mm"].split())
    assert (a, b, c) == pytest.approx((28.0, 32.0, 45.0), rel=0.01)  # the generator's body
    assert float(body["ellipsoid_volume_mm3"]) == pytest.approx(4 / 3 * math.pi * a * b * c,
                                                                rel=1e-3)


def test_fig9_rejects_an_unknown_object(tmp_path):
    done = run(ROOT / "paper_repro" / "fig9_decomposition.py", "--objects", "teapot",
               "--out", str(tmp_path / "x"), cwd=tmp_path, timeout=60)
    assert done.returncode == 2 and "unknown built-in object teapot" in done.stderr


def test_fig10_both_contact_models_side_by_side(tmp_path):
    out = tmp_path / "fig10"
    done = run(ROOT / "paper_repro" / "fig10_results.py", "--objects", "seasoning_bottle",
               "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert {"fig10_seasoning_bottle.png", "fig10_seasoning_bottle_quadric.png",
            "fig10_candidates.csv", "fig10_ranking.md"} <= {p.name for p in out.iterdir()}
    with open(out / "fig10_candidates.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    by_model = {m: [r for r in rows if r["contact_model"] == m] for m in ("mesh", "quadric")}
    assert by_model["mesh"] and len(by_model["mesh"]) == len(by_model["quadric"])
    # The same candidates in both, valued from the other patch.
    assert {r["candidate"] for r in by_model["mesh"]} == {
        r["candidate"] for r in by_model["quadric"]}
    ranking = (out / "fig10_ranking.md").read_text()
    assert "## The best grasp under each contact model" in ranking
    line = next(row for row in ranking.splitlines() if row.startswith("| seasoning_bottle | 6"))
    assert line.count("#") == 2  # each model's best grasp
    quadric_only = run(ROOT / "paper_repro" / "fig10_results.py", "--objects", "sake_bottle",
                       "--contact-model", "quadric", "--out", str(tmp_path / "q"), cwd=tmp_path)
    assert quadric_only.returncode == 0, quadric_only.stderr
    assert (tmp_path / "q" / "fig10_sake_bottle_quadric.png").exists()
    assert not (tmp_path / "q" / "fig10_sake_bottle.png").exists()


def test_stress_model_study_tiny_run(tmp_path):
    out = tmp_path / "study"
    done = run(ROOT / "paper_repro" / "stress_model_study.py", "--quick", "--parts",
               "elongated", "clipped_strip", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "stress_model_study.csv", "stress_model_study.md", "stress_model_study.png"]
    with open(out / "stress_model_study.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["part"] for r in rows] == ["elongated", "clipped_strip"]
    for row in rows:
        assert row["decision"] in ("same", "near-tie", "changed")
        assert -1.0 <= float(row["kendall_tau"]) <= 1.0
        assert float(row["epsilon_winkler_best"]) >= float(row["epsilon_winkler_at_area_best"])
        if row["decision"] == "same":
            assert row["best_winkler"] == row["best_area"]
            assert float(row["epsilon_loss"]) == 0
    assert "## Per part" in (out / "stress_model_study.md").read_text()
    bad = run(ROOT / "paper_repro" / "stress_model_study.py", "--parts", "teapots",
              "--out", str(tmp_path / "x"), cwd=tmp_path, timeout=60)
    assert bad.returncode == 2 and "--parts" in bad.stderr
