"""Grasp posture candidates on ellipsoid and elliptic-cylinder regions (paper Sec. V).

Pipeline stage: after segmentation (which gives each region's centre, principal axes and
semi-axes), before the planner's collision test and evaluation. Lengths in metres.

* **Ellipsoid** (Sec. V-A): the approach direction is one of the 6 directions ``±r_i``
  of the principal axes; the closing direction is one of the 4 directions reached by
  rotating the first remaining axis by 0, 90, 180 and 270 degrees about the approach
  (``c_{m+1} = approach x c_m``). 6 x 4 = 24 candidates, centred on the ellipsoid's centre.
* **Elliptic cylinder** (Sec. V-B): the approach direction is one of ``±r_1, ±r_2`` (the
  cross-section axes), the closing direction the other cross-section axis, turned by 0 and
  180 degrees; the grasp centre is the middle of the region along the generatrix and
  ``±l/4`` from it, with ``l`` the length between the end faces (``Segment.extent[2]``).
  4 x 2 x 3 = 24 candidates.

Turning the closing direction by 180 degrees swaps the two identical fingers and nothing
else: the paper's 24 are 12 physical grasps, each twice. By default each is generated once
(the closings at 0 and 90 degrees, the cylinder's closing along ``+`` the other axis: 12 per
region); ``pad_swaps=True`` gives the paper's 24.

Order: candidates come in that nesting (approach outermost; for cylinders heights
innermost: middle, +l/4, -l/4), regions in the order given.

Finger 1 is on the ``+closing`` side and pushes along ``-closing`` (see
:mod:`softgrasp.gripper`). Each posture carries what the quadric says about the contact:
the half-width of the quadric along the closing direction (so the opening on the quadric
is twice it) and the principal curvatures at the contact along the pad's two sides, from
which the planner decides ``"too_sharp"`` and the closed-form patch.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._vectors import cross3
from ..shapes import ELLIPSOID, ELLIPTIC_CYLINDER, GRASPABLE_TYPES

if TYPE_CHECKING:
    from ..segmentation import Segment

__all__ = ["ANTIPODAL", "GRASPABLE_TYPES", "Posture", "postures_for_segment",
           "generate_postures"]
CYLINDER_HEIGHTS = (0.0, 0.25, -0.25)  # fractions of l: middle, upper, lower (Sec. V-B)
ANTIPODAL = "antipodal"
"""``Posture.surface`` of a posture on a sampled antipodal point pair (no region,
``segment_id = -1``; :mod:`softgrasp.planner.antipodal`)."""


def _line(direction: np.ndarray) -> np.ndarray:
    """A direction up to sign: turned so that its largest-magnitude component is positive
    (``v`` and ``-v`` give the same array, bit for bit)."""
    return -direction if direction[int(np.argmax(np.abs(direction)))] < 0 else direction


@dataclass(frozen=True)
class Posture:
    """One grasp posture on a quadric region, in metres.

    Attributes
    ----------
    segment_id : int
    surface : str
        ``"ellipsoid"``, ``"elliptic_cylinder"``, ``"plane_pair"`` or ``"antipodal"``
        (:data:`ANTIPODAL`: on no region, ``segment_id`` -1).
    position : (3,) ndarray
        Grasp centre on the quadric's axis (or centre), m; the pads start on the quadric
        at ``position ± half_width · closing``.
    approach, closing : (3,) ndarray
        Orthogonal unit vectors; ``across = approach x closing`` completes the frame.
    approach_axis, closing_axis : int
        Indices into the region's ``axes`` (0..2); for a plane pair, the approach's index
        among the overlap's four in-plane directions, and -1; -1 and -1 for an antipodal
        pair.
    height : float
        Offset of ``position`` along the generatrix from the region's middle, m (0 for
        ellipsoids).
    half_width : float
        Semi-axis of the quadric along ``closing``, m.
    curvatures : (2,) ndarray
        Principal curvatures (1/m) of the quadric at the contact (the tip of the closing
        axis) along ``across`` (the pad width) and ``approach`` (the pad height); 0 along
        a cylinder's generatrix and on planes.
    partner_id : int or None
        A plane pair's second plane (finger 2's face); None on quadric regions.
    """

    segment_id: int
    surface: str
    position: np.ndarray
    approach: np.ndarray
    closing: np.ndarray
    approach_axis: int
    closing_axis: int
    height: float
    half_width: float
    curvatures: np.ndarray
    partner_id: int | None = None

    @property
    def across(self) -> np.ndarray:
        return cross3(self.approach, self.closing)

    @property
    def opening(self) -> float:
        """Distance between the pad faces when they touch the quadric, m."""
        return 2.0 * self.half_width

    @property
    def geometry_key(self) -> tuple:
        """Postures with equal keys put the two pads on the same patches.

        On a quadric, flipping the approach sign or turning the closing direction by 180
        degrees moves no pad (the fingers swap), so only the palm and finger bodies
        differ. A plane pair's pads sit where each approach direction reaches in, so its
        postures share nothing. An antipodal pair's postures have no axes: theirs put
        the pads on the same patches only when the pads' width line (``across``) is the
        same, the approach sign flipped; turned about the closing line the rectangular
        pads press other patches, so those lines are part of the key.
        """
        # The position too: a posture lifted off the table has its own pads.
        key = (self.segment_id, self.partner_id, self.approach_axis, self.closing_axis,
               round(self.height, 12), *np.round(self.position, 9))
        if self.surface == ANTIPODAL:
            key += (*np.round(_line(self.across), 9), *np.round(_line(self.closing), 9))
        return key


def _tip_curvature(semi: np.ndarray, tip: int, along: int, surface: str) -> float:
    """Normal curvature at the tip of axis ``tip`` along axis ``along``: s_tip / s_along²."""
    if surface == ELLIPTIC_CYLINDER and along == 2:
        return 0.0
    return float(semi[tip] / semi[along] ** 2)


def postures_for_segment(segment: Segment, pad_swaps: bool = False) -> list:
    """The candidate postures of one ellipsoid or elliptic-cylinder region: 12 distinct
    grasps, or the paper's 24 with ``pad_swaps`` (each also with the fingers swapped).

    Parameters
    ----------
    segment : softgrasp.segmentation.Segment
        Uses ``id``, ``type``, ``center``, ``axes``, ``semi_axes``, ``extent``.
    pad_swaps : bool
        Also generate each grasp with the closing direction reversed.

    Returns
    -------
    list of Posture
        Empty for other region types.
    """
    surface = segment.type
    if surface not in GRASPABLE_TYPES:
        return []
    axes = np.asarray(segment.axes, dtype=float)
    semi = np.asarray(segment.semi_axes, dtype=float)
    center = np.asarray(segment.center, dtype=float)
    out = []
    approach_axes: tuple[int, ...]
    heights: tuple[float, ...]
    if surface == ELLIPSOID:
        approach_axes, heights = (0, 1, 2), (0.0,)
    else:
        approach_axes = (0, 1)
        length = float(segment.extent[2])
        heights = tuple(f * length for f in CYLINDER_HEIGHTS)
    for i in approach_axes:
        for approach_sign in (1.0, -1.0):
            approach = approach_sign * axes[i]
            if surface == ELLIPSOID:
                first = min(m for m in range(3) if m != i)
                closings, c = [], axes[first]
                for _ in range(4 if pad_swaps else 2):
                    closings.append(c)
                    c = np.cross(approach, c)
            else:
                other = 1 - i
                closings = [axes[other], -axes[other]] if pad_swaps else [axes[other]]
            for closing in closings:
                j = int(np.argmax(np.abs(axes @ closing)))
                across = np.cross(approach, closing)
                k = int(np.argmax(np.abs(axes @ across)))
                curvatures = np.array([_tip_curvature(semi, j, k, surface),
                                       _tip_curvature(semi, j, i, surface)])
                for h in heights:
                    out.append(Posture(
                        segment_id=int(segment.id),
                        surface=surface,
                        position=center + h * axes[2] if surface == ELLIPTIC_CYLINDER
                        else center.copy(),
                        approach=approach.copy(),
                        closing=np.asarray(closing, dtype=float).copy(),
                        approach_axis=i,
                        closing_axis=j,
                        height=float(h),
                        half_width=float(semi[j]),
                        curvatures=curvatures,
                    ))
    return out


def generate_postures(segments: Iterable[Segment], pad_swaps: bool = False) -> list:
    """Candidate postures of every ellipsoid and elliptic cylinder in ``segments``."""
    out = []
    for segment in segments:
        out.extend(postures_for_segment(segment, pad_swaps))
    return out
