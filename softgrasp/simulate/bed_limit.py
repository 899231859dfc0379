"""The exact Coulomb limit of a bed's own pressure field, to explain the bed's slip loads.

The plan predicts with the soft cone ``ft² + tau²/e_n² <= mu² p²``, an ellipsoid standing
in for the true limit surface of a pressure field under Coulomb friction. A bed of
point contacts (:mod:`softgrasp.simulate.bed`) has that true limit surface: each node
``i`` of pad ``k`` carries a normal force ``p_k w_i`` (``w_i`` the shape of the field the
squeeze left, read from MuJoCo, scaled by the pad's total ``p_k``) and a friction force
``|t_i| <= mu p_k w_i`` in its tangent plane. :func:`bed_min_effort` is the least pad
force that resists a wrench under those cones (a second-order cone program, Clarabel),
the analogue of :func:`softgrasp.quality.min_effort` for the bed. With it a bed's slip
load splits into three ratios:

* simulated / bed limit: MuJoCo against the statics of its own contacts (creep, the
  onset reading, the pressure field moving under load);
* bed limit / soft cone at the bed's ``e_n``: the ellipsoid against the true limit surface
  (the soft cone's own approximation, largest under combined force and torsion);
* soft cone at the bed's ``e_n`` / plan: the pressure field against the plan's Winkler
  patch (grid, curved versus projected area, pad edge).

SI units: m, N, N·m.
"""

from __future__ import annotations

import math

import clarabel
import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from ..quality._conic import solve_clarabel

__all__ = ["bed_min_effort", "tangent_bases"]


def tangent_bases(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit tangents per unit normal, (m, 3) each, orthogonal to it and each other."""
    normals = np.asarray(normals, dtype=float)
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    first = np.cross(normals, helper)
    first /= np.linalg.norm(first, axis=1, keepdims=True)
    return first, np.cross(normals, first)


def bed_min_effort(pads: ArrayLike, points: ArrayLike, normals: ArrayLike, forces: ArrayLike,
                   mu: float, wrench: ArrayLike, center: ArrayLike,
                   objective: str = "sum_normal", pad_forces: ArrayLike | None = None) -> float:
    """Least pad force for which the bed's contacts resist the external ``wrench`` on the
    object (force N, torque N·m about ``center``; the contacts apply ``-wrench``), as
    :func:`softgrasp.quality.min_effort` takes it.

    Parameters
    ----------
    pads : (m,) array_like of int
        Each contact's pad (0 or 1).
    points, normals : (m, 3) array_like
        Contact points (m) and unit normals into the object.
    forces : (m,) array_like
        Normal forces of the squeezed bed, N: only their shape within each pad is used.
    mu : float
    wrench : (6,) array_like
    center : (3,) array_like
    objective : {"sum_normal", "max_normal"}
        Minimise the pads' total force (their sum) or the larger one; the normal forces of
        pad ``k`` are ``p_k`` times its field's shape.
    pad_forces : (2,) array_like, optional
        The squeezed pads' forces (N) that ``forces`` add up to as ``p_k`` measures them
        (along the pad normal, say); default: the sums of ``forces``.

    Returns
    -------
    float
        The least objective, N; NaN when no pad forces resist the wrench (or the solver
        fails).
    """
    pads = np.asarray(pads, dtype=int)
    points = np.asarray(points, dtype=float)
    normals = np.asarray(normals, dtype=float)
    forces = np.clip(np.asarray(forces, dtype=float), 0.0, None)
    if objective not in ("sum_normal", "max_normal"):
        raise ValueError(f"objective: must be 'sum_normal' or 'max_normal', got {objective!r}")
    totals = (np.bincount(pads, weights=forces, minlength=2)[:2] if pad_forces is None
              else np.asarray(pad_forces, dtype=float))
    if not np.all(totals > 0):
        return math.nan
    q, A, b, cones = _program(pads, points, normals, forces / totals[pads], mu, wrench,
                              center, objective == "max_normal")
    status, x, _, _ = solve_clarabel(q, A, b, cones)
    if status != "optimal" or x is None:
        return math.nan
    return float(x[-1] if objective == "max_normal" else x[0] + x[1])


def _program(pads: np.ndarray, points: np.ndarray, normals: np.ndarray, shape: np.ndarray,
             mu: float, wrench: ArrayLike, center: ArrayLike, largest: bool) -> tuple:
    """Clarabel's ``(q, A, b, cones)`` of :func:`bed_min_effort`: variables ``p1, p2``, two
    tangential forces per node and, minimising the larger pad force, its bound ``z``."""
    first, second = tangent_bases(normals)
    levers = points - np.asarray(center, dtype=float)
    m = len(pads)
    extra = 1 if largest else 0
    n = 2 + 2 * m + extra  # p1, p2, the tangential forces, the larger pad force
    equality = np.zeros((6, n))
    for k in range(2):
        mine = pads == k
        push = shape[mine, None] * normals[mine]
        equality[:3, k] = push.sum(0)
        equality[3:, k] = np.cross(levers[mine], push).sum(0)
    for j, tangent in enumerate((first, second)):
        columns = 2 + 2 * np.arange(m) + j
        equality[:3, columns] = tangent.T
        equality[3:, columns] = np.cross(levers, tangent).T
    rows = [sp.csr_matrix(equality)]
    bounds = [-np.asarray(wrench, dtype=float)]
    cones: list = [clarabel.ZeroConeT(6)]
    if extra:  # p_k <= z
        limit = np.zeros((2, n))
        limit[:, :2] = np.eye(2)
        limit[:, -1] = -1.0
        rows.append(sp.csr_matrix(limit))
        bounds.append(np.zeros(2))
    positive = sp.csr_matrix((-np.ones(2), ([0, 1], [0, 1])), shape=(2, n))
    rows.append(positive)
    bounds.append(np.zeros(2))
    cones.append(clarabel.NonnegativeConeT(2 + 2 * extra))
    # (mu w_i p_k, t_i) in the second-order cone, three rows per node.
    data, row_index, column_index = [], [], []
    for i in range(m):
        data += [-mu * shape[i], -1.0, -1.0]
        row_index += [3 * i, 3 * i + 1, 3 * i + 2]
        column_index += [int(pads[i]), 2 + 2 * i, 3 + 2 * i]
    rows.append(sp.csr_matrix((data, (row_index, column_index)), shape=(3 * m, n)))
    bounds.append(np.zeros(3 * m))
    cones += [clarabel.SecondOrderConeT(3)] * m
    q = np.zeros(n)
    if extra:
        q[-1] = 1.0
    else:
        q[:2] = 1.0
    return q, sp.vstack(rows).tocsc(), np.concatenate(bounds), cones
