"""Grasp-quality timings per two-finger soft grasp, side by side in one run.

wrench_ball runs with both lower-bound certificates: "facet_pairs" (the default for two soft
contacts, closed-form facets from two 3-D hulls) and "qhull" (6-D hulls, the general path).

Run: .venv/bin/python benchmarks/bench_quality.py
"""

import time

import numpy as np

from softgrasp.quality import Contact, ferrari_canny, min_effort, wrench_ball

SCALE = 0.04


def grasps(count, seed=0):
    """Two soft pads roughly opposite on a 4 cm object, normals tilted by up to ~15°."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        q = -p + 0.25 * rng.normal(size=3)
        q /= np.linalg.norm(q)
        yield [Contact(0.04 * p, -p, 0.5, 0.01), Contact(0.04 * q, -q, 0.5, 0.008)]


def per_call(function, items, repeat=1):
    start = time.perf_counter()
    results = [function(item) for _ in range(repeat) for item in items]
    return (time.perf_counter() - start) / (len(items) * repeat), results


def main():
    sample = list(grasps(20))
    wrench = np.array([0.0, 0.0, -0.2 * 9.81, 0.01, 0.0, 0.0])
    fast, fast_results = per_call(
        lambda g: min_effort(g, wrench, [0, 0, 0], "max_normal", "clarabel"), sample, repeat=25)
    slow, slow_results = per_call(
        lambda g: min_effort(g, wrench, [0, 0, 0], "max_normal", "cvxpy"), sample)
    gap = max(abs(a.value - b.value) / b.value for a, b in
              zip(fast_results[: len(sample)], slow_results, strict=True)
              if b.status == "optimal")
    feasible = sum(r.status == "optimal" for r in slow_results)
    print(f"min_effort (max_normal), {len(sample)} two-finger grasps, {feasible} feasible")
    print(f"  clarabel direct : {fast * 1e3:8.3f} ms/solve  ({1 / fast:8.0f} solves/s)")
    print(f"  cvxpy + clarabel: {slow * 1e3:8.3f} ms/solve  ({1 / slow:8.0f} solves/s)")
    print(f"  ratio cvxpy/direct: {slow / fast:6.1f}x   max relative value gap {gap:.1e}")
    print()
    rows = []
    for tol in (1e-2, 1e-3):
        timings = {}
        for method in ("facet_pairs", "qhull"):
            seconds, results = per_call(
                lambda g, t=tol, m=method: wrench_ball(g, [0, 0, 0], SCALE, tol=t, method=m),
                sample)
            timings[method] = seconds
            gaps = [r.upper / r.lower - 1 for r in results]
            status = {r.status for r in results}
            note = (f"max gap {max(gaps):.1e}, status {sorted(status)}, "
                    f"mean vertices {np.mean([r.hull_vertices for r in results]):.0f}")
            if method == "qhull":
                note += f", {seconds / timings['facet_pairs']:.1f}x facet_pairs"
            rows.append((f"wrench_ball tol={tol:g} {method}", seconds,
                         np.mean([r.value for r in results]), note))
    # Linf: qhull on the Minkowski sum is seconds per grasp, so it runs on the first 3 only.
    linf = {}
    for method, items in (("facet_pairs", sample), ("qhull", sample[:3])):
        seconds, results = per_call(
            lambda g, m=method: wrench_ball(g, [0, 0, 0], SCALE, norm="Linf", tol=1e-2,
                                            method=m), items)
        linf[method] = (seconds, results)
    head = linf["facet_pairs"][1][:3]
    for method, (seconds, results) in linf.items():
        gaps = [r.upper / r.lower - 1 for r in results]
        note = (f"max gap {max(gaps):.1e}, status {sorted({r.status for r in results})}, "
                f"{len(results)} grasps, mean eps of the first 3 "
                f"{np.mean([r.value for r in results[:3]]):.5f}")
        if method == "qhull":
            gap = max(abs(a.value - b.value) / b.value for a, b in zip(head, results, strict=True))
            note += (f", {seconds / linf['facet_pairs'][0]:.0f}x facet_pairs, "
                     f"max value gap {gap:.0e}")
        rows.append((f"wrench_ball Linf tol=0.01 {method}", seconds,
                     np.mean([r.value for r in results]), note))
    for edges in (8, 20):
        seconds, results = per_call(lambda g, e=edges: ferrari_canny(g, [0, 0, 0], SCALE,
                                                                        edges=e), sample)
        rows.append((f"ferrari_canny edges={edges}", seconds,
                     np.mean([r.value for r in results]),
                     f"mean facets {np.mean([r.facets for r in results]):.0f}"))
    print(f"epsilon (L1 unless marked, torque_scale {SCALE} m), {len(sample)} two-finger grasps")
    print(f"  {'method':36s} {'ms/grasp':>9s} {'mean eps':>9s}")
    for name, seconds, mean, note in rows:
        print(f"  {name:36s} {seconds * 1e3:9.2f} {mean:9.5f}   {note}")


if __name__ == "__main__":
    main()
