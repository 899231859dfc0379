"""Classical polyhedral Ferrari–Canny epsilon: linearized cones, qhull, facet offsets.

Each contact's unit-normal-force set ``E_i = {c_i + B_i v : ||v|| <= 1}`` is replaced by
``edges`` of its boundary points (inscribed, so the polytope lies inside the exact wrench
space and this epsilon never exceeds :func:`~softgrasp.quality.wrench_ball`'s):

- hard contacts: ``v`` on a regular ``edges``-gon of the tangential circle (the usual
  friction-cone edges ``n + mu·t_j``);
- soft contacts: ``v`` on ``edges`` points of the unit sphere in ``(t1, t2, tau/en)``
  (a Fibonacci lattice), so torsion is linearized together with friction, as GraspIt! does
  with its friction ellipsoid, rather than bolted on as independent torsion columns;
- frictionless contacts: the single wrench ``c_i``.

Epsilon is read straight from qhull's facet equations (``normal·x + offset <= 0`` inside,
unit normals), ``eps = min(-offset)``: no per-facet optimisation is needed.

qhull can fail on a polytope that is full-dimensional and contains the origin: with many
edges the lattice points of two pads give nearly coplanar facets, and qhull stops with a
topology error (QH6271 "dupridge"; the tests' tilted pair at 190–250 edges for L1 and at
50 for Linf). Such a failure is not a verdict. The hull is built again from points
moved *inward*, ``x_j -> (1 - shrink·r_j) x_j`` with seeded ``r_j`` uniform in ``[0, 1)``,
for ``shrink`` = 1e-9, 1e-7, 1e-5, 1e-3 in turn. The origin is one of the points (L1) or a
sum of them (Linf), so every moved point lies in the original polytope ``P`` and their hull
``P'`` is inside ``P``: its inradius is still a lower bound of ``P``'s, and of the exact
epsilon. ``P'`` contains ``(1 - shrink) P``, so that inradius is at least ``(1 - shrink)``
times ``P``'s: the value loses at most the relative ``shrink`` reported. (qhull's own
joggle, option ``QJ``, moves points outward as well, so its hull is not inscribed: on the
tilted pair at 200 edges it gives 0.08638240869, above the polytope's true inradius
0.08638240504.) Statuses: ``"optimal"``; ``"not_force_closure"`` when the points span fewer
than six dimensions (a flat polytope holds no ball) or the origin is not interior (smallest
offset <= 1e-12 of the points' size); ``"hull_failed"`` (``value`` NaN) when qhull fails
even on the moved points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import ConvexHull, QhullError

from softgrasp.quality.conditioning import WrenchFrame
from softgrasp.quality.contact import (
    Contact,
    unit_wrench_sets,
    validate_center,
    validate_contacts,
    validate_torque_scale,
)
from softgrasp.quality.epsilon import NORMS
from softgrasp.quality.polyhedral_pairs import two_contact_polyhedral

_MAX_MINKOWSKI_POINTS = 200_000
_RANK_TOLERANCE = 1e-9
_SHRINKS = (1e-9, 1e-7, 1e-5, 1e-3)
_SHRINK_SEED = 20251215


@dataclass(frozen=True)
class PolyhedralResult:
    """Outcome of :func:`ferrari_canny`.

    Attributes
    ----------
    value : float
        Epsilon of the linearized grasp (N, torques divided by ``torque_scale``); 0 when the
        origin is not interior, NaN when the hull could not be built.
    status : str
        ``"optimal"``, ``"not_force_closure"`` (the linearized polytope is flat or does not
        hold the origin inside) or ``"hull_failed"`` (qhull failed on the points and on
        every inward-moved copy of them; nothing is known).
    facets : int
        Facets of the hull (qhull; 0 when none was built), or for two soft contacts the
        facet normals enumerated in closed form (:mod:`softgrasp.quality.polyhedral_pairs`;
        a superset of the facets).
    points : int
        Points handed to qhull, or the ``2 * edges`` linearized wrenches of two contacts.
    shrink : float
        Relative inward move of the points the hull was built from: 0 when qhull took the
        points as they are (and always for the closed form); else ``value`` is a lower
        bound of the linearized polytope's inradius, at least ``1 - shrink`` times it
        (module docstring).
    """

    value: float
    status: str
    facets: int
    points: int
    shrink: float = 0.0


def cone_directions(dimension: int, edges: int) -> np.ndarray:
    """Unit vectors ``v`` (edges, 3) linearizing a contact's ``(t1, t2, tau/en)`` ball."""
    if dimension == 1:
        return np.zeros((1, 3))
    if dimension == 3:
        angles = 2.0 * np.pi * np.arange(edges) / edges
        return np.stack([np.cos(angles), np.sin(angles), np.zeros(edges)], axis=1)
    index = np.arange(edges) + 0.5
    height = 1.0 - 2.0 * index / edges
    radius = np.sqrt(np.maximum(0.0, 1.0 - height * height))
    azimuth = np.pi * (1.0 + 5.0**0.5) * index
    return np.stack([radius * np.cos(azimuth), radius * np.sin(azimuth), height], axis=1)


def linearized_wrenches(contacts: Sequence[Contact], center: ArrayLike, torque_scale: float,
                        edges: int) -> list[np.ndarray]:
    """Per contact, the wrenches (m_i, 6) of the linearized unit-normal-force set."""
    c, B = unit_wrench_sets(contacts, center, torque_scale)
    return [c[i] + cone_directions(contact.cone_dimension, edges) @ B[i].T
            for i, contact in enumerate(contacts)]


def _hull_vertices(points: np.ndarray) -> np.ndarray:
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:
        return points  # not full-dimensional yet, or a qhull failure: keep everything


