"""Study 6: does the ranking pick grasps that hold? Lift and shake against baseline planners.

Two sweeps with a [lift] table (softgrasp.simulate.lift_study): the built-in objects
(lift_benchmark.toml) and the first --limit of pybullet_data's procedural meshes
(lift_benchmark_random.toml). On every object each planner's first five distinct
placements are executed in MuJoCo on the bed pads (no e_n from the plan): the object on a
table, a squeeze of 2x the grasp's min_grip_force (--grip-force N: a fixed squeeze
instead), lift 10 cm at 5 m/s^2, hold, shake along and about the hand's axes, hold.
Planners: ours (epsilon with the Winkler e_n), area (area-only e_n), point (hard point
contacts' epsilon in their 5-D span), polyhedral (20-edge epsilon), random (a seeded
random ok candidate), antipodal (sampled antipodal pairs ranked by the point epsilon).

Writes into --out: PREFIX.csv (one row per planner: the contract columns planner, objects,
trials, top1_success, top1_low, top1_high, top5_success, top5_low, top5_high,
seconds_per_trial, then objects_total, top1_of_all, coverage), PREFIX.png,
PREFIX_details.csv (outcomes by planner and phase, paired McNemar tests against ours, the
least squeeze's rank correlation) and PREFIX_trials.csv (every executed placement's row).
The sweeps go to OUT/sweeps/PREFIX/{builtin,random}/ (resumable).

Run from the repository root:
  .venv/bin/python experiments/lift_benchmark.py --limit 20        (writes out/lift_benchmark/)
  .venv/bin/python experiments/lift_benchmark.py --out figures --force --limit 300
                                                        (the repository's copies, ~30 min)
"""

# ruff: noqa: E402  (the command line is parsed before the numerical imports)
import argparse
import os

from _study_cli import HERE

parser = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--out", metavar="DIR", default=os.path.join("out", "lift_benchmark"),
                    help="folder for the table and figure (default: %(default)s)")
parser.add_argument("--sweep", metavar="DIR", default=None,
                    help="the sweeps' folder, resumed (default: OUT/sweeps/PREFIX)")
parser.add_argument("--prefix", default=None,
                    help="output name prefix (default lift_benchmark, or "
                         "lift_benchmark_fixed with --grip-force)")
parser.add_argument("--limit", type=int, default=300,
                    help="procedural objects from random_urdfs (default %(default)s)")
parser.add_argument("--grip-force", type=float, default=None, metavar="N",
                    help="a fixed squeeze per pad, N, instead of 2x min_grip_force")
parser.add_argument("--executor", default="process", choices=("serial", "process", "dask"))
parser.add_argument("--workers", type=int, default=2)
parser.add_argument("--force", action="store_true", help="overwrite the outputs")
args = parser.parse_args()
PREFIX = args.prefix or ("lift_benchmark_fixed" if args.grip_force else "lift_benchmark")
TABLE = os.path.join(args.out, f"{PREFIX}.csv")
FIGURE = os.path.join(args.out, f"{PREFIX}.png")
DETAILS = os.path.join(args.out, f"{PREFIX}_details.csv")
TRIALS = os.path.join(args.out, f"{PREFIX}_trials.csv")
SWEEP = args.sweep or os.path.join(args.out, "sweeps", PREFIX)

from softgrasp.outputs import check_outputs

os.makedirs(args.out, exist_ok=True)
try:
    check_outputs([(TABLE, (".csv",)), (FIGURE, (".png",)), (DETAILS, (".csv",)),
                   (TRIALS, (".csv",))], args.force)
except ValueError as error:
    parser.error(str(error))

import collections
import csv
import dataclasses

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats

from softgrasp.outputs import atomic_output, atomic_write
from softgrasp.simulate.lift_study import PLANNERS
from softgrasp.simulate.lift_table import (
    BENCHMARK_COLUMNS,
    benchmark_rows,
    min_squeeze_correlation,
    planner_trials,
)
from softgrasp.sweep import load_config, run_sweep
from softgrasp.sweep.analysis import read_table

# --- 1. The two sweeps (the [lift] table runs the study on every object) --------------------
tables = {}
for part, name, limit in (("builtin", "lift_benchmark.toml", None),
                          ("random", "lift_benchmark_random.toml", args.limit)):
    config = load_config(os.path.join(HERE, name))
    lift = dict(config.lift or {})
    if args.grip_force is not None:
        lift["grip_force"] = args.grip_force
    config = dataclasses.replace(config, objects=config.objects[:limit], lift=lift)
    folder = os.path.join(SWEEP, part)
    summary = run_sweep(config, folder, executor=args.executor, workers=args.workers)
    print(f"{part}: {summary.done} objects done, {summary.failed} failed, "
          f"{summary.seconds:.0f} s")
    tables[part] = read_table(os.path.join(folder, "results.csv"))
    points = read_table(os.path.join(folder, "points.csv"))
    failed = [e for o, e in zip(points["outcome"], points["error"], strict=True) if o != "done"]
    if failed:
        print(f"  failed points: {collections.Counter(e.split(':')[0] for e in failed)}")
    tables[part + "_points"] = points

