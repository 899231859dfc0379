"""Postures lifted clear of the support plane, when the contact can stay on the pads.

A posture centres the pads on the contact, so on an object resting on a table the pads of
a side or top grasp reach below the table top whenever the object is lower than the pad:
a 30 mm rod lying on the table, a box 20 mm high. A real hand grasps such an object with
the contact off the pad's centre. So before the pads are placed, a posture whose gripper
bodies would pass below the support plane is moved, in the plane of the pads (along the
approach and across directions: the contact stays where it is along the closing
direction), just far enough up for every body to clear the plane by ``clearance``, as
long as the contact stays within the middle :data:`KEEP_ON_PAD` of the pad. Postures that
cannot be lifted so (the pads above and below the object) are left as they are, and the
collision test rejects them (part ``"support"``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..gripper import Gripper, gripper_boxes
from ..postures import Posture
from .collide import BOX_CORNERS

__all__ = ["KEEP_ON_PAD", "lift_postures"]

KEEP_ON_PAD = 0.8
"""The contact may move off the pad's centre by at most this fraction of its half-sides."""


def _lowest(posture: Posture, gripper: Gripper, support: np.ndarray) -> float:
    """Height above the support of the posture's lowest gripper corner (pads touching the
    quadric), m."""
    boxes = gripper_boxes(gripper, posture.position, posture.approach, posture.closing,
                          [posture.half_width, -posture.half_width])
    normal, offset = support[:3], float(support[3])
    return min(float(np.min(((BOX_CORNERS * extents) @ transform[:3, :3].T
                              + transform[:3, 3]) @ normal + offset))
               for _, extents, transform in boxes)


def _lifted(posture: Posture, gripper: Gripper, support: np.ndarray,
            clearance: float) -> Posture:
    deficit = clearance - _lowest(posture, gripper, support)
    if deficit <= 0:
        return posture
    up = np.asarray(support[:3], dtype=float)
    in_plane = up - (up @ posture.closing) * posture.closing
    rise = float(np.linalg.norm(in_plane))
    if rise < 1e-6:
        return posture  # the pads are above and below: no sliding helps
    shift = (deficit / rise) * (in_plane / rise)
    along, across = shift @ posture.approach, shift @ posture.across
    if (abs(along) > KEEP_ON_PAD * 0.5 * gripper.pad_height
            or abs(across) > KEEP_ON_PAD * 0.5 * gripper.pad_width):
        return posture
    return dataclasses.replace(posture, position=posture.position + shift)


def lift_postures(postures: Sequence[Posture], gripper: Gripper,
                  support: np.ndarray | None, clearance: float) -> list:
    """Every posture, lifted clear of the support where it can be (see the module
    docstring); unchanged without a support."""
    if support is None:
        return list(postures)
    return [_lifted(p, gripper, support, clearance) for p in postures]
