"""Drake check: every ok candidate of the built-in objects, predicted against Drake's
hydroelastic contact (issue 15).

Each object is planned as `softgrasp plan NAME` does (default gripper, support, mu 0.5,
2 mm press); every ranked candidate is rebuilt in Drake (`softgrasp.simulate.drake_engine`:
compliant box pads pressed to the planned depth on the object's own triangles, Coulomb
friction mu; the plan's e_n is never an input) and its three slip tests run: `grip`
(the grip force that holds the weight), `torsion` (F mu (e_n1 + e_n2)) and `worst`
(2 F epsilon along the wrench ball's weakest direction), F twice the plan's
min_grip_force.

Each ratio simulated / predicted is split into three factors, from the exact limit of
Coulomb friction on a pressure distribution (`softgrasp.simulate.drake_model.limit_load`):
`ellipse` (that limit on the plan's own Winkler patch, over the soft cone's prediction:
the soft cone's ellipse against the true limit surface of the patch), `surface` (the limit
on Drake's contact surface over that on the Winkler patch: friction on the curved area,
the pressure's twist, facets) and `dynamics` (Drake's value over its surface's limit:
regularised friction, time stepping). Every disagreement beyond --band gets the cause
that dominates:

* `edge`: the grasp did not hold while squeezing: a patch cut by the pad's edge, whose
  pressure pushes the object out sideways;
* `ellipse`: the soft cone's elliptic limit against the distributed patch's (combined
  force and torsion);
* `curved area`, `twist` or `contact` (surface): friction acts on the curved surface,
  whose pressure integral exceeds the normal force; the pressure, normal to a surface
  that is not round under the pad, twists the object; Drake's e_n differs by > 2 %;
* `dynamics`.

Writes drake_check.csv and .md (one row per candidate and test, a summary per object and
test) and drake_check.png (the ratio and its three factors per object and test) into
--out. About 30 s per candidate (three tests) on this 2-core
machine with other jobs running: 47 minutes for the three built-in objects' 86.
--redraw CSV redraws the tables and figure from an earlier run.

Run from the repository root (needs `pip install 'softgrasp[drake]'`):
  .venv/bin/python experiments/drake_check.py [--objects duck box can] [--limit N]
  .venv/bin/python experiments/drake_check.py --out figures --force   (the repository's)
"""

# ruff: noqa: E402  (the command line is parsed before the numerical imports)
import argparse
import os

# --- 0. Command line (parsed before the numerical imports, so --help answers at once) ----
parser = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--out", metavar="DIR", default=os.path.join("out", "drake_check"),
                    help="folder for the outputs, created if missing (default: %(default)s "
                         "under the current folder; the repository's copies: --out figures)")
parser.add_argument("--force", action="store_true", help="overwrite outputs that exist")
parser.add_argument("--objects", nargs="+", default=["duck", "box", "can"],
                    help="built-in objects (default: %(default)s)")
parser.add_argument("--limit", type=int, default=None,
                    help="at most N candidates per object (default: every ok candidate)")
parser.add_argument("--redraw", metavar="CSV", default=None,
                    help="redraw the tables and figure from the drake_check.csv of an "
                         "earlier run instead of simulating (its objects, in its order)")
parser.add_argument("--band", type=float, default=0.03,
                    help="a ratio further than this from 1 is a disagreement to explain "
                         "(default: %(default)s)")
args = parser.parse_args()

from softgrasp.outputs import atomic_output, atomic_write, check_outputs

os.makedirs(args.out, exist_ok=True)
TABLE_CSV = os.path.join(args.out, "drake_check.csv")
TABLE_MD = os.path.join(args.out, "drake_check.md")
FIGURE = os.path.join(args.out, "drake_check.png")
try:
    check_outputs([(TABLE_CSV, ()), (TABLE_MD, ()), (FIGURE, (".png",))], args.force,
                  inputs=[args.redraw])
except ValueError as error:
    parser.error(str(error))

import csv
import importlib.metadata
import math
import time

import numpy as np

from softgrasp.planner import plan
from softgrasp.simulate import grasp_from_candidate
from softgrasp.simulate.drake_engine import run_drake_tests
from softgrasp.simulate.drake_model import DrakeSettings, import_pydrake

if not args.redraw:
    try:
        import_pydrake()
    except ImportError as error:
        parser.exit(2, f"drake_check: {error}\n")
try:
    DRAKE_VERSION = importlib.metadata.version("drake")
except importlib.metadata.PackageNotFoundError:
    DRAKE_VERSION = "(not installed)"
MM = 1000.0
TESTS = ("grip", "torsion", "worst")


