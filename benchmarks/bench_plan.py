"""End-to-end ``plan`` timings on every built-in object, side by side in one run.

For each object: ``plan(name)`` from the name (loading, decomposition, postures, patches,
collision, quality), the median of REPEATS runs after one warm-up run (numba and the
solvers compile or cache on first use), and the median time of each stage. Target: the
duck in under 2 s, decomposition included.

Run: .venv/bin/python benchmarks/bench_plan.py
"""

import statistics
import sys
import time

from softgrasp.objects import builtin_names
from softgrasp.planner import plan

REPEATS = 3
STAGES = ("decompose", "patches", "collision", "quality")
TARGET_S = 2.0


def time_plan(name):
    totals, stages, result = [], {s: [] for s in STAGES}, None
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = plan(name)
        totals.append(time.perf_counter() - start)
        for s in STAGES:
            stages[s].append(result.timings.get(s, 0.0))
    return (statistics.median(totals), {s: statistics.median(v) for s, v in stages.items()},
            result)


def main():
    names = [n for n in builtin_names() if len(sys.argv) < 2 or n in sys.argv[1:]]
    plan(names[0])  # warm-up: compiled kernels, solver caches
    print(f"plan() end to end, median of {REPEATS} (seconds; stages from PlanResult.timings)")
    header = f"{'object':<17} {'total':>6} " + " ".join(f"{s:>9}" for s in STAGES)
    print(header + f" {'cands':>5} {'ok':>4} {'evaluated':>9}")
    rows = {}
    for name in names:
        total, stages, result = time_plan(name)
        rows[name] = total
        counts = result.counts()
        evaluated = sum(c.quality is not None for c in result.candidates)
        print(f"{name:<17} {total:>6.2f} " + " ".join(f"{stages[s]:>9.3f}" for s in STAGES)
              + f" {len(result.candidates):>5} {counts['ok']:>4} {evaluated:>9}")
    if "duck" in rows:
        verdict = "meets" if rows["duck"] < TARGET_S else "misses"
        print(f"duck: {rows['duck']:.2f} s end to end, {verdict} the {TARGET_S:.0f} s target; "
              "ratios to the duck: "
              + ", ".join(f"{n} {t / rows['duck']:.2f}" for n, t in rows.items()))


if __name__ == "__main__":
    main()
