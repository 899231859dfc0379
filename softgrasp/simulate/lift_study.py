"""Which planner's grasps hold? One object's lift-and-shake trials for several rankings.

The question of issue 16: executed in the lift-and-shake test (:mod:`softgrasp.simulate.lift`),
does the grasp a planner ranks first stay in the hand? Every planner below proposes an
ordered list of grasps of one object; the first ``top`` distinct placements of each are
executed, each placement once however many planners chose it:

``ours``
    softgrasp's ranking: epsilon with the measured Winkler ``e_n`` (the plan's ``ranked``).
``area``
    The same candidates by epsilon with the area-only ``e_n`` (``epsilon_ciocarlie``).
``point``
    The same candidates by the hard point contacts' epsilon in their 5-D wrench span
    (:func:`softgrasp.quality.point_contact_epsilon` at the pads' centres of pressure).
``polyhedral``
    The same candidates by the 20-edge polyhedral epsilon (``epsilon_fc``, GraspIt!).
``random``
    The same candidates' placements in a seeded random order (the object's digest and the
    sweep seed): what a ranking is worth against none.
``antipodal``
    A Dex-Net/GPD-style baseline with its own candidates: antipodal point pairs sampled on
    the mesh within the opening, through the same gripper and collision checks, ranked by
    the point-contact epsilon of the sampled points (:mod:`softgrasp.planner.antipodal`).

A placement is where the pads press: two candidates are the same placement when their
contact points agree within :data:`SAME_PLACEMENT` (in either order) and their pads' across
directions are parallel (a mirror twin with the approach reversed is the same trial).
The squeeze of every trial follows the lift settings (``grip_multiple`` times the grasp's
own soft-contact ``min_grip_force``, or a fixed ``grip_force``), the same rule for every
planner; a grasp whose ``min_grip_force`` is not a positive number (its own model holds
the weight with no squeeze) fails without a simulation (outcome ``"no_squeeze"``), and so
does one whose pads' beds cannot be laid (``"not_simulated"``, the reason kept). With
``min_squeeze`` the first ``ours`` placement is also bisected for the least
multiple of its ``min_grip_force`` that holds: the simulated counterpart of the prediction.

:func:`study_rows` returns one row per ``ok`` candidate of every planner (plain values,
lengths in the caller's units), the rows a sweep with a ``[lift]`` table writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from ..planner import Candidate, PlanResult
from ..quality import point_contact_epsilon
from .lift import LiftSettings, LiftTrial, lift_settings, lift_test
from .rebuild import grasp_from_candidate

__all__ = ["PLANNERS", "SAME_PLACEMENT", "LiftStudy", "lift_study", "placement_ranks",
           "placements", "planner_orders", "point_epsilons", "study_rows"]

PLANNERS = ("ours", "area", "point", "polyhedral", "random", "antipodal")
SAME_PLACEMENT = 5e-4  # m: contact points this close are the same placement
_PARALLEL = 0.999  # |cos| of the pads' across directions of one placement


@dataclass(frozen=True)
class LiftStudy:
    """Settings of one object's study (the sweep's ``[lift]`` table; SI units).

    Attributes
    ----------
    lift : LiftSettings
        The trial (every key of the table that is not one of the fields below).
    top : int
        Distinct placements executed per planner (5).
    planners : tuple of str
        Of :data:`PLANNERS` (all by default).
    antipodal_samples, antipodal_approaches : int
        Surface samples of the antipodal baseline (200) and approach directions per pair (8).
    min_squeeze : bool
        Bisect the first ``ours`` placement's least holding squeeze (True).
    squeeze_range : tuple of float
        Multiples of ``min_grip_force`` the bisection searches ((0.25, 8)).
    squeeze_steps : int
        Bisection steps in log-space (5: the bound within a factor 32**(1/32) ~ 1.11).
    """

    lift: LiftSettings = field(default_factory=LiftSettings)
    top: int = 5
    planners: tuple = PLANNERS
    antipodal_samples: int = 200
    antipodal_approaches: int = 8
    min_squeeze: bool = True
    squeeze_range: tuple = (0.25, 8.0)
    squeeze_steps: int = 5

    def __post_init__(self):
        for name in ("top", "antipodal_samples", "antipodal_approaches", "squeeze_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"lift.{name}: must be an integer >= 1, got {value!r}")
        unknown = [p for p in self.planners if p not in PLANNERS]
        if unknown or not self.planners:
            raise ValueError(f"lift.planners: must be a non-empty list of {PLANNERS}, got "
                             f"{list(self.planners)!r}")
        if not isinstance(self.min_squeeze, bool):
            raise ValueError(f"lift.min_squeeze: must be true or false, got "
                             f"{self.min_squeeze!r}")
        bounds = tuple(self.squeeze_range) if isinstance(self.squeeze_range,
                                                          (tuple, list)) else ()
        if not (len(bounds) == 2 and all(isinstance(b, (int, float)) and not isinstance(
                b, bool) for b in bounds) and 0 < bounds[0] < bounds[1] < math.inf):
            raise ValueError(f"lift.squeeze_range: must be two multiples 0 < low < high, got "
                             f"{self.squeeze_range!r}")


_STUDY_KEYS = tuple(f.name for f in fields(LiftStudy) if f.name != "lift")


def lift_study(data: dict | None = None, source: str = "[lift]") -> LiftStudy:
    """:class:`LiftStudy` from a ``[lift]`` table: the study's keys, the rest the trial's
    (:func:`~softgrasp.simulate.lift.lift_settings`; an unknown key is named)."""
    data = dict(data or {})
    trial_keys = sorted(f.name for f in fields(LiftSettings))
    unknown = sorted(set(data) - set(trial_keys) - set(_STUDY_KEYS))
    if unknown:
        raise ValueError(f"{source}: unknown lift setting(s) {unknown}; known: the trial's "
                         f"{trial_keys} and the study's {list(_STUDY_KEYS)}")
    own = {k: data.pop(k) for k in _STUDY_KEYS if k in data}
    for key in ("planners", "squeeze_range"):
        if isinstance(own.get(key), list):
            own[key] = tuple(own[key])
    return LiftStudy(lift_settings(data, source), **own)


def placements(candidates: list) -> np.ndarray:
    """(n,) placement id of each candidate (0, 1, ... in order of first appearance)."""
    ids = np.full(len(candidates), -1, dtype=int)
    seen: list[tuple[np.ndarray, np.ndarray]] = []
    for i, c in enumerate(candidates):
        points = np.array([ct.point for ct in c.contacts], dtype=float)
        across = np.asarray(c.across, dtype=float)
        for j, (other, other_across) in enumerate(seen):
            same = min(np.abs(points - other).max(), np.abs(points[::-1] - other).max())
            if same <= SAME_PLACEMENT and abs(float(across @ other_across)) >= _PARALLEL:
                ids[i] = j
                break
        else:
            ids[i] = len(seen)
            seen.append((points, across))
    return ids


def point_epsilons(candidates: list, result: PlanResult) -> np.ndarray:
    """(n,) each candidate's hard point contacts' epsilon in their span (NaN on failure)."""
    props = result.object
    out = np.full(len(candidates), np.nan)
    for i, c in enumerate(candidates):
        value = point_contact_epsilon([ct.point for ct in c.contacts],
                                      [ct.normal for ct in c.contacts], result.gripper.mu,
                                      props.center_of_mass, props.torque_scale)
        out[i] = value.value
    return out


def _descending(values: np.ndarray, tie: np.ndarray) -> np.ndarray:
    keyed = np.where(np.isnan(values), -np.inf, values)
    return np.lexsort((np.arange(len(values)), -tie, -keyed))


def planner_orders(candidates: list, point_epsilon: np.ndarray, ids: np.ndarray,
                   seed: int) -> dict:
    """Each same-candidate planner's order of ``candidates`` (index arrays, best first);
    ``ids`` their placements (the random planner draws placements, not candidates)."""
    q = [c.quality for c in candidates]
    epsilon = np.array([x.epsilon.value for x in q], dtype=float)
    area = np.array([x.epsilon_ciocarlie.value for x in q], dtype=float)
    polyhedral = np.array([x.epsilon_fc.value for x in q], dtype=float)
    draw = np.random.default_rng(seed).random(int(ids.max()) + 1 if len(ids) else 0)[ids]
    return {"ours": np.arange(len(candidates)),  # the plan's ranked order
            "area": _descending(area, epsilon), "point": _descending(point_epsilon, epsilon),
            "polyhedral": _descending(polyhedral, epsilon),
            "random": np.lexsort((np.arange(len(candidates)), draw))}


def placement_ranks(order: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """(n,) 1-based rank of each candidate's placement in ``order`` (twins share one)."""
    rank_of: dict = {}
    for index in order:
        rank_of.setdefault(int(ids[index]), len(rank_of) + 1)
    return np.array([rank_of[int(p)] for p in ids], dtype=int)