def cause(row: dict) -> str:
    """Why a test disagrees by more than --band: the factor of simulated / predicted that
    dominates (see the module docstring)."""
    if row["outcome"] == "unstable":
        return "edge" if "lost contact" in row["instability"] else "unstable"
    if not abs(row["ratio"] - 1.0) > args.band:
        return ""
    factors = {"ellipse": row["ellipse"], "surface": row["surface"],
               "dynamics": row["dynamics"]}
    name = max(factors, key=lambda k: abs(math.log(factors[k]))
               if np.isfinite(factors[k]) and factors[k] > 0 else -1.0)
    if name == "surface":
        if abs(row["twist_share"]) > abs(row["curved_area_factor"] - 1.0):
            return "twist"
        return "curved area" if abs(row["en_ratio"] - 1.0) <= 0.02 else "contact"
    return name


def row_of(name, candidate, test, seconds) -> dict:
    d = test.details
    limit = d.get("predicted_by_limit_surface", math.nan)
    winkler = d.get("predicted_by_winkler_limit", math.nan)
    drake_en = np.array(d.get("drake_en_m", [math.nan, math.nan]), dtype=float)
    plan_en = np.array([c.en for c in candidate.contacts], dtype=float)
    twist = d.get("pressure_twist_about_closing_Nm", 0.0)
    row = {
        "object": name, "rank": candidate.rank, "candidate": candidate.index,
        "surface_type": candidate.surface, "test": test.test, "unit": test.unit,
        "outcome": test.outcome, "predicted": test.predicted, "simulated": test.simulated,
        "ratio": test.ratio,
        # simulated / predicted = ellipse * surface * dynamics:
        "ellipse": winkler / test.predicted,  # exact friction limit on the plan's patch
        "surface": limit / winkler,  # ... on Drake's contact surface, over that
        "dynamics": test.simulated / limit,  # Drake's run against its own limit
        "soft_cone_on_drake": d.get("predicted_on_drake_surface", math.nan) / test.predicted,
        "en_ratio": float(np.mean(drake_en / plan_en)),
        "curved_area_factor": float(np.mean(d.get("curved_area_factor", [math.nan]))),
        "twist_share": -twist / test.predicted if test.test == "torsion" else 0.0,
        "contact_offset_mm": float(np.max(d.get("contact_offset_m", [math.nan]))) * MM,
        "clipped": any(bool(contact.clipped) for contact in candidate.contacts),
        "held_at_1.1": test.held_at_1_1, "slipped_at_0.9": test.slipped_at_0_9,
        "seconds": seconds, "instability": test.instability,
    }
    row["cause"] = cause(row)
    return row


# --- 1. Plan and test every ok candidate (or read an earlier run) ---------------------
def simulate_all() -> list:
    """Plan each object and run the three tests on every ok candidate."""
    settings = DrakeSettings()
    rows = []
    for name in args.objects:
        result = plan(name)
        ranked = result.ranked[: args.limit] if args.limit else result.ranked
        for candidate in ranked:
            grasp = grasp_from_candidate(candidate, result.surface, result.gripper, result.object,
                                         result.settings, "probe")
            for name_of_test in TESTS:
                t0 = time.perf_counter()
                (test,) = run_drake_tests(grasp, (name_of_test,), 2.0 * grasp.min_grip_force,
                                          settings)
                rows.append(row_of(name, candidate, test, time.perf_counter() - t0))
                last = rows[-1]
                print(f"{name} rank {candidate.rank} {test.test}: ratio {last['ratio']:.4f} = "
                      f"ellipse {last['ellipse']:.4f} x surface {last['surface']:.4f} x "
                      f"dynamics {last['dynamics']:.4f} {last['cause']} "
                      f"({last['seconds']:.1f} s)", flush=True)
        print(f"{name}: {len(ranked)} ok candidates by {time.perf_counter() - start:.0f} s")
    return rows


def read_rows(path: str) -> list:
    """The rows of an earlier drake_check.csv, numbers as floats and flags as bools."""
    flags = {"True": True, "False": False, "": None}
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        for key, value in row.items():
            if key in ("clipped", "held_at_1.1", "slipped_at_0.9"):
                row[key] = flags.get(value, value)
            elif key not in ("object", "surface_type", "test", "unit", "outcome",
                             "instability", "cause"):
                row[key] = float(value) if value else math.nan
    return rows


start = time.perf_counter()
if args.redraw:
    rows = read_rows(args.redraw)
    args.objects = list(dict.fromkeys(r["object"] for r in rows))
else:
    rows = simulate_all()

# --- 2. Tables -----------------------------------------------------------------------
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


