"""Run a sweep: skip the points already stored, run the rest, merge the tables.

The loop is the whole of resumability: every point has a key (a hash of its inputs), a
finished point is a part file under that key, and a run only computes the points whose
part is missing (and, with ``retry_failed``, those whose part is a failure). An
interrupt (Ctrl-C) stops the executor, keeps every finished part and still merges the
tables, so the next run picks up where this one stopped.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass

from .config import PARAMETERS, SweepConfig, expand_points, load_config
from .executors import execute
from .store import SweepStore

__all__ = ["SweepSummary", "run_sweep"]


@dataclass(frozen=True)
class SweepSummary:
    """What a call of :func:`run_sweep` did.

    Attributes
    ----------
    out : str
        The sweep folder.
    points : int
        Points in the config.
    skipped : int
        Points whose result was already stored.
    done, failed : int
        Points finished and failed in this run.
    interrupted : bool
        The run was stopped (Ctrl-C) before every point ran.
    rows : int
        Rows now in ``results.csv``.
    failures : int
        Failed points now in ``failures.csv`` (this run and earlier ones).
    seconds : float
        Wall time of this run.
    """

    out: str
    points: int
    skipped: int
    done: int
    failed: int
    interrupted: bool
    rows: int
    failures: int
    seconds: float


def run_sweep(config: SweepConfig | str | os.PathLike, out: str | os.PathLike,
              executor: str = "serial", workers: int | None = None,
              scheduler: str | None = None, progress: bool = True,
              retry_failed: bool = False, force: bool = False) -> SweepSummary:
    """Run every point of a sweep config and write the tables to ``out``.

    Parameters
    ----------
    config : SweepConfig or path
        A parsed config or a TOML file (:func:`softgrasp.sweep.load_config`).
    out : str or os.PathLike
        The sweep folder (see :mod:`softgrasp.sweep.store`); created when missing, resumed
        when it holds an earlier run.
    executor : {'serial', 'process', 'dask'}
    workers : int, optional
        Worker processes; default the number of CPUs.
    scheduler : str, optional
        A running Dask scheduler's address (with ``executor='dask'``); without it
        ``'dask'`` starts a LocalCluster of ``workers`` processes.
    progress : bool
        Show a progress bar on stderr (points done, failed, rate).
    retry_failed : bool
        Run again the points whose stored result is a failure.
    force : bool
        Write into ``out`` even if it holds results files that no sweep wrote.

    Returns
    -------
    SweepSummary

    Raises
    ------
    ValueError
        A bad config (:class:`softgrasp.sweep.ConfigError`), executor, worker count or
        output folder, before any point runs.
    """
    if not isinstance(config, SweepConfig):
        config = load_config(config)
    tasks = expand_points(config)
    results = execute([], executor, workers, scheduler)  # validates the options
    results.close()
    store = SweepStore(out, force=force)
    stored = store.status()
    unique: dict = {}
    for task in tasks:
        unique.setdefault(task.point_id, task)
    todo = [t for t in unique.values() if t.point_id not in stored
            or (retry_failed and stored[t.point_id] == "failed")]
    skipped = len(unique) - len(todo)

    started = time.time()
    runs = list((store.previous or {}).get("runs", []))
    run: dict = {"started": _timestamp(started), "executor": executor,
           "workers": workers or os.cpu_count(), "scheduler": scheduler,
           "points": len(unique), "skipped": skipped, "to_run": len(todo)}
    manifest = _manifest(config, runs + [dict(run, state="running")])
    store.write_manifest(manifest)
    if progress and skipped:
        print(f"{skipped} of {len(unique)} points already stored in {store.out}; "
              f"running {len(todo)}", file=sys.stderr)

    done, failed, interrupted = _run_points(store, todo, executor, workers, scheduler,
                                            progress)
    counts = store.merge(tasks)
    seconds = time.time() - started
    run.update(state="interrupted" if interrupted else "finished",
               finished=_timestamp(time.time()), seconds=round(seconds, 3), done=done,
               failed=failed, rows=counts["results.csv"])
    store.write_manifest(_manifest(config, runs + [run]))
    return SweepSummary(store.out, len(unique), skipped, done, failed, interrupted,
                        counts["results.csv"], counts["failures.csv"], seconds)


def _run_points(store: SweepStore, todo: list, executor: str, workers, scheduler,
                progress: bool) -> tuple[int, int, bool]:
    """Run the points, storing each result as it arrives: (done, failed, interrupted)."""
    done = failed = 0
    interrupted = False
    bar = _progress_bar(len(todo), progress and bool(todo))
    results = execute(todo, executor, workers, scheduler)
    try:
        for result in results:
            store.write(result)
            if result["outcome"] == "done":
                done += 1
            else:
                failed += 1
                if progress:
                    bar.write(f"point {result['point_id']} failed: {result['error']}")
            bar.set_postfix_str(f"done {done}, failed {failed}", refresh=False)
            bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        results.close()
        bar.close()
    return done, failed, interrupted


def _progress_bar(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc="sweep", unit="point", disable=not enabled,
                dynamic_ncols=True, file=sys.stderr, postfix="done 0, failed 0")


def _timestamp(t: float) -> str:
    return datetime.datetime.fromtimestamp(t, datetime.UTC).isoformat(timespec="seconds")


def _manifest(config: SweepConfig, runs: list) -> dict:
    from .. import __version__

    return {
        "schema_version": 1,
        "config_path": os.path.abspath(config.source) if os.path.exists(config.source)
        else config.source,
        "config": config.data,
        "config_text": config.text,
        "units": config.units,
        "seed": config.seed,
        "points": config.n_points,
        "varied": list(config.varied),
        "objects": [{"name": o.name, "kind": o.kind, "path": o.path, "digest": o.digest}
                    for o in config.objects],
        "parameters": {name: {"unit": _unit(p, config.units), "base": config.base[name],
                              "description": p.description}
                       for name, p in PARAMETERS.items()},
        "softgrasp_version": __version__,
        "git": _git(),
        "machine": _machine(),
        "tables": {
            "results.csv": "one row per candidate: point_id, object, every parameter, the "
                           "candidate's plan-JSON fields flattened (quality values under "
                           "their JSON names); lengths in the config's units",
            "points.csv": "one row per point: outcome, counts per status, regions, fit "
                          "errors, best epsilon, seconds, error",
            "failures.csv": "failed points with their error",
        },
        "runs": runs,
    }


def _unit(p, units: str) -> str:
    return {"length": units, "area": f"{units}^2"}.get(p.unit, p.unit)


def _git() -> dict:
    """The commit of the softgrasp source tree, when it is a git checkout."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, GIT_OPTIONAL_LOCKS="0")  # never take the index lock

    def git(*args):
        try:
            out = subprocess.run(["git", "-C", here, *args], capture_output=True, text=True,
                                 timeout=10, env=env)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return {"commit": None, "dirty": None}
    status = git("status", "--porcelain", "--untracked-files=no", "--", ".")
    return {"commit": commit, "dirty": bool(status) if status is not None else None}


def _machine() -> dict:
    import numpy
    import scipy

    out = {"node": platform.node(), "platform": platform.platform(),
           "processor": platform.machine(), "cpus": os.cpu_count(),
           "python": platform.python_version(), "numpy": numpy.__version__,
           "scipy": scipy.__version__}
    for name in ("trimesh", "clarabel", "dask", "distributed"):
        module = sys.modules.get(name)
        if module is not None:
            out[name] = getattr(module, "__version__", None)
    return out
