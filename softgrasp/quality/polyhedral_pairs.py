"""The polyhedral Ferrari–Canny epsilon of two soft contacts, without a 6-D hull.

With each soft cone linearized by the same unit directions ``V`` (``cone_directions``),
contact ``i``'s unit-normal-force wrenches are ``P_i = c_i + B_i V``: points of a 3-D
affine subspace of the wrench space. The facets of ``conv(P_1 ∪ P_2)`` (L1) and of
``conv(0, P_1) + conv(0, P_2)`` (L∞) are then joins of faces of the two 3-D hulls
``conv(V)``, enumerated in closed form by :class:`softgrasp.quality.two_finger.FaceNormals`
(the certificate of :func:`softgrasp.quality.wrench_ball` for two contacts uses the same
enumeration on its own support points). Every facet normal is among the candidates and
every candidate's offset is a support value of the polytope, so the smallest offset is
the polytope's inradius: the value qhull's smallest facet offset gives, at a fraction of
the cost (two 3-D hulls of ``edges`` points instead of one 6-D hull of ``2·edges + 1``).

:func:`two_contact_polyhedral` returns None wherever the enumeration does not apply or
its self-check fails (hard or frictionless contacts, a degenerate pair, a 3-D qhull
error), and :func:`softgrasp.quality.ferrari_canny` then builds the 6-D hull as before.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import QhullError

from .conditioning import WrenchFrame
from .contact import Contact, unit_wrench_sets
from .two_finger import SphereHull, TwoContactGeometry

__all__ = ["PairPolytope", "two_contact_polyhedral"]


@dataclass(frozen=True)
class PairPolytope:
    """The inradius of the linearized two-contact polytope (see the module docstring).

    ``value`` is the requested frame's smallest facet offset (0 when the origin is not
    interior: ``closed`` False); ``candidates`` the number of facet normals enumerated."""

    value: float
    closed: bool
    candidates: int


def two_contact_polyhedral(contacts: Sequence[Contact], frame: WrenchFrame,
                           directions: np.ndarray, norm: str) -> PairPolytope | None:
    """The polyhedral epsilon of two soft contacts linearized by ``directions``.

    Parameters
    ----------
    contacts : two soft Contact (``en > 0``, ``mu > 0``)
    frame : WrenchFrame
        The frame the wrenches are taken in (``WrenchFrame.for_contacts``); offsets are
        returned in the requested frame, as ferrari_canny's qhull path does.
    directions : ndarray, shape (m, 3)
        Unit vectors ``v`` of the linearized ``(t1, t2, tau/en)`` ball, full-dimensional.
    norm : {"L1", "Linf"}

    Returns
    -------
    PairPolytope, or None where the closed form does not apply.
    """
    if len(contacts) != 2 or any(c.cone_dimension != 4 for c in contacts):
        return None
    c, B = unit_wrench_sets(contacts, frame.center, frame.torque_scale)
    geometry = TwoContactGeometry.build(c, B, norm, frame)
    if geometry is None:
        return None
    try:
        hull = SphereHull(directions)
    except QhullError:
        return None
    points = np.concatenate([c[i] + directions @ B[i].T for i in range(2)])
    floor = max(1e-12 * float(np.abs(points).max()), geometry.rounding)
    closure = geometry.candidates(hull, hull, "L1")
    if not float(closure.euclidean.min()) > floor:
        return PairPolytope(0.0, False, len(closure.offsets))
    found = closure if norm == "L1" else geometry.candidates(hull, hull, norm)
    weakest = int(np.argmin(found.offsets))
    y, t, _, _ = found.select(np.array([weakest]))
    # The closed form's offset must equal the vertices' support in its direction.
    if not geometry.agrees(geometry.direction(y, t), directions, directions, norm,
                           float(found.offsets[weakest])):
        return None
    return PairPolytope(float(found.offsets[weakest]), True, len(found.offsets))
