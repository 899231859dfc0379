"""The lift benchmark's table: per planner, how often its top grasps held, with intervals.

Reads the rows of a sweep with a ``[lift]`` table (:func:`softgrasp.simulate.lift_study.
study_rows`, one per ``ok`` candidate with its ranks and trial) and summarizes each planner:

Objects are the sweep's points (an object under one set of parameters).

``top1_success``
    The fraction of objects (those the planner proposed a grasp for) whose first
    placement held; 95 % Wilson score interval ``top1_low``, ``top1_high``.
``top5_success``
    The mean over those objects of the fraction of their first ``top`` placements that
    held (a random pick among the planner's best ``top``); 95 % percentile interval of an
    object-cluster bootstrap (objects resampled with replacement, their trials together,
    since the trials of one object are not independent), ``top5_low``, ``top5_high``.
``seconds_per_trial``
    Mean wall time of the planner's trials (one trial shared by planners counts for each).

The table's columns from ``planner`` to ``seconds_per_trial`` are a contract (issue 16);
``objects_total`` (every object of the study), ``top1_of_all`` (objects held at the first
placement over all objects: a planner that proposes nothing fails) and ``coverage`` follow.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from .lift_study import PLANNERS

__all__ = ["BENCHMARK_COLUMNS", "benchmark_rows", "min_squeeze_correlation",
           "planner_trials", "wilson_interval"]

BENCHMARK_COLUMNS = ("planner", "objects", "trials", "top1_success", "top1_low", "top1_high",
                     "top5_success", "top5_low", "top5_high", "seconds_per_trial",
                     "objects_total", "top1_of_all", "coverage")
Z95 = 1.959963984540054
BOOTSTRAP = 2000


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion ((nan, nan) for ``n = 0``)."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _truthy(value: object) -> bool:
    return value is True or (isinstance(value, str) and value.lower() == "true") or (
        isinstance(value, (int, float, np.bool_)) and not isinstance(value, str)
        and bool(value) and not (isinstance(value, float) and math.isnan(value)))


def planner_trials(table: dict, planner: str, top: int) -> dict:
    """Per sweep point (object and parameters, by ``point_id``), the planner's tried
    placements in rank order: a list of ``(rank, success, seconds)``, from a table (a
    dict of columns, as :func:`softgrasp.sweep.analysis.read_table` gives)."""
    ranks = table[f"rank_{planner}"]
    out: dict = {}
    seen: set = set()
    for i in range(len(ranks)):
        rank = ranks[i]
        if rank is None or (isinstance(rank, float) and math.isnan(rank)) or rank > top:
            continue
        point = table["point_id"][i]
        key = (point, int(rank))
        if key in seen:  # a mirror twin of a placement already counted
            continue
        if not _truthy(table["lift_tried"][i]):
            raise ValueError(f"object {table['object'][i]!r}: placement rank {int(rank)} of "
                             f"{planner} has no trial (the study's top was smaller than {top})")
        seen.add(key)
        out.setdefault(point, []).append(
            (int(rank), _truthy(table["lift_success"][i]), float(table["lift_seconds"][i])))
    return {name: sorted(rows) for name, rows in out.items()}


def benchmark_rows(table: dict, top: int = 5, planners: tuple = PLANNERS,
                   seed: int = 0) -> list:
    """One dict per planner with :data:`BENCHMARK_COLUMNS` (see the module docstring)."""
    total = len(set(table["point_id"]))
    rng = np.random.default_rng(seed)
    out = []
    for planner in planners:
        if f"rank_{planner}" not in table:
            continue
        per_object = planner_trials(table, planner, top)
        names = sorted(per_object)
        first = np.array([per_object[n][0][1] for n in names], dtype=float)
        fractions = np.array([np.mean([s for _, s, _ in per_object[n]]) for n in names])
        seconds = [t for n in names for _, _, t in per_object[n]]
        held = int(first.sum())
        low, high = wilson_interval(held, len(names))
        if len(names):
            draws = rng.integers(0, len(names), size=(BOOTSTRAP, len(names)))
            boot = fractions[draws].mean(axis=1)
            top_low, top_high = (float(v) for v in np.percentile(boot, [2.5, 97.5]))
        else:
            top_low = top_high = math.nan
        out.append({"planner": planner, "objects": len(names), "trials": len(seconds),
                    "top1_success": held / len(names) if names else math.nan,
                    "top1_low": low, "top1_high": high,
                    "top5_success": float(fractions.mean()) if names else math.nan,
                    "top5_low": top_low, "top5_high": top_high,
                    "seconds_per_trial": float(np.mean(seconds)) if seconds else math.nan,
                    "objects_total": total, "top1_of_all": held / total if total else math.nan,
                    "coverage": len(names) / total if total else math.nan})
    return out


def min_squeeze_correlation(table: dict) -> dict:
    """How well the predicted ``min_grip_force`` orders the simulated least squeeze.

    Over the objects whose first ``ours`` placement was bisected and held within the
    range: Spearman's rho between the predicted force and the simulated least squeeze
    (``min_squeeze_multiple`` times the prediction, N), with the median ratio of the two.
    """
    first: dict = {}
    for i, point in enumerate(table["point_id"]):  # the placement's twins: once per object
        value = table["min_squeeze_multiple"][i]
        if value is not None and not (isinstance(value, float) and math.isnan(value)):
            first.setdefault(point, i)
    rows = sorted(first.values())
    multiple = np.asarray([table["min_squeeze_multiple"][i] for i in rows], dtype=float)
    predicted = np.asarray([table["min_grip_force"][i] for i in rows], dtype=float)
    chosen = np.isfinite(multiple) & np.isfinite(predicted)
    held = chosen & (multiple < np.inf)
    simulated = multiple[held] * predicted[held]
    rho, p = (stats.spearmanr(predicted[held], simulated) if held.sum() >= 3
              else (math.nan, math.nan))
    bisected = np.isfinite(multiple) | np.isinf(multiple)
    return {"objects": int(bisected.sum()), "held_in_range": int(held.sum()),
            "never_held": int(np.isinf(multiple).sum()), "spearman_rho": float(rho),
            "p_value": float(p), "median_ratio": float(np.median(multiple[held]))
            if held.any() else math.nan}
