"""Where the points run: this process, a local process pool, or a Dask cluster.

Each executor is a generator ``execute(tasks, workers, scheduler)`` that yields one result
dict (:func:`softgrasp.sweep.point.run_point`) per task as the tasks finish, in any order;
the caller stores them. Closing the generator early (an interrupt) cancels what has not
started and shuts down what the executor started itself (never a cluster it only joined).

The stages are deterministic, so the results do not depend on the executor; only the
order of completion does, and the tables are merged in sweep order.
"""

from __future__ import annotations

import importlib.util
import logging
import os

from .point import run_point

__all__ = ["EXECUTORS", "execute"]

EXECUTORS = ("serial", "process", "dask")


def execute(tasks, executor: str = "serial", workers: int | None = None,
            scheduler: str | None = None):
    """Yield the result of every task (see the module docstring).

    Parameters
    ----------
    tasks : list of PointTask
    executor : {'serial', 'process', 'dask'}
    workers : int, optional
        Worker processes (``process``; ``dask`` when it starts its own LocalCluster).
        Default: the number of CPUs.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); implies ``dask``.
        Its workers need softgrasp installed and should run one thread each
        (``dask worker ADDRESS --nthreads 1``): the planner's solvers are not shared
        between threads.
    """
    if scheduler is not None and executor != "dask":
        raise ValueError(f"--scheduler: needs --executor dask, got --executor {executor}")
    if executor not in EXECUTORS:
        raise ValueError(f"--executor: must be one of {', '.join(EXECUTORS)}, "
                         f"got {executor!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"--workers: must be a positive integer, got {workers!r}")
    if executor == "dask" and importlib.util.find_spec("distributed") is None:
        raise ValueError("--executor dask: needs Dask distributed; install it with "
                         "pip install 'softgrasp[dask]'")
    if executor == "serial":
        return _serial(tasks)
    if executor == "process":
        return _process(tasks, workers or os.cpu_count() or 1)
    return _dask(tasks, workers or os.cpu_count() or 1, scheduler)


def _serial(tasks):
    for task in tasks:
        yield run_point(task)


def _lost(task, exc) -> dict:
    """A point whose worker died or was lost: recorded as a failure (retry with
    --retry-failed)."""
    return {"point_id": task.point_id, "outcome": "failed", "seconds": 0.0,
            "values": dict(task.values), "error_type": type(exc).__name__,
            "error": f"{type(exc).__name__}: {exc} (the worker running this point died "
                     "or was lost)", "traceback": ""}


def _process(tasks, workers: int):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # spawn: workers start clean (no copied locks or compiler threads of this process).
    pool = ProcessPoolExecutor(max_workers=workers,
                               mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = {pool.submit(run_point, task): task for task in tasks}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # BrokenProcessPool: a worker was killed
                yield _lost(futures[future], exc)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(tasks, workers: int, scheduler: str | None):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"--scheduler: cannot connect to {scheduler!r} ({exc})") from None
    futures = {}
    try:
        for task in tasks:
            future = client.submit(run_point, task, key=f"softgrasp-point-{task.point_id}",
                                   pure=False)
            futures[future] = task
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # KilledWorker and the like
                yield _lost(futures[future], exc)
    finally:
        for future in futures:
            future.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
