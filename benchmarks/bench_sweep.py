"""Sweep throughput against workers: objects per minute on 1, 2, ... worker processes.

The objects are the first ``--objects`` meshes of pybullet_data/random_urdfs with the
settings of study 5b (experiments/scale_defaults.toml: defaults, support plane, plane
pairs, ``candidates = "ok"``). Every worker count plans the same objects into its own
temporary sweep folder in the same run, so the rates compare side by side; the serial
executor (no pool, no pickling) is the reference. Worker start-up and the merge of the
tables are included, as a user of ``softgrasp sweep`` sees them.

Run: .venv/bin/python benchmarks/bench_sweep.py [--objects 60] [--workers 1 2]

Target (issue 14): the 1,000-object study at defaults at >= 300 objects per minute on
2 workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import tempfile
import time

from softgrasp.sweep import load_config, run_sweep

CONFIG = os.path.join(os.path.dirname(__file__), "..", "experiments", "scale_defaults.toml")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", type=int, default=60, help="objects per run (default 60)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                        help="worker counts of the process executor (default 1 2)")
    args = parser.parse_args()
    config = load_config(CONFIG)
    config = dataclasses.replace(config, objects=config.objects[: args.objects])
    runs = [("serial", 1)] + [("process", w) for w in args.workers]
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs; "
          f"load average {os.getloadavg()[0]:.2f} at start; {len(config.objects)} objects")
    print(f"{'executor':<9} {'workers':>7} {'seconds':>8} {'objects/min':>12} "
          f"{'vs serial':>10} {'failed':>7}")
    reference = None
    for executor, workers in runs:
        with tempfile.TemporaryDirectory(prefix="bench_sweep_") as out:
            start = time.perf_counter()
            summary = run_sweep(config, os.path.join(out, "sweep"), executor=executor,
                                workers=workers, progress=False)
            seconds = time.perf_counter() - start
        rate = 60.0 * (summary.done + summary.failed) / seconds
        reference = reference or rate
        print(f"{executor:<9} {workers:>7} {seconds:>8.1f} {rate:>12.1f} "
              f"{rate / reference:>10.2f} {summary.failed:>7}", flush=True)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
