"""Ferrari-Canny epsilon of hard point contacts in the wrench subspace their wrenches span.

The baseline metric of GraspIt!/Dex-Net style planners. Each contact is a HARD point
contact (Coulomb cone, no torsional friction) linearized by ``edges`` edge forces of unit
normal force,

    f_ij = n_i + mu (cos(theta_j) t1_i + sin(theta_j) t2_i),  theta_j = 2 pi j / edges,

(cone half-angle ``atan(mu)`` about the inward normal ``n_i``), with the wrenches
``w_ij = (f_ij, (p_i - c) x f_ij / L)`` about the centre of mass ``c``, torques divided by
the length ``L`` (``torque_scale``), in the order ``[fx, fy, fz, tx, ty, tz]``.

Two point contacts can never resist a torque about the line through them, so their 6-D
epsilon is 0 for every two-finger grasp (the planner's ``epsilon_point``) and ranks
nothing. This metric works in the span of the wrenches instead: an orthonormal basis of
it (SVD, rank by the relative tolerance :data:`RANK_TOLERANCE`) gives coordinates in which
the convex hull of the origin and the ``w_ij`` (the L1 wrench space, total normal force
<= 1) is full-dimensional; epsilon is the smallest distance from the origin to a facet
plane (qhull, :func:`scipy.spatial.ConvexHull`) when the origin is strictly inside, else 0.
For two contacts with ``mu > 0`` the span is 5-D and epsilon > 0 exactly when the line
through the contacts lies inside both cones (an antipodal grasp). A span of one
dimension is handled without qhull (a frictionless antipodal pinch pushes back and forth
along its line and gets the distance to the nearer end).

The tangent frame ``(t1_i, t2_i)`` turns with the grasp, so the value is invariant under
a rigid motion of the points, normals and centre together: ``t1_i`` is the tangential
part of the direction from ``p_i`` to the centroid of the other contacts; when that is
degenerate (below ``1e-9`` of the grasp's size: the contacts lie on the normal's line),
the tangential part of ``c - p_i``; when that is degenerate too, the tangential part of
the first contact's :func:`softgrasp.quality.contact.tangent_frame` ``t1`` (the world axis
least aligned with the first normal), shared by every such contact (contacts and centre
on one line are symmetric about it, so the shared choice keeps the invariance);
``t2_i = n_i x t1_i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import nonnegative_finite_float, positive_finite_float
from .._vectors import cross3
from .contact import tangent_frame
from .polyhedral import inscribed_hull

__all__ = ["POINT_STATUSES", "RANK_TOLERANCE", "PointEpsilon", "edge_wrenches",
           "point_contact_epsilon", "tangent_references"]

RANK_TOLERANCE = 1e-9
"""Singular values below this fraction of the largest do not count toward the span."""
POINT_STATUSES = ("optimal", "not_force_closure", "hull_failed")
_DEGENERATE = 1e-9  # of the grasp's size: a tangential reference this short is no direction
_INSIDE = 1e-12  # of the largest coordinate: a facet this close passes through the origin


@dataclass(frozen=True)
class PointEpsilon:
    """Outcome of :func:`point_contact_epsilon`.

    Attributes
    ----------
    value : float
        Epsilon in the span (forces per unit total normal force, torques divided by
        ``torque_scale``; dimensionless); 0 unless ``"optimal"``; NaN for
        ``"hull_failed"``.
    dimension : int
        Rank of the span of the contacts' wrenches (5 for two contacts with friction).
    status : str
        ``"optimal"``, ``"not_force_closure"`` (the origin is not strictly inside the
        hull in the span) or ``"hull_failed"`` (qhull failed on the points and on every
        inward-moved copy, :func:`softgrasp.quality.polyhedral.inscribed_hull`; not seen
        in practice).
    facets : int
        Facets of the hull (2 for a one-dimensional span).
    shrink : float
        0 when qhull took the points as they are; else the relative inward move of the
        points, and ``value`` is a lower bound within that fraction.
    """

    value: float
    dimension: int
    status: str
    facets: int = 0
    shrink: float = 0.0


def _array(value: ArrayLike, name: str, shape: tuple) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be an array of numbers, got {value!r}") from None
    if array.ndim != len(shape) or any(s is not None and a != s
                                       for a, s in zip(array.shape, shape, strict=True)):
        wanted = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: must have shape {wanted}, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: must be finite, got {value!r}")
    return array


def _validated(points, normals, mu, center_of_mass, torque_scale,
               edges) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, float, int]:
    points = _array(points, "points", (None, 3))
    if len(points) == 0:
        raise ValueError("points: need at least one contact, got none")
    normals = _array(normals, "normals", (None, 3))
    if len(normals) != len(points):
        raise ValueError(f"normals: need one per point ({len(points)}), got {len(normals)}")
    lengths = np.linalg.norm(normals, axis=1)
    if np.any(lengths < 1e-12):
        bad = int(np.argmin(lengths))
        raise ValueError(f"normals: row {bad} is a zero vector, got {normals[bad].tolist()}")
    mu = nonnegative_finite_float("mu", mu)
    center = _array(center_of_mass, "center_of_mass", (3,))
    scale = positive_finite_float("torque_scale", torque_scale)
    if isinstance(edges, bool) or not isinstance(edges, int | np.integer) or edges < 3:
        raise ValueError(f"edges: must be an integer >= 3, got {edges!r}")
    return points, normals / lengths[:, None], mu, center, scale, int(edges)


def _tangential(vector: np.ndarray, normal: np.ndarray) -> np.ndarray:
    return vector - (vector @ normal) * normal


def tangent_references(points: np.ndarray, normals: np.ndarray,
                       center: np.ndarray) -> np.ndarray:
    """Each contact's ``t1`` (n, 3), unit and orthogonal to its normal (module docstring)."""
    count = len(points)
    size = max(float(np.ptp(points, axis=0).max()),
               float(np.linalg.norm(points - center, axis=1).max()), 1e-300)
    shared = tangent_frame(normals[0])[0]
    total = points.sum(axis=0)
    out = np.empty_like(points)
    for i, (p, n) in enumerate(zip(points, normals, strict=True)):
        # Lengths: the grasp's directions against its size, the unit fallbacks against 1.
        choices = [(center - p, size), (shared, 1.0), (tangent_frame(n)[0], 0.0)]
        if count > 1:
            choices.insert(0, ((total - p) / (count - 1) - p, size))
        for choice, reach in choices:
            r = _tangential(choice, n)
            length = float(np.linalg.norm(r))
            if length > _DEGENERATE * reach:
                out[i] = r / length
                break
    return out