class _Trials:
    """Lift trials of one object's candidates, each placement run once."""

    def __init__(self, result: PlanResult, study: LiftStudy):
        self.result, self.study = result, study
        self.done: dict = {}
        self.seconds = 0.0

    def grasp(self, candidate: Candidate):
        r = self.result
        # "probe": pads at the planned contact's plane, as simulate --test lift places them
        # (the mesh pieces' hull can bridge a concavity and set a pad off the surface).
        return grasp_from_candidate(candidate, r.surface, r.gripper, r.object, r.settings,
                                    pieces="probe")

    def run(self, key, candidate: Candidate) -> LiftTrial:
        if key not in self.done:
            grasp = self.grasp(candidate)
            if self.study.lift.grip_force is None and not (
                    math.isfinite(grasp.min_grip_force) and grasp.min_grip_force > 0):
                # No squeeze is a multiple of it: by the plan's own model no squeeze holds
                # the weight, a failed grasp whichever planner proposed it.
                trial = LiftTrial(False, "no_squeeze", None, math.nan, grasp.min_grip_force,
                                  math.nan, math.nan, 0.0, 0.0, 0.0,
                                  {"why": "the plan's min_grip_force is not a positive "
                                          "number"})
            else:
                try:
                    trial = lift_test(grasp, self.study.lift)
                except ValueError as exc:  # a bed that cannot be built: a failure, said why
                    trial = LiftTrial(False, "not_simulated", None, math.nan,
                                      grasp.min_grip_force, math.nan, math.nan, 0.0, 0.0, 0.0,
                                      {"why": str(exc)})
            self.seconds += trial.seconds
            self.done[key] = trial
        return self.done[key]

    def min_squeeze(self, candidate: Candidate) -> tuple[float, int]:
        """The least multiple of ``min_grip_force`` found to hold (inf when the top of the
        range fails; NaN when a trial was unstable) and the trials it took."""
        s = self.study
        grasp = self.grasp(candidate)
        if not (math.isfinite(grasp.min_grip_force) and grasp.min_grip_force > 0):
            return math.nan, 0
        low, high = (math.log(v) for v in s.squeeze_range)

        def holds(log_multiple: float) -> bool | None:
            trial = lift_test(grasp, replace(s.lift, grip_multiple=math.exp(log_multiple),
                                             grip_force=None))
            self.seconds += trial.seconds
            return None if trial.outcome == "unstable" else trial.success

        top = holds(high)
        if top is None:
            return math.nan, 1
        if not top:
            return math.inf, 1
        for _ in range(s.squeeze_steps):
            middle = 0.5 * (low + high)
            held = holds(middle)
            if held is None:
                return math.nan, s.squeeze_steps + 1
            low, high = (low, middle) if held else (middle, high)
        return math.exp(high), s.squeeze_steps + 1