def summary_lines():
    lines = [f"| object | test | n | with a result | ratio min | median | max | within "
             f"{args.band:.0%} | ellipse | surface | dynamics | causes beyond the band |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in args.objects:
        for test in TESTS:
            chosen = [r for r in rows if r["object"] == name and r["test"] == test]
            if not chosen:
                continue
            ratio = np.array([r["ratio"] for r in chosen], dtype=float)
            held = [r for r in chosen if r["outcome"] != "unstable"]
            causes = {}
            for r in chosen:
                if r["cause"]:
                    causes[r["cause"]] = causes.get(r["cause"], 0) + 1
            finite = ratio[np.isfinite(ratio)]
            span = (f"{np.nanmin(finite):.4f} | {np.nanmedian(finite):.4f} | "
                    f"{np.nanmax(finite):.4f}" if finite.size else "- | - | -")
            inside = int(np.sum(np.abs(finite - 1.0) <= args.band))
            spreads = []
            for key in ("ellipse", "surface", "dynamics"):
                values = np.array([r[key] for r in chosen], dtype=float)
                values = values[np.isfinite(values)]
                spreads.append(f"{values.min():.4f}-{values.max():.4f}" if values.size
                               else "-")
            lines.append(f"| {name} | {test} | {len(chosen)} | {len(held)} | {span} | "
                         f"{inside} | {' | '.join(spreads)} | "
                         f"{', '.join(f'{k} {v}' for k, v in sorted(causes.items())) or '-'} |")
    return lines


def write_markdown(fh):
    fh.write("# Drake check: predicted against Drake hydroelastic slip tests\n\n"
             f"Generated by `experiments/drake_check.py` (pydrake {DRAKE_VERSION}, "
             "default DrakeSettings; see docs/drake_engine.md). Forces in N, torques in "
             "N*m; ratio = simulated / predicted = ellipse x surface x dynamics: ellipse, "
             "the exact Coulomb limit on the plan's Winkler patch over the soft cone's "
             "prediction; surface, the exact limit on Drake's contact surface over that; "
             "dynamics, Drake's simulated value over its surface's limit. "
             "soft_cone_on_drake: the soft cone with Drake's contact; en_ratio: Drake's "
             "e_n (projected on the pad) over the plan's; twist_share: the pressure's "
             "twist over the predicted torsion. 'with a result': the others did not hold "
             "while squeezing (cause edge).\n\n## Summary\n\n")
    fh.write("\n".join(summary_lines()) + "\n\n## Every test\n\n")
    fh.write("| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n")
    for row in rows:
        fh.write("| " + " | ".join(cell(row[c]).replace("|", "/") for c in COLUMNS) + " |\n")


atomic_write(TABLE_MD, write_markdown)
print("\n".join(summary_lines()))

# --- 3. Figure ------------------------------------------------------------------------
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

figure, axes = plt.subplots(1, 4, figsize=(15, 4.2), sharey=True)
markers = {"grip": "o", "torsion": "s", "worst": "^"}
colours = {"grip": "tab:blue", "torsion": "tab:orange", "worst": "tab:green"}
panels = (("ratio", "simulated / predicted"),
          ("ellipse", "ellipse: Coulomb limit on the plan's patch\n/ soft cone"),
          ("surface", "surface: limit on Drake's surface\n/ limit on the plan's patch"),
          ("dynamics", "dynamics: simulated\n/ limit on Drake's surface"))
for ax, (key, title) in zip(axes, panels, strict=True):
    for i, name in enumerate(args.objects):
        for test in TESTS:
            values = [r[key] for r in rows if r["object"] == name and r["test"] == test
                      and np.isfinite(r[key])]
            jitter = i + 0.25 * (TESTS.index(test) - 1)
            ax.scatter(np.full(len(values), jitter), values, marker=markers[test], s=18,
                       color=colours[test], label=test if i == 0 else None, alpha=0.7)
    ax.axhspan(1 - args.band, 1 + args.band, color="0.9", zorder=0)
    ax.axhline(1.0, color="0.4", lw=0.8)
    failed = [sum(r["object"] == name and r["outcome"] == "unstable" and r["test"] == "grip"
                  for r in rows) for name in args.objects]
    ax.set_xticks(range(len(args.objects)),
                  [f"{name}\n({n} did not hold)" if n else name
                   for name, n in zip(args.objects, failed, strict=True)])
    ax.set_title(title, fontsize=9)
axes[0].set_ylabel("ratio")
axes[0].legend(fontsize=8)
figure.suptitle(f"Drake hydroelastic slip tests on the ok candidates (band ±{args.band:.0%})",
                fontsize=11)
figure.tight_layout()


with atomic_output(FIGURE) as tmp:
    figure.savefig(tmp, dpi=130)
print(f"wrote {TABLE_CSV}, {TABLE_MD}, {FIGURE} in {time.perf_counter() - start:.0f} s")
