"""Run every benchmark in this folder, one after another, and print their figures.

Run: .venv/bin/python benchmarks/run_all.py   (or `make bench`)
Each script prints its own table with side-by-side ratios; record the latest figures in
benchmarks/RESULTS.md together with the machine they ran on.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    print(f"{platform.platform()}, {os.cpu_count()} cores, python {platform.python_version()}")
    failed = []
    for script in sorted(HERE.glob("bench_*.py")):
        print(f"\n=== {script.name} ===", flush=True)
        t0 = time.perf_counter()
        code = subprocess.call([sys.executable, str(script)], cwd=HERE.parent)
        print(f"--- {script.name}: exit {code}, {time.perf_counter() - t0:.1f} s", flush=True)
        if code:
            failed.append(script.name)
    if failed:
        print(f"\nfailed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
