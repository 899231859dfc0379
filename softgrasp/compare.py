"""Comparing grasps and plans: grasp identity, matching across plans, ranking agreement.

Every study and paper script asks the same questions (is this the same grasp as that
one? do two scores rank the grasps alike?); they are answered here once.

* :func:`grasp_key` / :func:`distinct_grasps`: a symmetric gripper's pad-swapped twin
  (the closing direction reversed, the same pads on the same patches) is the same
  physical grasp; plans list both, comparisons count it once.
* :func:`same_grasp` / :func:`match_grasps`: the same grasp in two plans of one object
  (another decomposition, a point cloud of it): centres within a distance, approach
  directions and closing lines within an angle.
* :func:`ranking_agreement`, :func:`kendall_tau`: how far one score's ranking departs
  from another's (Kendall's tau-b, the best grasp, pairs swapped).
* :func:`default_threshold`: the decomposition's default, as the segmentation computes it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .segmentation import default_threshold

if TYPE_CHECKING:
    from .planner import Candidate

__all__ = ["default_threshold", "distinct_grasps", "distinct_rows", "grasp_key",
           "kendall_tau", "match_grasps", "ranking_agreement", "same_grasp"]

KEY_DECIMALS = 9
"""Digits kept of each coordinate (in the units given) when grasps are identified."""


def _line(direction) -> np.ndarray:
    """A direction up to sign: the sign that makes its largest component positive."""
    d = np.asarray(direction, dtype=float)
    return -d if d[int(np.argmax(np.abs(d)))] < 0 else d


def grasp_key(segment_id: int, position: ArrayLike, approach: ArrayLike, closing: ArrayLike,
              decimals: int = KEY_DECIMALS) -> tuple:
    """The identity of a physical grasp: its region, centre, approach direction and
    closing line (the closing direction up to sign, since swapping two identical fingers
    changes nothing)."""
    return (int(segment_id), *np.round(np.asarray(position, dtype=float), decimals),
            *np.round(np.asarray(approach, dtype=float), decimals),
            *np.round(_line(closing), decimals))


def distinct_grasps(candidates: Iterable[Candidate]) -> list:
    """The candidates in order, each physical grasp once (the first of its twins)."""
    seen, out = set(), []
    for c in candidates:
        key = grasp_key(c.segment_id, c.position, c.approach, c.closing)
        if key not in seen:
            seen.add(key)
            out.append(c)
    return out


def distinct_rows(table: dict, rows: ArrayLike, decimals: int = 6) -> np.ndarray:
    """The rows of a sweep table (:func:`softgrasp.sweep.analysis.read_table`) that are
    distinct physical grasps, in order; rows of different points never match."""
    seen, out = set(), []
    for i in np.asarray(rows, dtype=int):
        position, approach, closing = ([table[f"{name}.{k}"][i] for k in range(3)]
                                       for name in ("position", "approach", "closing"))
        key = (table["point_id"][i], *grasp_key(table["segment_id"][i], position, approach,
                                                closing, decimals=decimals))
        if key not in seen:
            seen.add(key)
            out.append(i)
    return np.array(out, dtype=int)


def same_grasp(a: Candidate, b: Candidate, distance: float, angle_deg: float = 15.0) -> bool:
    """Whether two candidates (of plans of one object) are the same grasp: centres within
    ``distance`` (their units), approach directions and closing lines within
    ``angle_deg``."""
    cosine = math.cos(math.radians(angle_deg))
    return bool(np.asarray(a.approach) @ np.asarray(b.approach) > cosine
                and abs(np.asarray(a.closing) @ np.asarray(b.closing)) > cosine
                and np.linalg.norm(np.asarray(a.position) - np.asarray(b.position))
                < distance)


def match_grasps(reference: Sequence[Candidate], other: Iterable[Candidate], distance: float,
                 angle_deg: float = 15.0) -> list:
    """``[(r, o)]``: each grasp of ``other`` with the first grasp of ``reference`` that is
    the same (see :func:`same_grasp`); grasps without a match are left out."""
    pairs = []
    for o in other:
        match = next((r for r in reference if same_grasp(r, o, distance, angle_deg)), None)
        if match is not None:
            pairs.append((match, o))
    return pairs


def kendall_tau(a: ArrayLike, b: ArrayLike) -> tuple[float, int]:
    """Kendall's tau-b between two score lists and the number of pairs they order
    oppositely (exact ties count as neither)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    da = np.sign(a[:, None] - a[None, :])
    db = np.sign(b[:, None] - b[None, :])
    upper = np.triu(np.ones_like(da, dtype=bool), 1)
    da, db = da[upper], db[upper]
    concordant = int(np.sum(da * db > 0))
    discordant = int(np.sum(da * db < 0))
    ties_a = int(np.sum((da == 0) & (db != 0)))
    ties_b = int(np.sum((db == 0) & (da != 0)))
    denominator = math.sqrt((concordant + discordant + ties_a)
                            * (concordant + discordant + ties_b))
    tau = (concordant - discordant) / denominator if denominator else math.nan
    return tau, discordant


def ranking_agreement(reference: ArrayLike, other: ArrayLike, tie_tol: float = 1e-9) -> dict:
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
    tau, _ = kendall_tau(_tie_ranks(a, tol_a), _tie_ranks(b, tol_b))
    constant_b = np.ptp(b) <= tol_b
    if np.ptp(a) > tol_a and not constant_b:
        out["tau"] = float(tau)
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
