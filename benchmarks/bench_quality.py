"""Grasp-quality timings per two-finger soft grasp, side by side in one run.

min_effort: the direct Clarabel backend against cvxpy, timed warm. Importing cvxpy and
each backend's first call (cvxpy's lazy imports and first canonicalization, the direct
backend's cached solver) are timed apart and reported on their own lines; the per-solve
figures are means over repeated passes after one untimed pass, in CPU time of this
process (so that other jobs' load does not enter). cvxpy runs two ways: rebuilt
(``min_effort(..., backend="cvxpy")``, a new ``cp.Problem`` per solve, as the package does)
and as one model with ``cp.Parameter`` data (DPP: compiled once, then only the parameters
change), so the comparison is not with cvxpy's import or with a rebuild alone.

wrench_ball runs with its lower-bound certificates: "facet_pairs" (the default for two soft
contacts: closed-form facets from two 3-D hulls, warm-started at the local minima found by
Newton's method), "facet_pairs_cold" (the same certificate from a fixed lattice, the method
before issue 14, kept for this comparison) and "qhull" (6-D hulls, the general path).

The old-against-new table times both paths on the same grasps, interleaved grasp by grasp
(in alternating order), in CPU time of this process, and keeps each path's best of REPEATS
runs per grasp, so load from other jobs on a shared machine affects both alike;
"max |Δeps|/eps" is the largest relative difference of the two values (each is a local
minimum of the support function, certified within tol).

The agreement table (issue 19) compares the values of the "facet_pairs" and "qhull"
certificates on random force-closure pairs, and each with the epsilon certified to 1e-6.

Run: .venv/bin/python benchmarks/bench_quality.py
"""

import sys
import time

import numpy as np

from softgrasp.quality import Contact, ferrari_canny, min_effort, wrench_ball
from softgrasp.quality.contact import wrench_maps

SCALE = 0.04
REPEATS = 5
WARM_PASSES = {"direct": 25, "cvxpy": 5}
CLARABEL_OPTIONS = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9}


