"""Reading sweep tables and comparing rankings (what the studies in ``experiments/`` use).

Plain numpy, no data-frame library: :func:`read_table` gives a dict of columns, numeric
ones as float arrays (empty cells NaN), the rest as arrays of strings.
"""

from __future__ import annotations

import csv
import math

import numpy as np

__all__ = ["distinct_grasps", "groups", "ranking_agreement", "read_table"]


def read_table(path) -> dict:
    """A sweep CSV (``results.csv``, ``points.csv``, ...) as ``{column: (n,) array}``.

    A column whose every non-empty cell parses as a number is a float array (empty cells
    NaN); any other column is an array of strings.
    """
    with open(path, newline="", encoding="utf-8") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            raise ValueError(f"{path}: empty table (no header)")
        cells = list(reader)
    table = {}
    for j, name in enumerate(header):
        raw = [row[j] for row in cells]
        try:
            table[name] = np.array([float(v) if v != "" else math.nan for v in raw])
        except ValueError:
            table[name] = np.array(raw, dtype=object)
    return table


def groups(table: dict, keys) -> list:
    """``[(values of keys, row indices)]`` for every distinct combination, in the order
    the combinations first appear."""
    keys = list(keys)
    n = len(next(iter(table.values()))) if table else 0
    found = {}
    for i in range(n):
        found.setdefault(tuple(table[k][i] for k in keys), []).append(i)
    return [(key, np.array(rows)) for key, rows in found.items()]


def distinct_grasps(table: dict, rows) -> np.ndarray:
    """The rows that are distinct physical grasps: a candidate and the same grasp with the
    closing direction reversed (the two identical fingers swapped) count once."""
    seen, out = set(), []
    for i in np.asarray(rows, dtype=int):
        key = (table["point_id"][i], table["segment_id"][i],
               *np.round([table[f"position.{k}"][i] for k in range(3)], 6),
               *np.round([table[f"approach.{k}"][i] for k in range(3)], 6))
        if key not in seen:
            seen.add(key)
            out.append(i)
    return np.array(out, dtype=int)


def ranking_agreement(reference, other, tie_tol: float = 1e-9) -> dict:
    """How far ranking by ``other`` departs from ranking by ``reference`` (larger better).

    Parameters
    ----------
    reference, other : (n,) array_like
        Scores of the same n grasps.
    tie_tol : float
        Relative difference below which two scores tie.

    Returns
    -------
    dict
        ``n``; ``tau``: Kendall's tau-b (NaN when either score is constant: no ranking);
        ``top1``: whether ``other``'s best grasp is among ``reference``'s best (ties
        included; NaN when ``other`` is constant, it picks none); ``swapped``: pairs the
        two order oppositely; ``best_loss``: relative loss in ``reference`` of taking
        ``other``'s best instead of ``reference``'s best.
    """
    from scipy.stats import kendalltau

    a, b = np.asarray(reference, dtype=float), np.asarray(other, dtype=float)
    n = len(a)
    out = {"n": n, "tau": math.nan, "top1": math.nan, "swapped": 0, "best_loss": math.nan}
    if n < 2:
        return out
    tol_a = tie_tol * max(np.max(np.abs(a)), 1e-300)
    tol_b = tie_tol * max(np.max(np.abs(b)), 1e-300)
    da = np.sign(np.where(np.abs(a[:, None] - a) > tol_a, a[:, None] - a, 0.0))
    db = np.sign(np.where(np.abs(b[:, None] - b) > tol_b, b[:, None] - b, 0.0))
    out["swapped"] = int(np.sum(np.triu(da * db < 0, 1)))
    constant_b = np.ptp(b) <= tol_b
    if np.ptp(a) > tol_a and not constant_b:
        # scipy's tau-b on the tie-rounded scores (exact ties as the tolerance defines them).
        out["tau"] = float(kendalltau(_tie_ranks(a, tol_a), _tie_ranks(b, tol_b)).statistic)
    if not constant_b:
        best_b = int(np.argmax(b))
        out["top1"] = float(a[best_b] >= np.max(a) - tol_a)
        out["best_loss"] = float((np.max(a) - a[best_b]) / np.max(a)) if np.max(a) else 0.0
    return out


def _tie_ranks(x: np.ndarray, tol: float) -> np.ndarray:
    """Dense ranks in which values closer than ``tol`` to their sorted predecessor tie."""
    order = np.argsort(x, kind="stable")
    steps = np.r_[0, (np.diff(x[order]) > tol).astype(int)]
    ranks = np.empty(len(x))
    ranks[order] = np.cumsum(steps)
    return ranks