def inscribed_hull(points: np.ndarray) -> tuple[ConvexHull | None, float]:
    """qhull of ``points`` (n, 6), or of points moved inward when qhull fails on them.

    Returns ``(hull, shrink)``: ``shrink`` is 0 for the points as given, else the largest
    relative move toward the origin, ``x_j -> (1 - shrink·r_j) x_j`` with seeded ``r_j`` in
    ``[0, 1)``; ``(None, nan)`` when every attempt failed. The origin must lie in the
    points' hull (it does for both norms of :func:`ferrari_canny`): then the moved points lie
    in it too, and the hull returned is inscribed in the original one.
    """
    try:
        return ConvexHull(points), 0.0
    except QhullError:
        pass  # a topology error (dupridge) on nearly coplanar facets: not a verdict
    # Independent random factors break the near-coplanarity; a uniform scaling would not.
    factors = np.random.default_rng(_SHRINK_SEED).random(len(points))
    for shrink in _SHRINKS:
        try:
            return ConvexHull(points * (1.0 - shrink * factors)[:, None]), shrink
        except QhullError:
            continue
    return None, float("nan")


def _spans_six_dimensions(points: np.ndarray) -> bool:
    singular = np.linalg.svd(points, compute_uv=False)
    return bool(singular[0] > 0.0 and singular[-1] > _RANK_TOLERANCE * singular[0])


def ferrari_canny(contacts: Sequence[Contact], center: ArrayLike, torque_scale: float,
                  norm: str = "L1", edges: int = 8, method: str = "auto") -> PolyhedralResult:
    """Polyhedral Ferrari–Canny epsilon with linearized friction cones (qhull).

    Parameters
    ----------
    contacts : sequence of Contact
    center : array_like, shape (3,)
        Reference point of the torques (metres).
    torque_scale : float
        Length (metres) dividing the torques.
    norm : {"L1", "Linf"}
        Hull of the union (total normal force <= 1) or Minkowski sum (each <= 1).
    edges : int
        Boundary points per friction cone (>= 3); see the module docstring.
    method : {"auto", "facet_pairs", "qhull"}
        ``"qhull"``: the 6-D hull of the linearized wrenches. ``"facet_pairs"``: for two
        soft contacts, the facets from two 3-D hulls in closed form
        (:mod:`softgrasp.quality.polyhedral_pairs`; the same value to rounding, 20-90x
        faster), falling back to qhull where it does not apply. ``"auto"`` (default) is
        ``"facet_pairs"``.

    Returns
    -------
    PolyhedralResult
    """
    contacts = validate_contacts(contacts)
    center = validate_center(center)
    torque_scale = validate_torque_scale(torque_scale)
    if norm not in NORMS:
        raise ValueError(f"norm must be one of {NORMS}, got {norm!r}")
    if isinstance(edges, bool) or not isinstance(edges, (int, np.integer)) or edges < 3:
        raise ValueError(f"edges must be an integer >= 3, got {edges!r}")
    if method not in ("auto", "facet_pairs", "qhull"):
        raise ValueError(f"method must be 'auto', 'facet_pairs' or 'qhull', got {method!r}")
    # The hull is taken where the wrenches are well scaled (``conditioning``): facets map
    # to facets, {n·x = o} to {(M n)·x' = o}, so the offsets come back exactly.
    frame = WrenchFrame.for_contacts(contacts, center, torque_scale)
    if len(contacts) == 2 and method != "qhull":  # the facets in closed form, no 6-D hull
        pair = two_contact_polyhedral(contacts, frame, cone_directions(4, int(edges)), norm)
        if pair is not None:
            status = "optimal" if pair.closed else "not_force_closure"
            return PolyhedralResult(pair.value, status, pair.candidates, 2 * int(edges))
    sets = linearized_wrenches(contacts, frame.center, frame.torque_scale, int(edges))
    points = _linearized_polytope(sets, norm, edges)
    if len(points) < 7 or not _spans_six_dimensions(points):
        return PolyhedralResult(0.0, "not_force_closure", 0, len(points))
    hull, shrink = inscribed_hull(points)
    if hull is None:
        return PolyhedralResult(float("nan"), "hull_failed", 0, len(points), shrink)
    offsets = -hull.equations[:, 6]
    if offsets.min() <= 1e-12 * np.abs(points).max():
        return PolyhedralResult(0.0, "not_force_closure", len(offsets), len(points), shrink)
    if not frame.identity:
        offsets = offsets / frame.lengths(hull.equations[:, :6])
    return PolyhedralResult(float(offsets.min()), "optimal", len(offsets), len(points), shrink)


def _linearized_polytope(sets: list[np.ndarray], norm: str, edges: int) -> np.ndarray:
    """Points (n, 6) whose hull is the linearized wrench space: the origin and every
    contact's wrenches (L1), or the Minkowski sum of ``conv(0, set_i)`` (Linf)."""
    if norm == "L1":
        return np.concatenate([np.zeros((1, 6))] + sets)
    points = np.zeros((1, 6))
    for index, wrenches in enumerate(sets):
        summands = np.concatenate([np.zeros((1, 6)), wrenches])
        if len(points) * len(summands) > _MAX_MINKOWSKI_POINTS:
            raise ValueError(
                f"edges={edges} makes the Minkowski sum too large "
                f"({len(points) * len(summands)} points); use fewer edges or norm='L1'")
        points = (points[:, None, :] + summands[None]).reshape(-1, 6)
        # Pruned to hull vertices between contacts only: the final hull is the caller's,
        # and building it twice doubled the time of the largest hull.
        if index < len(sets) - 1:
            points = _hull_vertices(points)
    return points
