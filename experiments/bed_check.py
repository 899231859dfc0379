"""Bed check: every ok candidate of the built-in objects, predicted against pads of contacts.

For each object (default: `duck`, `box`, `can`, `mug`, planned as `softgrasp plan NAME`
does), every ok candidate is rebuilt with the `mujoco-bed` engine (see
`softgrasp.simulate.bed`): each pad a Winkler bed of point contacts pressed into the mesh,
Coulomb friction mu, no torsional friction and the plan's e_n never read. The three
slip tests run (`grip`, `torsion`, `worst`, as `softgrasp simulate`), and each ratio
simulated / predicted is split into three factors (`softgrasp.simulate.bed_limit`):

* `sim/limit`: MuJoCo against the exact Coulomb limit of the bed's own squeezed
  pressure field (the onset reading, creep, the field moving under load);
* `limit/cone`: that exact limit against the soft cone at the bed's own e_n (the
  ellipsoid that stands in for the limit surface);
* `cone/plan`: the soft cone at the bed's e_n against the plan's prediction (the
  pressure field against the plan's Winkler patch: grid, curved versus projected area,
  pad edge).

Every ratio more than 3 % from 1 is given the factor that carries it (`cause`), or
`squeezed out` when the beds pushed the object out before any load (a pad edge on a
slope steeper than atan(mu)).

Writes bed_check.csv and .md (one row per candidate and test) and bed_check.png (the
ratio distributions and their factors) into --out, and prints a summary. About 15
minutes for the four objects at the default resolution on one core.

Run from the repository root:
  .venv/bin/python experiments/bed_check.py [--objects duck box] [--limit N] [--resolution R]
  .venv/bin/python experiments/bed_check.py --out figures --force   (the repository's)
"""

# ruff: noqa: E402  (the command line is parsed before the numerical imports)
import argparse
import os

# --- 0. Command line (parsed before the numerical imports, so --help answers at once) ----
parser = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--out", metavar="DIR", default=os.path.join("out", "bed_check"),
                    help="folder for the outputs, created if missing (default: %(default)s "
                         "under the current folder; the repository's copies: --out figures)")
parser.add_argument("--force", action="store_true", help="overwrite outputs that exist")
parser.add_argument("--objects", nargs="+", default=["duck", "box", "can", "mug"],
                    metavar="NAME", help="built-in objects (default: %(default)s)")
parser.add_argument("--limit", type=int, default=None,
                    help="at most N candidates per object (default: every ok candidate)")
parser.add_argument("--resolution", type=int, default=16,
                    help="bed nodes along a pad window's longer side (default: %(default)s)")
parser.add_argument("--band", type=float, default=0.03,
                    help="|ratio - 1| beyond which a test is explained (default: %(default)s)")
args = parser.parse_args()

# Every output checked before any work (and before the slow imports).
from softgrasp.outputs import atomic_output, atomic_write, check_outputs

os.makedirs(args.out, exist_ok=True)
TABLE_CSV = os.path.join(args.out, "bed_check.csv")
TABLE_MD = os.path.join(args.out, "bed_check.md")
FIGURE = os.path.join(args.out, "bed_check.png")
try:
    check_outputs([(TABLE_CSV, ()), (TABLE_MD, ()), (FIGURE, (".png",))], args.force)
except ValueError as error:
    parser.error(str(error))

import csv
import math
import time

import numpy as np

from softgrasp.planner import plan
from softgrasp.simulate import TESTS, BedSettings, grasp_from_candidate
from softgrasp.simulate.bed_check import run_bed_tests

SETTINGS = BedSettings(resolution=args.resolution)
FACTORS = ("sim/limit", "limit/cone", "cone/plan")


def factors(test) -> dict:
    """The ratio's three factors (NaN where a prediction failed)."""
    d = test.details
    limit = d.get("predicted_by_bed_limit", math.nan)
    cone = d.get("predicted_by_soft_cone_at_bed_en", math.nan)
    return {"sim/limit": test.simulated / limit, "limit/cone": limit / cone,
            "cone/plan": cone / test.predicted}


def cause(test, parts: dict) -> str:
    if test.details.get("squeezed_out"):
        return "squeezed out"
    if not math.isfinite(test.ratio) or abs(test.ratio - 1) <= args.band:
        return ""
    known = {k: abs(math.log(v)) for k, v in parts.items() if math.isfinite(v) and v > 0}
    return max(known, key=known.get) if known else "no prediction"


# --- 1. Plan, rebuild and test every ok candidate -------------------------------------
rows = []
start = time.perf_counter()
for name in args.objects:
    t0 = time.perf_counter()
    result = plan(name)
    ranked = result.ranked[: args.limit] if args.limit else result.ranked
    for candidate in ranked:
        grasp = grasp_from_candidate(candidate, result.surface, result.gripper,
                                     result.object, result.settings, "probe")
        clipped = "/".join("y" if c.clipped else "n" for c in candidate.contacts)
        t1 = time.perf_counter()
        for test in run_bed_tests(grasp, TESTS, None, SETTINGS):
            bed = test.details["bed"]
            parts = factors(test)
            plan_en = np.array([c.en for c in grasp.contacts])
            rows.append({
                "object": name, "region": candidate.segment_id, "surface": candidate.surface,
                "candidate": candidate.index, "rank": candidate.rank, "test": test.test,
                "unit": test.unit, "predicted": test.predicted, "simulated": test.simulated,
                "ratio": test.ratio, **parts, "cause": cause(test, parts),
                "pressure_en/plan": float(np.mean(np.array(bed["en_m"]) / plan_en)),
                "friction_en/plan": float(np.mean(np.array(bed["friction_en_m"]) / plan_en)),
                "winkler_en/plan": float(np.mean(np.array(bed["winkler_en_m"]) / plan_en)),
                "plan_en_mm": "/".join(f"{1e3 * e:.3f}" for e in plan_en),
                "clipped": clipped, "nodes": "/".join(str(n) for n in bed["nodes"]),
                "press_mm": "/".join(f"{1e3 * p:.3f}" for p in bed["press_m"]),
                "held_at_1.1": test.held_at_1_1, "slipped_at_0.9": test.slipped_at_0_9,
                "squeezed_out": bool(test.details.get("squeezed_out")),
                "instability": test.instability, "seconds": time.perf_counter() - t1,
            })
    print(f"{name}: {len(ranked)} ok candidates in {time.perf_counter() - t0:.0f} s "
          f"(total {time.perf_counter() - start:.0f} s)", flush=True)

