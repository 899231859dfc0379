"""Shared plumbing for the two conic backends: statuses and cached sparse patterns.

Clarabel solves ``min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K``. Every program here is small and
solved many times with the same sparsity, so the column-compressed pattern of ``A`` is
computed once per structure and only the values are gathered from a dense matrix per call;
the modelling overhead, not the solver, is what dominates small problems.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp

BACKENDS = ("clarabel", "cvxpy")

_SOLVED = {clarabel.SolverStatus.Solved, clarabel.SolverStatus.AlmostSolved}
_INFEASIBLE = {clarabel.SolverStatus.PrimalInfeasible, clarabel.SolverStatus.AlmostPrimalInfeasible}


def validate_backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    return backend


def clarabel_settings(tolerance: float = 1e-9) -> clarabel.DefaultSettings:
    """Settings for the reusable solvers.

    Equilibration is off: Clarabel computes its Ruiz scaling when a solver is created and
    keeps it through data updates, so with it on, a cached solver's answer depended on which
    problem had created it (a qhull-certified epsilon changed status after other grasps had
    been evaluated first). The programs here are small and built from unit vectors, so
    they are well scaled without it; the same input now gives the same output bit for bit.
    """
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = tolerance
    settings.tol_gap_rel = tolerance
    settings.tol_feas = tolerance
    settings.presolve_enable = False
    settings.equilibrate_enable = False
    return settings


_DEFAULT_SETTINGS = clarabel_settings()


def status_name(status: clarabel.SolverStatus) -> str:
    """Map a Clarabel status to this package's vocabulary."""
    if status in _SOLVED:
        return "optimal"
    if status in _INFEASIBLE:
        return "infeasible"
    if status in (clarabel.SolverStatus.DualInfeasible, clarabel.SolverStatus.AlmostDualInfeasible):
        return "unbounded"
    return f"solver_error: {status}"


def cvxpy_status_name(status: str) -> str:
    import cvxpy as cp

    if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return "optimal"
    if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return "infeasible"
    if status in (cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE):
        return "unbounded"
    return f"solver_error: {status}"


class SparsePattern:
    """Column-compressed pattern of a dense template; ``matrix(dense)`` gathers the values."""

    def __init__(self, mask: np.ndarray):
        cols, rows = np.nonzero(np.asarray(mask).T)  # sorted by column, then row
        self.shape = mask.shape
        self.rows, self.cols = rows, cols
        counts = np.bincount(cols, minlength=mask.shape[1])
        self.indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

    def matrix(self, dense: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((dense[self.rows, self.cols], self.rows, self.indptr),
                             shape=self.shape)


@lru_cache(maxsize=64)
def empty_quadratic(n: int) -> sp.csc_matrix:
    return sp.csc_matrix((n, n))


class ReusableSolver:
    """A Clarabel solver kept per program structure; later calls only update ``A`` and ``b``.

    Creating a solver and a scipy matrix costs several times the solve itself on these small
    programs, so values are written into the cached solver (Clarabel's data update) instead.
    """

    def __init__(self, q: np.ndarray, pattern: SparsePattern, cones: list,
                 settings: clarabel.DefaultSettings | None = None):
        self.q = q
        self.pattern = pattern
        self.cones = cones
        self.settings = settings or _DEFAULT_SETTINGS
        self.solver: Any = None

    def solve(self, A_dense: np.ndarray,
              b: np.ndarray) -> tuple[str, np.ndarray | None, np.ndarray | None]:
        """Return ``(status, x, z)``; never raises on solver trouble."""
        try:
            if self.solver is None:
                self.solver = clarabel.DefaultSolver(
                    empty_quadratic(len(self.q)), self.q, self.pattern.matrix(A_dense), b,
                    self.cones, self.settings)
            else:
                self.solver.update(A=A_dense[self.pattern.rows, self.pattern.cols], b=b)
            solution = self.solver.solve()
        except Exception as error:  # noqa: BLE001 - a solver failure is a status, not a crash
            self.solver = None
            return f"solver_error: {error}", None, None
        return status_name(solution.status), np.asarray(solution.x), np.asarray(solution.z)


def solve_clarabel(
    q: np.ndarray, A: sp.csc_matrix, b: np.ndarray, cones: list,
    settings: clarabel.DefaultSettings | None = None,
) -> tuple[str, np.ndarray | None, np.ndarray | None, Any]:
    """Run Clarabel; return ``(status, x, z, solution)`` and never raise on solver trouble."""
    try:
        solver = clarabel.DefaultSolver(empty_quadratic(len(q)), q, A, b, cones,
                                        settings or _DEFAULT_SETTINGS)
        solution = solver.solve()
    except Exception as error:  # noqa: BLE001 - a solver failure is a status, not a crash
        return f"solver_error: {error}", None, None, None
    return status_name(solution.status), np.asarray(solution.x), np.asarray(solution.z), solution
