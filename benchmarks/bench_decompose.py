"""Decomposition speed at ~5k, 20k and 80k faces on one core, and its growth ratio.

Run: .venv/bin/python benchmarks/bench_decompose.py [--repeat 3]

Targets (issue 2): 80k faces in at most 5 s on one core; T(4F)/T(F) <= 4.5.
The numba kernels are compiled (or loaded from cache) before any timing.
"""

from __future__ import annotations

import os

# One core, honestly: no BLAS or numba threads.
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from softgrasp import segmentation  # noqa: E402
from softgrasp.objects import builtin_object  # noqa: E402
from softgrasp.surface import load_mesh  # noqa: E402


def timed_decompose(loaded):
    t0 = time.perf_counter()
    result = segmentation.decompose(loaded)
    return time.perf_counter() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per size (best is kept)")
    parser.add_argument("--object", default="duck", help="built-in object to tessellate")
    args = parser.parse_args()

    # Warm-up: compile or load the kernels.
    segmentation.decompose(load_mesh(builtin_object(args.object, faces=2000)))

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, one thread")
    print(f"object: {args.object} (built-in), default threshold, best of {args.repeat}")
    print(f"{'target':>8} {'faces':>7} {'regions':>8} {'merges':>7} {'seconds':>8} "
          f"{'us/face':>8} {'ratio':>6}")
    previous = None
    rows = []
    for target in (5_000, 20_000, 80_000):
        loaded = load_mesh(builtin_object(args.object, faces=target))
        times = []
        for _ in range(args.repeat):
            dt, result = timed_decompose(loaded)
            times.append(dt)
        best = min(times)
        n = len(loaded.mesh.faces)
        ratio = best / previous if previous else float("nan")
        print(f"{target:>8} {n:>7} {len(result.segments):>8} {len(result.tree.left):>7} "
              f"{best:>8.3f} {best / n * 1e6:>8.1f} {ratio:>6.2f}")
        rows.append((n, best))
        previous = best
    (n1, t1), (_, _), (n3, t3) = rows
    growth = np.log(t3 / t1) / np.log(n3 / n1)
    print(f"80k-face time {t3:.2f} s (target <= 5 s); T(4F)/T(F) {rows[2][1] / rows[1][1]:.2f} "
          f"and {rows[1][1] / rows[0][1]:.2f} (target <= 4.5); empirical exponent {growth:.2f}")


if __name__ == "__main__":
    main()