def _trial_columns(trial: LiftTrial | None, metres_per_unit: float) -> dict:
    if trial is None:
        return {"lift_tried": False, "lift_success": None, "lift_outcome": None,
                "lift_phase": None, "lift_grip_force": None, "lift_max_translation": None,
                "lift_max_rotation": None, "lift_lifted": None, "lift_seconds": None}
    k = 1.0 / metres_per_unit
    return {"lift_tried": True, "lift_success": bool(trial.success),
            "lift_outcome": trial.outcome, "lift_phase": trial.phase,
            "lift_grip_force": trial.grip_force,
            "lift_max_translation": trial.max_translation * k,
            "lift_max_rotation": trial.max_rotation, "lift_lifted": trial.lifted * k,
            "lift_seconds": trial.seconds}


def study_rows(result: PlanResult, study: LiftStudy, seed: int,
               metres_per_unit: float = 1.0, row: Any = None) -> list[dict]:
    """One row per ``ok`` candidate of each planner, with its ranks and its trial.

    Parameters
    ----------
    result : PlanResult
        The object's plan (its ``ranked`` candidates are the same-candidate planners').
    study : LiftStudy
    seed : int
        Of the random planner and the antipodal sampling.
    metres_per_unit : float
        Lengths of the rows are in units of this many metres.
    row : callable, optional
        ``row(candidate, metres_per_unit) -> dict``: the candidate's own columns (the
        sweep's :func:`~softgrasp.sweep.point.candidate_row`; none by default).

    Returns
    -------
    list of dict
        Columns ``family`` (``"softgrasp"`` for the plan's candidates, ``"antipodal"``),
        ``placement``, ``point_epsilon``, ``rank_<planner>`` (the placement's 1-based rank in
        that planner's order; None for the other family), ``lift_*`` (the trial, or
        ``lift_tried`` False beyond every planner's ``top``), ``min_squeeze_multiple``
        (on the first ``ours`` placement), ``lift_trials_seconds`` (the object's total).
    """
    trials = _Trials(result, study)
    rows: list[dict] = []
    same = [p for p in study.planners if p != "antipodal"]
    ranked = list(result.ranked)
    if ranked and same:
        rows += _family_rows(ranked, result, study, trials, seed, same, "softgrasp",
                             metres_per_unit, row)
    if "antipodal" in study.planners:
        from ..planner.antipodal import plan_antipodal

        baseline = plan_antipodal(result.surface, result.gripper, result.settings,
                                  result.object, result.support, study.antipodal_samples,
                                  study.antipodal_approaches, seed)
        if baseline.ranked:
            rows += _family_rows(list(baseline.ranked), result, study, trials, seed,
                                 ["antipodal"], "antipodal", metres_per_unit, row)
    for r in rows:
        r["lift_trials_seconds"] = trials.seconds
    return rows