# One table of both parts (the same columns; a part's missing column is empty).
columns = sorted(set(tables["builtin"]) | set(tables["random"]))
table = {c: list(tables["builtin"].get(c, [None] * len(tables["builtin"]["point_id"])))
         + list(tables["random"].get(c, [None] * len(tables["random"]["point_id"])))
         for c in columns}
studied = len(tables["builtin_points"]["point_id"]) + len(tables["random_points"]["point_id"])

# The executed rows alone, with what the analysis reads: the sweeps' results.csv (every ok
# candidate of every planner, ~80 MB) stay in the sweep folders, not in figures/.
KEPT = ("point_id", "object", "family", "index", "surface", "placement", "epsilon",
        "epsilon_ciocarlie", "epsilon_fc", "point_epsilon", "min_grip_force",
        "contacts.0.en", "contacts.1.en", "contacts.0.en_ciocarlie", "contacts.1.en_ciocarlie",
        "contacts.0.area", "contacts.1.area", *(f"rank_{p}" for p in PLANNERS),
        "lift_tried", "lift_success", "lift_outcome", "lift_phase", "lift_grip_force",
        "lift_max_translation", "lift_max_rotation", "lift_lifted", "lift_seconds",
        "min_squeeze_multiple", "min_squeeze_trials")


def write_trials(fh):
    writer = csv.writer(fh)
    writer.writerow(KEPT)
    for i in range(len(table["point_id"])):
        if table["lift_tried"][i] in (True, "True", "true"):
            writer.writerow(["" if table[c][i] is None else table[c][i] for c in KEPT])


atomic_write(TRIALS, write_trials)

# --- 2. The benchmark table: top-1 and top-5 success per planner -----------------------------
rows = benchmark_rows(table, top=5, planners=PLANNERS)
for r in rows:  # objects without any ok grasp of any planner count in objects_total too
    r["objects_total"] = studied
    r["top1_of_all"] = r["top1_success"] * r["objects"] / studied
    r["coverage"] = r["objects"] / studied
print(f"{studied} objects studied")
print(f"{'planner':<11}{'objects':>8}{'trials':>7}{'top-1':>8}{'95% CI':>16}{'top-5':>8}"
      f"{'95% CI':>16}{'s/trial':>9}")
for r in rows:
    print(f"{r['planner']:<11}{r['objects']:>8}{r['trials']:>7}{r['top1_success']:>8.3f}"
          f"  [{r['top1_low']:.3f}, {r['top1_high']:.3f}]{r['top5_success']:>8.3f}"
          f"  [{r['top5_low']:.3f}, {r['top5_high']:.3f}]{r['seconds_per_trial']:>9.3f}")


def write_table(fh):
    writer = csv.DictWriter(fh, fieldnames=list(BENCHMARK_COLUMNS))
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


atomic_write(TABLE, write_table)

# --- 3. Why grasps fail, per planner; where ours loses; the least squeeze ---------------------
outcomes = {}
for planner in PLANNERS:
    counter, counted = collections.Counter(), set()
    rank = table[f"rank_{planner}"]
    for i in range(len(rank)):
        if rank[i] == 1 and table["point_id"][i] not in counted:  # twins: once per object
            counted.add(table["point_id"][i])
            counter[f"{table['lift_outcome'][i]} {table['lift_phase'][i] or ''}".strip()] += 1
    outcomes[planner] = counter
    print(f"{planner}: first placements by outcome {dict(counter.most_common())}")
firsts = {p: {k: v[0][1] for k, v in planner_trials(table, p, 1).items()} for p in PLANNERS}
losses = {p: sorted(k for k in firsts["ours"] if not firsts["ours"][k] and firsts[p].get(k))
          for p in PLANNERS if p != "ours"}
# Paired on the objects both planners grasped: exact McNemar test on the discordant ones.
paired = {}
for p in PLANNERS:
    if p == "ours":
        continue
    both = [k for k in firsts["ours"] if k in firsts[p]]
    lost = sum(1 for k in both if not firsts["ours"][k] and firsts[p][k])
    won = sum(1 for k in both if firsts["ours"][k] and not firsts[p][k])
    p_value = stats.binomtest(lost, lost + won).pvalue if lost + won else 1.0
    paired[p] = (len(both), won, lost, p_value)
    print(f"ours vs {p} on {len(both)} shared objects: ours held where it failed {won}, "
          f"failed where it held {lost} (exact McNemar p = {p_value:.3g})")