def edge_wrenches(points: np.ndarray, normals: np.ndarray, mu: float, center: np.ndarray,
                  torque_scale: float, edges: int) -> np.ndarray:
    """The linearized wrenches (n * edges, 6) of unit normal force (one per contact when
    ``mu = 0``), contact by contact; ``normals`` unit and inward."""
    t1 = tangent_references(points, normals, center)
    t2 = np.stack([cross3(n, t) for n, t in zip(normals, t1, strict=True)])
    count = 1 if mu == 0.0 else edges
    theta = 2.0 * np.pi * np.arange(count) / edges
    tangential = (np.cos(theta)[None, :, None] * t1[:, None, :]
                  + np.sin(theta)[None, :, None] * t2[:, None, :])
    forces = normals[:, None, :] + mu * tangential  # (n, count, 3)
    arms = (points - center)[:, None, :]
    torques = np.cross(np.broadcast_to(arms, forces.shape), forces) / torque_scale
    return np.concatenate([forces, torques], axis=2).reshape(-1, 6)


def point_contact_epsilon(points: ArrayLike, normals: ArrayLike, mu: float,
                          center_of_mass: ArrayLike, torque_scale: float,
                          edges: int = 8) -> PointEpsilon:
    """Ferrari-Canny (L1) epsilon of hard point contacts in their wrenches' span.

    Parameters
    ----------
    points : (n, 3) array_like
        Contact points, m.
    normals : (n, 3) array_like
        Normals pointing INTO the object (the fingers' pushing directions); normalized.
    mu : float
        Coulomb friction coefficient, ``>= 0``.
    center_of_mass : (3,) array_like
        Centre of the torques, m.
    torque_scale : float
        Length dividing the torques, m (> 0).
    edges : int
        Edge forces per friction cone (>= 3).

    Returns
    -------
    PointEpsilon
        See the module docstring for the definition.
    """
    points, normals, mu, center, scale, edges = _validated(points, normals, mu,
                                                           center_of_mass, torque_scale, edges)
    wrenches = edge_wrenches(points, normals, mu, center, scale, edges)
    _, singular, vt = np.linalg.svd(wrenches, full_matrices=False)
    rank = int(np.sum(singular > RANK_TOLERANCE * singular[0]))
    coordinates = wrenches @ vt[:rank].T
    tolerance = _INSIDE * float(np.abs(coordinates).max())
    if rank == 1:
        low, high = float(coordinates.min()), float(coordinates.max())
        if low < -tolerance and high > tolerance:
            return PointEpsilon(min(-low, high), 1, "optimal", 2)
        return PointEpsilon(0.0, 1, "not_force_closure", 2)
    hull, shrink = inscribed_hull(np.vstack([np.zeros((1, rank)), coordinates]))
    if hull is None:
        return PointEpsilon(float("nan"), rank, "hull_failed", 0, shrink)
    offsets = -hull.equations[:, -1]
    if offsets.min() <= tolerance:
        return PointEpsilon(0.0, rank, "not_force_closure", len(offsets), shrink)
    return PointEpsilon(float(offsets.min()), rank, "optimal", len(offsets), shrink)