def _family_rows(candidates: list, result: PlanResult, study: LiftStudy, trials: _Trials,
                 seed: int, planners: list, family: str, metres_per_unit: float,
                 row: Any) -> list[dict]:
    ids = placements(candidates)
    point = point_epsilons(candidates, result)
    if family == "antipodal":
        orders = {"antipodal": np.arange(len(candidates))}  # ranked by its own epsilon
    else:
        orders = planner_orders(candidates, point, ids, seed)
    ranks = {p: placement_ranks(orders[p], ids) for p in planners}
    best = {int(ids[i]) for p in planners for i in range(len(candidates))
            if ranks[p][i] <= study.top}
    squeeze = {}
    if study.min_squeeze and family == "softgrasp" and "ours" in planners:
        multiple, count = trials.min_squeeze(candidates[0])
        squeeze = {"min_squeeze_multiple": multiple, "min_squeeze_trials": count}
    out = []
    for i, c in enumerate(candidates):
        placement = int(ids[i])
        trial = trials.run((family, placement), c) if placement in best else None
        values = dict(row(c, metres_per_unit)) if row is not None else {"index": c.index}
        values.update({"family": family, "placement": placement,
                       "point_epsilon": float(point[i])})
        values.update({f"rank_{p}": (int(ranks[p][i]) if p in ranks else None)
                       for p in PLANNERS})
        values.update(_trial_columns(trial, metres_per_unit))
        first = placement == int(ids[0]) and family == "softgrasp"
        for key in ("min_squeeze_multiple", "min_squeeze_trials"):
            values[key] = squeeze.get(key) if first else None
        out.append(values)
    return out