object_of = dict(zip(table["point_id"], table["object"], strict=True))
for p, lost in losses.items():
    names = [os.path.basename(str(object_of[k])) for k in lost]
    print(f"ours failed where {p} held ({len(lost)}): {', '.join(names[:12])}"
          + (" ..." if len(names) > 12 else ""))
by_surface = {}  # the first placement's success by the kind of surface it grasps
for planner in ("ours", "area", "antipodal"):
    counts: dict = collections.defaultdict(lambda: [0, 0])
    counted = set()
    rank = table[f"rank_{planner}"]
    for i in range(len(rank)):
        if rank[i] == 1 and table["point_id"][i] not in counted:
            counted.add(table["point_id"][i])
            counts[table["surface"][i]][0] += table["lift_success"][i] in (True, "True")
            counts[table["surface"][i]][1] += 1
    by_surface[planner] = dict(counts)
    print(f"{planner}: first placements held by surface: " + ", ".join(
        f"{k} {h}/{n}" for k, (h, n) in sorted(counts.items())))
correlation = min_squeeze_correlation(table)
print(f"least squeeze of ours' first placement on {correlation['objects']} objects: held within "
      f"0.25-8x on {correlation['held_in_range']} (never {correlation['never_held']}); "
      f"Spearman rho(predicted min_grip_force, simulated least squeeze) = "
      f"{correlation['spearman_rho']:.3f} (p {correlation['p_value']:.2g}); median ratio "
      f"simulated/predicted {correlation['median_ratio']:.3f}")


def write_details(fh):
    writer = csv.writer(fh)
    writer.writerow(["quantity", "planner", "value"])
    for planner, counter in outcomes.items():
        for key, n in counter.most_common():
            writer.writerow([f"first placement: {key}", planner, n])
    for planner, lost in losses.items():
        writer.writerow(["ours failed, this planner held", planner, len(lost)])
    for planner, (n, won, _lost, p_value) in paired.items():
        writer.writerow(["paired objects (ours and this planner)", planner, n])
        writer.writerow(["ours held, this planner failed", planner, won])
        writer.writerow(["exact McNemar p (ours vs this planner)", planner, f"{p_value:.4g}"])
    for planner, counts in by_surface.items():
        for surface, (held, n) in sorted(counts.items()):
            writer.writerow([f"first placement on {surface}: held / tried", planner,
                             f"{held}/{n}"])
    for key, value in correlation.items():
        writer.writerow([f"least squeeze: {key}", "ours", value])


atomic_write(DETAILS, write_details)

# --- 4. Figure: success with intervals; the least squeeze against the prediction ------------
fig, axes = plt.subplots(1, 2, figsize=(13, 4.6))
x = np.arange(len(rows))
for offset, key, label in ((-0.18, "top1", "top-1"), (0.18, "top5", "top-5 (mean)")):
    values = np.array([r[f"{key}_success"] for r in rows])
    errors = np.array([[v - r[f"{key}_low"], r[f"{key}_high"] - v]
                       for v, r in zip(values, rows, strict=True)]).T
    axes[0].bar(x + offset, values, 0.36, yerr=errors, capsize=3, label=label)
axes[0].set_xticks(x, [f"{r['planner']}\n({r['objects']})" for r in rows])
axes[0].set(ylim=(0, 1.05), ylabel="fraction held through lift and shakes",
            title=f"lift and shake on {studied} objects (95 % intervals)")
axes[0].legend(loc="lower right")
multiple = np.asarray(table["min_squeeze_multiple"], dtype=float)
predicted = np.asarray(table["min_grip_force"], dtype=float)
held = np.isfinite(multiple)
axes[1].loglog(predicted[held], multiple[held] * predicted[held], ".", alpha=0.6)
line = np.array([np.nanmin(predicted[held]), np.nanmax(predicted[held])]) if held.any() else []
if len(line):
    axes[1].loglog(line, line, "k--", lw=1, label="simulated = predicted")
    axes[1].loglog(line, line * (9.80665 + 5.0) / 9.80665, "k:", lw=1,
                   label="x (g + a) / g: the lift's acceleration")
    axes[1].legend()
axes[1].set(xlabel="predicted min_grip_force, N", ylabel="simulated least squeeze, N",
            title=f"ours' first placement (Spearman rho {correlation['spearman_rho']:.2f})")
fig.tight_layout()
with atomic_output(FIGURE) as tmp:
    fig.savefig(tmp, dpi=130)
print(f"wrote {TABLE}, {DETAILS}, {TRIALS} and {FIGURE}")
