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


@dataclass(frozen=True)
class PolyhedralResult:
    """Outcome of :func:`ferrari_canny`.

    Attributes
    ----------
    value : float
        Epsilon of the linearized grasp (N, torques divided by ``torque_scale``); 0 when the
        origin is not interior.
    status : str
        ``"optimal"`` or ``"not_force_closure"``.
    facets : int
        Facets of the hull (qhull), or for two soft contacts the facet normals enumerated
        in closed form (:mod:`softgrasp.quality.polyhedral_pairs`; a superset of the
        facets).
    points : int
        Points handed to qhull, or the ``2 * edges`` linearized wrenches of two contacts.
    """

    value: float
    status: str
    facets: int
    points: int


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
        return points  # not full-dimensional yet: keep everything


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
    # The hull is taken where the wrenches are well scaled (``conditioning``): facets map
    # to facets, {n·x = o} to {(M n)·x' = o}, so the offsets come back exactly.
    frame = WrenchFrame.for_contacts(contacts, center, torque_scale)
    if method not in ("auto", "facet_pairs", "qhull"):
        raise ValueError(f"method must be 'auto', 'facet_pairs' or 'qhull', got {method!r}")
    if len(contacts) == 2 and method != "qhull":  # the facets in closed form, no 6-D hull
        pair = two_contact_polyhedral(contacts, frame, cone_directions(4, int(edges)), norm)
        if pair is not None:
            status = "optimal" if pair.closed else "not_force_closure"
            return PolyhedralResult(pair.value, status, pair.candidates, 2 * int(edges))
    sets = linearized_wrenches(contacts, frame.center, frame.torque_scale, int(edges))
    if norm == "L1":
        points = np.concatenate([np.zeros((1, 6))] + sets)
    else:
        points = np.zeros((1, 6))
        for wrenches in sets:
            summands = np.concatenate([np.zeros((1, 6)), wrenches])
            if len(points) * len(summands) > _MAX_MINKOWSKI_POINTS:
                raise ValueError(
                    f"edges={edges} makes the Minkowski sum too large "
                    f"({len(points) * len(summands)} points); use fewer edges or norm='L1'")
            points = _hull_vertices((points[:, None, :] + summands[None]).reshape(-1, 6))
    try:
        hull = ConvexHull(points)
    except QhullError:
        return PolyhedralResult(0.0, "not_force_closure", 0, len(points))
    offsets = -hull.equations[:, 6]
    if offsets.min() <= 1e-12 * np.abs(points).max():
        return PolyhedralResult(0.0, "not_force_closure", len(offsets), len(points))
    if not frame.identity:
        offsets = offsets / frame.lengths(hull.equations[:, :6])
    return PolyhedralResult(float(offsets.min()), "optimal", len(offsets), len(points))
