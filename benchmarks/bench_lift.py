"""Cost of one lift-and-shake trial (issue 16), side by side in one run.

Trials of the built-in box's and duck's best grasps (planned once, not timed) at the
default bed resolution (8 nodes along a pad's window) against the slip tests' 16, and a
failing trial (a squeeze of 0.3x min_grip_force: it ends at the first slip). Best of 3 wall
seconds per trial, with the simulated seconds and MuJoCo steps per wall second.

Run: .venv/bin/python benchmarks/bench_lift.py
"""

from __future__ import annotations

import time

from threadpoolctl import threadpool_limits

from softgrasp.planner import plan
from softgrasp.simulate.lift import LiftSettings, lift_test
from softgrasp.simulate.rebuild import grasp_from_candidate


def best_of(grasp, settings, repeats=3):
    times, trial = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        trial = lift_test(grasp, settings)
        times.append(time.perf_counter() - t0)
    return min(times), trial


def main() -> None:
    rows = []
    with threadpool_limits(limits=1):
        for name in ("box", "duck"):
            result = plan(name)
            c = result.ranked[0]
            grasp = grasp_from_candidate(c, result.surface, result.gripper, result.object,
                                         result.settings)
            for label, settings in (("resolution 8 (default)", LiftSettings()),
                                    ("resolution 16", LiftSettings(resolution=16)),
                                    ("0.3x squeeze (fails)", LiftSettings(grip_multiple=0.3))):
                seconds, trial = best_of(grasp, settings)
                rows.append((name, label, trial, seconds))
    base = {name: s for name, label, _, s in rows if label.startswith("resolution 8")}
    print(f"{'object':<6} {'trial':<24} {'outcome':<18} {'nodes':>9} {'sim s':>6} "
          f"{'wall s':>7} {'steps/s':>8} {'ratio':>6}")
    for name, label, trial, seconds in rows:
        steps = trial.simulated_time / LiftSettings().timestep
        nodes = "+".join(str(n) for n in trial.details["nodes"])
        outcome = trial.outcome + (f" ({trial.phase})" if trial.phase else "")
        print(f"{name:<6} {label:<24} {outcome:<18} {nodes:>9} {trial.simulated_time:>6.2f} "
              f"{seconds:>7.3f} {steps / seconds:>8.0f} {seconds / base[name]:>6.2f}")


if __name__ == "__main__":
    main()
