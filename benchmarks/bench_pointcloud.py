"""Point-cloud decomposition time at ~10k, 40k and 160k points on one core, with ratios.

Run: .venv/bin/python benchmarks/bench_pointcloud.py [--repeat 2] [--object duck]

Clouds are sampled uniformly from a built-in object's surface (mm) with 0.1 mm noise and
no normals. "load" is everything :func:`softgrasp.surface.load_cloud` does (outlier
removal, normal estimation and orientation, noise estimate, Voronoi cells); "cluster" is
:func:`softgrasp.segmentation.decompose` on the loaded cloud. The numba kernels are
compiled (or loaded from cache) before any timing.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import trimesh  # noqa: E402

from softgrasp.objects import builtin_object  # noqa: E402
from softgrasp.segmentation import decompose  # noqa: E402
from softgrasp.surface import load_cloud  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2, help="runs per size (best is kept)")
    parser.add_argument("--object", default="duck", help="built-in object to sample")
    args = parser.parse_args()

    mesh = builtin_object(args.object, faces=20000)
    rng = np.random.default_rng(0)

    def cloud_of(n):
        points, _ = trimesh.sample.sample_surface(mesh, n, seed=1)
        return points + rng.normal(scale=0.1, size=points.shape)

    decompose(load_cloud(cloud_of(2000), units="mm"))  # warm-up: compile or load kernels
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, one thread")
    print(f"object: {args.object} sampled uniformly, 0.1 mm noise, no normals, "
          f"default options and threshold, best of {args.repeat}")
    print(f"{'points':>7} {'regions':>8} {'load s':>7} {'cluster s':>9} {'total s':>8} "
          f"{'us/point':>9} {'ratio':>6}")
    previous = None
    for n in (10_000, 40_000, 160_000):
        points = cloud_of(n)
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            cloud = load_cloud(points, units="mm")
            t1 = time.perf_counter()
            result = decompose(cloud)
            t2 = time.perf_counter()
            if best is None or t2 - t0 < best[2]:
                best = (t1 - t0, t2 - t1, t2 - t0, len(result.segments))
        load, cluster, total, regions = best
        ratio = total / previous if previous else float("nan")
        print(f"{n:>7} {regions:>8} {load:>7.2f} {cluster:>9.2f} {total:>8.2f} "
              f"{total / n * 1e6:>9.1f} {ratio:>6.2f}")
        previous = total


if __name__ == "__main__":
    main()
