"""Gripper-versus-object collisions on the real surface: the rule that tells a pad's press
from a collision.

What counts as a collision (paper Sec. V: "a collision between a finger and the surface
which is not the target quadric surface"): the pads are *meant* to press into the target
region, so the test cannot simply ask whether the gripper overlaps the mesh. Excluding the
whole target region would be wrong the other way: a finger passing through the far side
of a large region that wraps round the object would go unnoticed. The rule here is

1. each pad, in its pressed pose, is a box of the pad's footprint and thickness; the
   **pressed patch** is the set of target-region faces that this box overlaps (the faces
   the pad legitimately pushes into);
2. a gripper body (pad, finger, palm) collides when it overlaps any face outside the two
   pressed patches;
3. for the pads only, a face of another region counts when it reaches more than
   ``seam_tolerance`` past the pressed pad face (the box tested starts that far behind
   the face) **and** lies farther than ``seam_tolerance`` from the target's quadric
   (first-order distance ``|f| / |grad f|`` at each of its vertices). A surface that
   merely grazes the pad does not count, and neither does one that continues the target
   surface: a neighbouring region meeting it tangentially at a seam (a bottle's shoulder
   above its cylinder), or a piece of the same smooth surface that the segmentation put
   in another region (common on scanned meshes). A surface that the pad really presses
   into elsewhere (anything the pad touches first it presses by the full press depth)
   does count.

The queries run on the surface's collider (:mod:`softgrasp.surface.colliders`): exact
box-versus-triangle overlaps for a mesh, points inside boxes for a cloud; everything said
of faces here holds of points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..contact.gap import quadric_matrices, validate_coefficients
from ..surface import Collider

__all__ = ["CollisionReport", "check_gripper", "quadric_distance"]


@dataclass(frozen=True)
class CollisionReport:
    """Outcome of :func:`check_gripper`.

    Attributes
    ----------
    collided : bool
    parts : tuple of str
        Names of the colliding bodies (``"pad1"``, ``"finger2"``, ``"palm"``, ...).
    elements : (n,) int ndarray
        Elements (outside the pressed patches) that some body overlaps; for fingers and
        the palm the search stops once a collision is proven, so this may be a subset.
    pressed : tuple of two (n_i,) int ndarrays
        The pressed patch of each pad (target elements the pad box overlaps).
    """

    collided: bool
    parts: tuple
    elements: np.ndarray
    pressed: tuple


def quadric_distance(coefficients: Any, points: ArrayLike) -> np.ndarray:
    """First-order distance ``|f(p)| / |grad f(p)|`` of points (n, 3) to a quadric, m."""
    quadratic, linear, constant = quadric_matrices(validate_coefficients(coefficients))
    p = np.asarray(points, dtype=float)
    value = np.einsum("ni,ij,nj->n", p, quadratic, p) + p @ linear + constant
    gradient = 2.0 * p @ quadratic + linear
    norm = np.linalg.norm(gradient, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(norm > 0, np.abs(value) / norm, np.inf)


def check_gripper(collider: Collider, boxes: Sequence[tuple[str, np.ndarray, np.ndarray]],
                  target: int, seam_tolerance: float,
                  coefficients: Any = None) -> CollisionReport:
    """Test the gripper's bodies against the surface minus the pads' pressed patches.

    Parameters
    ----------
    collider : Collider
        The surface's elements, each labelled with its region.
    boxes : list of (name, extents, transform)
        From :func:`softgrasp.gripper.gripper_boxes`: pads first (``"pad1"``, ``"pad2"``,
        whose first box axis is the closing direction and which pad faces on the inner
        side), then the other bodies.
    target : int
        Label of the target region.
    seam_tolerance : float
        How far (m) another region may reach into a pad, or lie from the target quadric,
        without counting (see the module docstring); 0 counts every overlap.
    coefficients : (10,) array_like or object with ``coefficients``, optional
        The target's quadric (metres): elements of other regions that lie within
        ``seam_tolerance`` of it count as the target for the pads.

    Returns
    -------
    CollisionReport
    """
    is_target = np.asarray(collider.labels) == target
    pressed, hits = [], {}
    for name, extents, transform in boxes:
        if name.startswith("pad"):
            touched, other = _pad_overlap(collider, name, extents, transform, is_target,
                                          seam_tolerance, coefficients)
            pressed.append(touched)
            hits[name] = other
    allowed = np.zeros(collider.n_elements, dtype=bool)
    for elements in pressed:
        allowed[elements] = True
    n_allowed = int(allowed.sum())
    for name, extents, transform in boxes:
        if name.startswith("pad"):
            continue
        # More overlapping elements than allowed ones prove a collision: no need for all.
        elements = collider.elements_in_box(extents, transform, limit=n_allowed + 1)
        hits[name] = elements[~allowed[elements]]
    parts = tuple(name for name, _, _ in boxes if len(hits[name]))
    overlapping = np.unique(np.concatenate([hits[name] for name, _, _ in boxes]))
    return CollisionReport(bool(parts), parts, overlapping, tuple(pressed))


def _pad_overlap(collider, name, extents, transform, is_target, seam_tolerance,
                 coefficients):
    """A pad's pressed patch (target elements its box overlaps) and the other elements
    that reach past the seam tolerance into it, away from the target's quadric."""
    elements = collider.elements_in_box(extents, transform)
    touched = elements[is_target[elements]]
    if seam_tolerance > 0:
        extents, transform = _recessed(name, extents, transform, seam_tolerance)
    if extents is None:
        return touched, np.zeros(0, dtype=np.int64)
    inner = collider.elements_in_box(extents, transform)
    other = inner[~is_target[inner]]
    if len(other) and coefficients is not None and seam_tolerance > 0:
        corners = collider.corners(other)
        distance = quadric_distance(coefficients, corners.reshape(-1, 3)).reshape(
            corners.shape[:2])
        other = other[distance.max(axis=1) > seam_tolerance]
    return touched, other


def _recessed(name, extents, transform, tolerance):
    """The pad box with its pressing face moved ``tolerance`` back into the pad."""
    extents = np.asarray(extents, dtype=float).copy()
    thickness = extents[0]
    if tolerance >= thickness:
        return None, None
    transform = np.asarray(transform, dtype=float).copy()
    # Pad 1's face is its -closing side (it pushes along -closing); pad 2's the +closing side.
    inward = -1.0 if name == "pad1" else 1.0
    transform[:3, 3] -= inward * 0.5 * tolerance * transform[:3, 0]
    extents[0] = thickness - tolerance
    return extents, transform