# --- 2. Table -------------------------------------------------------------------------
COLUMNS = list(rows[0])


def cell(value):
    if isinstance(value, float):
        return "" if not np.isfinite(value) else f"{value:.6g}"
    return "" if value is None else str(value)


def write_csv(fh):
    writer = csv.DictWriter(fh, fieldnames=COLUMNS)
    writer.writeheader()
    writer.writerows({k: cell(v) for k, v in row.items()} for row in rows)


atomic_write(TABLE_CSV, write_csv)


def spread(values) -> str:
    values = np.array([v for v in values if np.isfinite(v)], dtype=float)
    if not len(values):
        return "-"
    return f"{values.min():.4f}, {np.median(values):.4f}, {values.max():.4f}"


def summary_lines():
    band = f"{100 * args.band:g} %"
    lines = [f"| test | n | ratio min, median, max | within {band} | squeezed out | "
             "sim/limit | limit/cone | cone/plan | causes beyond the band |",
             "|---|---|---|---|---|---|---|---|---|"]
    for test in TESTS:
        chosen = [r for r in rows if r["test"] == test]
        held = [r for r in chosen if not r["squeezed_out"]]
        within = sum(abs(r["ratio"] - 1) <= args.band for r in held
                     if np.isfinite(r["ratio"]))
        causes: dict = {}
        for r in chosen:
            if r["cause"]:
                causes[r["cause"]] = causes.get(r["cause"], 0) + 1
        lines.append(
            f"| {test} | {len(chosen)} | {spread(r['ratio'] for r in held)} | {within} | "
            f"{len(chosen) - len(held)} | " + " | ".join(spread(r[f] for r in held)
                                                         for f in FACTORS)
            + " | " + (", ".join(f"{k}: {v}" for k, v in sorted(causes.items())) or "-")
            + " |")
    return lines


def write_markdown(fh):
    fh.write("# Bed check: predicted against pads of compliant point contacts\n\n"
             "Generated by `experiments/bed_check.py` (`softgrasp simulate --engine "
             f"mujoco-bed`, bed resolution {args.resolution}; the plan's e_n is not read). "
             "Forces in N, torques in N*m. ratio = simulated / predicted = sim/limit x "
             "limit/cone x cone/plan (see the script's docstring and "
             "docs/physics_check.md); `*_en/plan`: the bed's e_n over the plan's (pressure "
             "field, with each node's friction, and the bed grid's own Winkler e_n before "
             "simulation). Ratios and factors exclude the squeezed-out grasps.\n\n"
             "## Summary\n\n")
    fh.write("\n".join(summary_lines()) + "\n\n## Every test\n\n")
    fh.write("| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n")
    for row in rows:
        fh.write("| " + " | ".join(cell(row[c]) for c in COLUMNS) + " |\n")


atomic_write(TABLE_MD, write_markdown)

# --- 3. Figure ------------------------------------------------------------------------
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

fig, axes = plt.subplots(2, 3, figsize=(13, 7.5))
for column, test in enumerate(TESTS):
    held = [r for r in rows if r["test"] == test and not r["squeezed_out"]
            and np.isfinite(r["ratio"])]
    top, bottom = axes[0, column], axes[1, column]
    ratios = np.array([r["ratio"] for r in held])
    if len(ratios):
        top.hist(ratios, bins=np.linspace(min(0.9, ratios.min()), max(1.1, ratios.max()), 41),
                 color="tab:blue")
    top.axvspan(1 - args.band, 1 + args.band, color="0.85", zorder=0)
    top.set(xlabel="simulated / predicted", ylabel="tests",
            title=f"{test}: {len(held)} held, "
                  f"{sum(r['squeezed_out'] for r in rows if r['test'] == test)} squeezed out")
    for k, factor in enumerate(FACTORS):
        values = np.array([r[factor] for r in held])
        bottom.scatter(np.full(len(values), k) + np.linspace(-0.2, 0.2, len(values)),
                       values, s=10, label=factor)
    bottom.axhspan(1 - args.band, 1 + args.band, color="0.85", zorder=0)
    bottom.axhline(1.0, color="k", lw=0.8)
    bottom.set_xticks(range(len(FACTORS)), FACTORS)
    bottom.set(ylabel="factor of the ratio", title="where the ratio comes from")
fig.suptitle(f"Bed check on {', '.join(args.objects)}: mujoco-bed slip tests against the "
             "plan", fontsize=11)
fig.tight_layout()
with atomic_output(FIGURE) as tmp:
    fig.savefig(tmp, dpi=120)
print("\n".join(summary_lines()))
print(f"wrote {TABLE_CSV}, {TABLE_MD} and {FIGURE} ({len(rows)} rows) in "
      f"{time.perf_counter() - start:.0f} s")