def grasps(count, seed=0):
    """Two soft pads roughly opposite on a 4 cm object, normals tilted by up to ~15°."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        q = -p + 0.25 * rng.normal(size=3)
        q /= np.linalg.norm(q)
        yield [Contact(0.04 * p, -p, 0.5, 0.01), Contact(0.04 * q, -q, 0.5, 0.008)]


class ParametricEffort:
    """``min max_i p_i`` of :func:`min_effort` as one cvxpy model with parameter data.

    Equilibrium ``G x + w = 0`` with ``G`` (6, 4k) the stacked wrench maps (torques in N·m
    about ``center``) and the soft cones ``||(t1, t2, tau/en)|| <= mu p``: ``G``, ``w``,
    ``mu`` and ``1/en`` are parameters, so cvxpy canonicalizes once (DPP) and each solve only
    writes new values. The grasps here have six independent equilibrium rows and a frame
    ``min_effort`` uses as given, so this is the same program as its two backends.
    """

    def __init__(self, k: int):
        import cvxpy as cp

        self.G = cp.Parameter((6, 4 * k))
        self.w = cp.Parameter(6)
        self.mu = cp.Parameter(k, nonneg=True)
        self.inverse_en = cp.Parameter(k, nonneg=True)
        x = cp.Variable(4 * k)
        constraints = [self.G @ x + self.w == 0]
        for i in range(k):
            p, t1, t2, tau = (x[4 * i + j] for j in range(4))
            constraints.append(cp.SOC(self.mu[i] * p,
                                      cp.hstack([t1, t2, self.inverse_en[i] * tau])))
        self.problem = cp.Problem(cp.Minimize(cp.max(x[0::4])), constraints)

    def solve(self, contacts, wrench, center=(0.0, 0.0, 0.0)) -> float:
        import cvxpy as cp

        maps = wrench_maps(contacts, np.asarray(center, dtype=float), 1.0)
        self.G.value = maps.transpose(1, 0, 2).reshape(6, -1)
        self.w.value = np.asarray(wrench, dtype=float)
        self.mu.value = np.array([c.mu for c in contacts])
        self.inverse_en.value = np.array([1.0 / c.en for c in contacts])
        self.problem.solve(solver=cp.CLARABEL, **CLARABEL_OPTIONS)
        return float(self.problem.value) if self.problem.status == cp.OPTIMAL else np.nan


def per_call(function, items, repeat=1):
    start = time.perf_counter()
    results = [function(item) for _ in range(repeat) for item in items]
    return (time.perf_counter() - start) / (len(items) * repeat), results


def old_against_new(sample, tol, norm):
    """Per grasp, the best of REPEATS interleaved runs of the cold and the warm path.

    The order alternates between repeats: whichever path runs second finds the caches
    filled by the first (the cold path's larger arrays cost the warm one about 6 %).
    """
    best = np.full((2, len(sample)), np.inf)
    results: list = [[], []]
    for k, grasp in enumerate(sample):
        for repeat in range(REPEATS):
            for column in ((0, 1) if repeat % 2 == 0 else (1, 0)):
                method = ("facet_pairs_cold", "facet_pairs")[column]
                start = time.process_time()
                result = wrench_ball(grasp, [0, 0, 0], SCALE, norm=norm, tol=tol, method=method)
                best[column, k] = min(best[column, k], time.process_time() - start)
                if repeat == 0:
                    results[column].append(result)
    return best, results


def print_old_against_new(sample):
    print(f"wrench_ball, two soft contacts: old path (method='facet_pairs_cold') against new "
          f"('facet_pairs'), {len(sample)} grasps,")
    print(f"CPU time, best of {REPEATS} interleaved runs per grasp")
    print(f"  {'norm':5s}{'tol':>7s} {'old ms':>8s} {'new ms':>8s} {'ratio':>6s} "
          f"{'max |Δeps|/eps':>15s} {'old gap':>8s} {'new gap':>8s} {'vertices':>9s} "
          f"{'SOCPs':>11s}  status")
    for norm, tol in (("L1", 1e-2), ("L1", 1e-3), ("Linf", 1e-2)):
        best, (old, new) = old_against_new(sample, tol, norm)
        times = best.mean(axis=1) * 1e3
        agreement = max(abs(a.value - b.value) / b.value for a, b in zip(new, old, strict=True))
        gaps = [max(r.upper / r.lower - 1 for r in results) for results in (old, new)]
        vertices = [np.mean([r.hull_vertices for r in results]) for results in (old, new)]
        solves = [np.mean([r.conic_solves for r in results]) for results in (old, new)]
        status = sorted({r.status for r in old + new})
        print(f"  {norm:5s}{tol:7g} {times[0]:8.2f} {times[1]:8.2f} {times[0] / times[1]:5.1f}x "
              f"{agreement:15.1e} {gaps[0]:8.1e} {gaps[1]:8.1e} "
              f"{vertices[0]:4.0f}/{vertices[1]:<4.0f} {solves[0]:5.1f}/{solves[1]:<5.1f}"
              f"  {status}")
    print()


def timed(function, clock=time.perf_counter):
    start = clock()
    result = function()
    return clock() - start, result


def warm_per_call(function, items, repeat):
    """CPU seconds per call over ``repeat`` passes, after one untimed pass."""
    results = [function(item) for item in items]
    seconds, _ = timed(lambda: [function(item) for _ in range(repeat) for item in items],
                       time.process_time)
    return seconds / (len(items) * repeat), results


def print_min_effort(sample):
    """Warm per-solve times of the three ways to solve min_effort; first calls apart."""
    wrench = np.array([0.0, 0.0, -0.2 * 9.81, 0.01, 0.0, 0.0])
    already = "cvxpy" in sys.modules
    wall = time.perf_counter()
    import_seconds, _ = timed(lambda: __import__("cvxpy"), time.process_time)
    wall = time.perf_counter() - wall
    model = ParametricEffort(2)
    ways = {
        "clarabel direct": (lambda g: min_effort(g, wrench, [0, 0, 0], "max_normal",
                                                 "clarabel").value, WARM_PASSES["direct"]),
        "cvxpy, rebuilt per solve": (lambda g: min_effort(g, wrench, [0, 0, 0], "max_normal",
                                                          "cvxpy").value, WARM_PASSES["cvxpy"]),
        "cvxpy, cp.Parameter model": (lambda g: model.solve(g, wrench), WARM_PASSES["cvxpy"]),
    }
    rows = {}
    for name, (solve, passes) in ways.items():
        first, _ = timed(lambda s=solve: s(sample[0]), time.process_time)
        warm, values = warm_per_call(solve, sample, passes)
        rows[name] = (first, warm, np.array(values, dtype=float))
    direct = rows["clarabel direct"]
    feasible = int(np.isfinite(direct[2]).sum())
    print(f"min_effort (max_normal), {len(sample)} two-finger grasps, {feasible} feasible; "
          f"CPU time; warm = mean per solve after the first call and one more pass "
          f"({WARM_PASSES['direct']} passes direct, {WARM_PASSES['cvxpy']} cvxpy)")
    print(f"  import cvxpy in this process: {import_seconds * 1e3:.0f} ms CPU, "
          f"{wall * 1e3:.0f} ms wall" + ("  (already imported)" if already else ""))
    print(f"  {'backend':27s} {'first call':>11s} {'warm ms':>9s} {'solves/s':>9s} "
          f"{'warm ratio':>10s}  max |Δ|/value")
    for name, (first, warm, values) in rows.items():
        gap = np.nanmax(np.abs(values - direct[2]) / direct[2])
        print(f"  {name:27s} {first * 1e3:8.2f} ms {warm * 1e3:9.3f} {1 / warm:9.0f} "
              f"{warm / direct[1]:9.1f}x  {gap:.1e}")
    # The figure quoted before issue 19: one cvxpy pass whose first call imported cvxpy,
    # against the direct backend's warm mean.
    first, warm, _ = rows["cvxpy, rebuilt per solve"]
    once = (import_seconds + first + warm * (len(sample) - 1)) / len(sample)
    print(f"  for comparison, one cvxpy pass with the import (CPU) in its first call: "
          f"{once * 1e3:.2f} ms/solve, {once / direct[1]:.0f}x direct (the earlier measure)")
    print()


def random_pair(rng):
    """The tests' random pair: pads 4 cm from the centre, normals tilted off it by ~0.3,
    mu 0.2–1, en 2–20 mm (``tests/test_quality_two_finger.py``)."""
    p = rng.normal(size=3)
    p /= np.linalg.norm(p)
    q = -p + 0.3 * rng.normal(size=3)
    q /= np.linalg.norm(q)
    return [Contact(0.04 * p, -p + 0.3 * rng.normal(size=3), rng.uniform(0.2, 1.0),
                    rng.uniform(0.002, 0.02)),
            Contact(0.04 * q, -q + 0.3 * rng.normal(size=3), rng.uniform(0.2, 1.0),
                    rng.uniform(0.002, 0.02))], SCALE


def harder_pair(rng):
    """Pads at R 5–100 mm, en log-uniform 1e-4–3e-2 m, mu 0.1–1.5, torque scale
    log-uniform 3 mm–0.3 m, normals tilted off the centre."""
    radius = rng.uniform(0.005, 0.1)
    p = rng.normal(size=3)
    p /= np.linalg.norm(p)
    q = -p + 0.3 * rng.normal(size=3)
    q /= np.linalg.norm(q)
    contacts = [Contact(radius * point, -point + 0.3 * rng.normal(size=3),
                        rng.uniform(0.1, 1.5), float(np.exp(rng.uniform(np.log(1e-4),
                                                                        np.log(3e-2)))))
                for point in (p, q)]
    return contacts, float(np.exp(rng.uniform(np.log(0.003), np.log(0.3))))


def closed_draws(draw, count, seed):
    """``count`` force-closure draws with their epsilon certified to 1e-6 (L1)."""
    rng = np.random.default_rng(seed)
    found = []
    while len(found) < count:
        contacts, scale = draw(rng)
        reference = wrench_ball(contacts, [0, 0, 0], scale, tol=1e-6, max_iterations=300)
        if reference.status == "optimal":
            found.append((contacts, scale, reference))
    return found


def print_agreement(count=60):
    """facet_pairs against qhull values, and each against the epsilon certified to 1e-6."""
    print(f"value agreement, L1, {count} force-closure pairs per family: |Δ| = relative "
          f"difference of the two certificates' values; excess = value / (certified eps, "
          f"gap 1e-6) - 1")
    print(f"  {'family':8s}{'tol':>7s} {'max |Δ|':>9s} {'|Δ|>1e-6':>9s} {'fp excess':>10s} "
          f"{'>1e-6':>6s} {'qhull excess':>13s} {'>1e-6':>6s}  statuses")
    for family, draw, seed in (("tests", random_pair, 19), ("harder", harder_pair, 1919)):
        draws = closed_draws(draw, count, seed)
        for tol in (1e-2, 1e-3):
            rows = []
            for contacts, scale, reference in draws:
                pair = [wrench_ball(contacts, [0, 0, 0], scale, tol=tol, method=method)
                        for method in ("facet_pairs", "qhull")]
                if min(r.value for r in pair) < reference.lower * (1 - 1e-12):
                    raise AssertionError("a value below the certified epsilon")
                rows.append([r.value for r in pair] + [reference.lower]
                            + [r.status for r in pair])
            values = np.array([row[:3] for row in rows], dtype=float)
            delta = np.abs(values[:, 0] - values[:, 1]) / values[:, :2].min(axis=1)
            excess = values[:, :2] / values[:, 2:] - 1
            statuses = sorted({f"{a}/{b}" for *_, a, b in rows})
            print(f"  {family:8s}{tol:7g} {delta.max():9.1e} {int((delta > 1e-6).sum()):9d} "
                  f"{excess[:, 0].max():10.1e} {int((excess[:, 0] > 1e-6).sum()):6d} "
                  f"{excess[:, 1].max():13.1e} {int((excess[:, 1] > 1e-6).sum()):6d}  {statuses}")
    print()


def print_fine_polyhedral():
    """ferrari_canny where qhull fails on the points as given (issue 19): the tests'
    tilted pair (seed 1) at 200 edges, L1, against the exact epsilon."""
    rng = np.random.default_rng(1)
    p = rng.normal(size=3)
    p /= np.linalg.norm(p)
    q = -p + 0.3 * rng.normal(size=3)
    q /= np.linalg.norm(q)
    contacts = [Contact(0.04 * p, -p, 0.5, 0.01), Contact(0.04 * q, -q, 0.6, 0.006)]
    exact = wrench_ball(contacts, [0, 0, 0], SCALE, tol=1e-4)
    for norm, edges in (("L1", 200), ("Linf", 50)):
        reference = exact if norm == "L1" else wrench_ball(contacts, [0, 0, 0], SCALE,
                                                           norm="Linf", tol=1e-4)
        for method in ("qhull", "facet_pairs"):
            seconds, result = timed(lambda n=norm, e=edges, m=method: ferrari_canny(
                contacts, [0, 0, 0], SCALE, norm=n, edges=e, method=m), time.process_time)
            print(f"ferrari_canny tilted pair, {norm}, {edges} edges, {method}: "
                  f"{result.status}, value {result.value:.9f} = "
                  f"{result.value / reference.value:.4f} exact eps, shrink "
                  f"{result.shrink:g}, {result.facets} facets, {seconds:.3f} s CPU")
    print()


def main():
    sample = list(grasps(20))
    print_min_effort(sample)
    print_old_against_new(sample)
    print_agreement()
    print_fine_polyhedral()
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
        polyhedral = {}
        for method in ("qhull", "facet_pairs"):
            seconds, results = per_call(lambda g, e=edges, m=method: ferrari_canny(
                g, [0, 0, 0], SCALE, edges=e, method=m), sample)
            polyhedral[method] = seconds, results
            note = f"mean facets {np.mean([r.facets for r in results]):.0f}"
            if method == "facet_pairs":  # the closed form of two soft contacts (issue 14)
                qhull_seconds, qhull_results = polyhedral["qhull"]
                gap = max(abs(a.value - b.value) / b.value
                          for a, b in zip(results, qhull_results, strict=True))
                note += (f" (candidate normals), {qhull_seconds / seconds:.0f}x faster than "
                         f"qhull, max value gap {gap:.0e}")
            rows.append((f"ferrari_canny edges={edges} {method}", seconds,
                         np.mean([r.value for r in results]), note))
    print(f"epsilon (L1 unless marked, torque_scale {SCALE} m), {len(sample)} two-finger grasps")
    print(f"  {'method':36s} {'ms/grasp':>9s} {'mean eps':>9s}")
    for name, seconds, mean, note in rows:
        print(f"  {name:36s} {seconds * 1e3:9.2f} {mean:9.5f}   {note}")


if __name__ == "__main__":
    main()
