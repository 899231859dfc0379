"""Gripper-versus-object collisions, judged on the real surface by geometry alone.

A candidate collides when a gripper body meets the object anywhere the pads' own press
does not explain (paper Sec. V: "a collision between a finger and the surface which is
not the target quadric surface"), whichever regions the pads land on:

1. each pad, in its pressed pose, is a box of the pad's footprint and thickness. The pad
   was slid onto the surface and pressed ``press_depth`` further, so the surface under it
   reaches at most ``press_depth`` behind the pad face. A pad collides when the surface
   reaches further, past ``press_depth + tolerance`` (the part of its box from there to
   its back is tested): something the press cannot explain sticks into it;
2. the fingers and the palm are rigid and lie behind the pads: any surface they overlap
   is a collision;
3. with a support plane (a table), a body any of whose corners lies below it collides
   (part ``"support"``).

Region labels decide where postures are generated, never what counts as a collision: a
pad that straddles the seam between two fitted regions, or lands on a neighbouring
region, presses the real surface it meets and is evaluated there.

The queries run on the surface's collider (:mod:`softgrasp.surface.colliders`): exact
box-versus-triangle overlaps for a mesh, points inside boxes for a cloud.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..surface import Collider

__all__ = ["BOX_CORNERS", "CollisionReport", "below_support", "check_gripper"]

_FOUND_LIMIT = 64
BOX_CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5)
                        for z in (-0.5, 0.5)])


@dataclass(frozen=True)
class CollisionReport:
    """Outcome of :func:`check_gripper`.

    Attributes
    ----------
    collided : bool
    parts : tuple of str
        Names of the colliding bodies (``"pad1"``, ``"finger2"``, ``"palm"``, ...), and
        ``"support"`` when a body passes below the support plane.
    elements : (n,) int ndarray
        Surface elements some body overlaps (the search stops after a few per body once a
        collision is proven, so this may be a subset).
    """

    collided: bool
    parts: tuple
    elements: np.ndarray


def below_support(boxes: Sequence[tuple[str, np.ndarray, np.ndarray]],
                  support: np.ndarray | None, tolerance: float = 0.0) -> bool:
    """Whether any corner of the boxes lies more than ``tolerance`` below the plane
    ``support = (n, d)`` (``n·x + d >= 0`` is the free side, ``n`` a unit vector)."""
    if support is None:
        return False
    normal, offset = np.asarray(support[:3], dtype=float), float(support[3])
    for _, extents, transform in boxes:
        corners = (BOX_CORNERS * extents) @ transform[:3, :3].T + transform[:3, 3]
        if np.min(corners @ normal + offset) < -tolerance:
            return True
    return False


def check_gripper(collider: Collider, boxes: Sequence[tuple[str, np.ndarray, np.ndarray]],
                  press_depth: float, tolerance: float,
                  support: np.ndarray | None = None) -> CollisionReport:
    """Test the gripper's bodies against the surface (see the module docstring).

    Parameters
    ----------
    collider : Collider
        The surface's elements.
    boxes : list of (name, extents, transform)
        From :func:`softgrasp.gripper.gripper_boxes`: pads first (``"pad1"``, ``"pad2"``,
        whose first box axis is the closing direction and which pad faces on the inner
        side), then the other bodies.
    press_depth : float
        How far the pads were pressed past touching, m.
    tolerance : float
        How much further (m) the surface may reach into a pad before it collides.
    support : (4,) array, optional
        The support plane ``(nx, ny, nz, d)``; None for none.

    Returns
    -------
    CollisionReport
    """
    hits = {}
    for name, extents, transform in boxes:
        if name.startswith("pad"):
            extents, transform = _recessed(name, extents, transform, press_depth + tolerance)
        hits[name] = (np.zeros(0, dtype=np.int64) if extents is None else
                      collider.elements_in_box(extents, transform, limit=_FOUND_LIMIT))
    parts = tuple(name for name, _, _ in boxes if len(hits[name]))
    if below_support(boxes, support):
        parts += ("support",)
    overlapping = np.unique(np.concatenate([hits[name] for name, _, _ in boxes]))
    return CollisionReport(bool(parts), parts, overlapping)


def _recessed(name: str, extents: np.ndarray, transform: np.ndarray, reach: float):
    """The part of a pad's box more than ``reach`` behind its pressing face (None when the
    pad is thinner than that)."""
    extents = np.asarray(extents, dtype=float).copy()
    thickness = extents[0]
    if reach >= thickness:
        return None, None
    transform = np.asarray(transform, dtype=float).copy()
    # Pad 1's face is its -closing side (it pushes along -closing); pad 2's the +closing side.
    inward = -1.0 if name == "pad1" else 1.0
    transform[:3, 3] -= inward * 0.5 * reach * transform[:3, 0]
    extents[0] = thickness - reach
    return extents, transform
