"""Postures across two flat faces: a box's opposite sides, a prism's parallel facets.

Boxes, cartons and prisms have no ellipsoid or cylinder to grasp, but a parallel gripper
takes them by two faces that face away from each other. Two planar regions make a **plane
pair** when

* their outward normals are antiparallel within :data:`ANTIPARALLEL_DEG` degrees,
* the object lies between them (each face is on the outer side of the other),
* they are at most the gripper's opening apart, and
* their outlines overlap when projected along the closing direction by at least
  :data:`MIN_OVERLAP` of the pad's area.

The closing direction is ``c = (n_i - n_j) / |n_i - n_j|`` (finger 1 on face ``i``, the one
with the lower region id). In the spirit of Sec. V's 24, each pair gets up to 12 postures:
the hand approaches along the four in-plane axes ``±e_1, ±e_2`` of the overlap (its
principal axes, longest first), with the pads centred on the overlap or, on a face longer
than the pad along the approach, a pad height in from the edge where the hand comes in
(so the fingers need not reach across the whole face); and across the approach at the
overlap's middle and, when the overlap is wider than the pad, a quarter of its width to
either side. Each pair is generated once (finger 1 on the lower id: the pad-swapped twin is
the same grasp).

Lengths in metres.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..shapes import PLANE_TYPE
from .quadrics import Posture

__all__ = ["ANTIPARALLEL_DEG", "MIN_OVERLAP", "PLANE_PAIR", "PlaneFace", "clip_convex",
           "plane_faces", "plane_pair_postures", "polygon_area_centroid"]

PLANE_PAIR = "plane_pair"
ANTIPARALLEL_DEG = 10.0
MIN_OVERLAP = 0.25
"""Least overlap of two faces, as a fraction of the pad's area."""
EDGE_MARGIN = 0.1
"""How far (as a fraction of the pad height) a pad placed near an edge stays inside it."""


@dataclass(frozen=True)
class PlaneFace:
    """A planar region as the plane-pair postures see it (metres).

    Attributes
    ----------
    segment_id : int
    normal : (3,) ndarray
        Outward unit normal (the mean of the region's element normals).
    center : (3,) ndarray
        Centroid of the region's points.
    points : (n, 3) ndarray
        The region's points (its vertices).
    """

    segment_id: int
    normal: np.ndarray
    center: np.ndarray
    points: np.ndarray


def plane_faces(segments: Iterable[Any], points_of: Callable[[Any], np.ndarray],
                normal_of: Callable[[Any], np.ndarray]) -> list:
    """The planar regions among ``segments`` as :class:`PlaneFace` s.

    ``points_of(segment)`` gives a region's points and ``normal_of(segment)`` its mean
    outward element normal (the surface knows both; the segment's own axes give the
    plane's normal only up to sign).
    """
    out = []
    for s in segments:
        if s.type != PLANE_TYPE:
            continue
        normal = np.asarray(normal_of(s), dtype=float)
        length = float(np.linalg.norm(normal))
        if not length > 0:
            continue
        plane_normal = np.asarray(s.axes[0], dtype=float)
        outward = plane_normal if plane_normal @ normal >= 0 else -plane_normal
        points = np.asarray(points_of(s), dtype=float)
        out.append(PlaneFace(int(s.id), outward, points.mean(axis=0), points))
    return out


def _plane_basis(c: np.ndarray) -> np.ndarray:
    """(2, 3): two unit vectors completing ``c`` to a right-handed frame."""
    helper = np.eye(3)[int(np.argmin(np.abs(c)))]
    b1 = np.cross(c, helper)
    b1 /= np.linalg.norm(b1)
    return np.stack([b1, np.cross(c, b1)])


def _hull_2d(points: np.ndarray) -> np.ndarray | None:
    """Counter-clockwise convex hull (k, 2) of 2-D points, or None if they span no area."""
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    return points[hull.vertices]


def clip_convex(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """The intersection of two convex counter-clockwise polygons (Sutherland-Hodgman).

    A vertex within a billionth of the polygons' size of a clipping edge counts as on it
    (inside), so that two copies of one outline, as two opposite faces of a box project,
    clip to that outline however rounding falls.
    """
    out = np.asarray(subject, dtype=float)
    size = float(np.ptp(np.vstack([out, clip]), axis=0).max()) if len(out) else 0.0
    for k in range(len(clip)):
        if len(out) == 0:
            break
        a, b = clip[k], clip[(k + 1) % len(clip)]
        edge = (b - a) / max(float(np.linalg.norm(b - a)), 1e-300)
        side = edge[0] * (out[:, 1] - a[1]) - edge[1] * (out[:, 0] - a[0])  # > 0: inside
        side = np.where(side > -1e-9 * size, np.maximum(side, 0.0), side)
        kept = []
        for m in range(len(out)):
            p, q = out[m], out[(m + 1) % len(out)]
            sp, sq = side[m], side[(m + 1) % len(out)]
            if sp >= 0:
                kept.append(p)
            if (sp >= 0) != (sq >= 0):
                kept.append(p + (q - p) * (sp / (sp - sq)))
        out = np.array(kept).reshape(-1, 2)
    return out


def polygon_area_centroid(polygon: np.ndarray) -> tuple[float, np.ndarray]:
    """Area and centroid of a simple polygon (k, 2), counter-clockwise."""
    if len(polygon) < 3:
        return 0.0, np.asarray(polygon, dtype=float).mean(axis=0) if len(polygon) else \
            np.zeros(2)
    x, y = polygon[:, 0], polygon[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * float(cross.sum())
    if abs(area) < 1e-300:
        return 0.0, polygon.mean(axis=0)
    cx = float(((x + xn) * cross).sum()) / (6.0 * area)
    cy = float(((y + yn) * cross).sum()) / (6.0 * area)
    return abs(area), np.array([cx, cy])


def _principal_axes(polygon: np.ndarray, centroid: np.ndarray) -> np.ndarray:
    """(2, 2) rows: the polygon's principal directions (of its area's second moments),
    longest first. A polygon without a longer direction (a square, a regular hexagon)
    takes its longest edge's: the same four directions however it is turned."""
    p = polygon - centroid
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    xx = float(np.sum(cross * (p[:, 0] ** 2 + p[:, 0] * q[:, 0] + q[:, 0] ** 2)))
    yy = float(np.sum(cross * (p[:, 1] ** 2 + p[:, 1] * q[:, 1] + q[:, 1] ** 2)))
    xy = float(np.sum(cross * (2 * p[:, 0] * p[:, 1] + p[:, 0] * q[:, 1] + q[:, 0] * p[:, 1]
                               + 2 * q[:, 0] * q[:, 1]))) / 2
    values, vectors = np.linalg.eigh(np.array([[xx, xy], [xy, yy]]))
    if values[1] <= 1.02 * values[0]:
        edges = q - p
        first = edges[int(np.argmax(np.linalg.norm(edges, axis=1)))]
        first = first / np.linalg.norm(first)
        return np.array([first, [-first[1], first[0]]])
    return vectors.T[::-1]


@dataclass(frozen=True)
class _Pair:
    first: PlaneFace
    second: PlaneFace
    closing: np.ndarray
    basis: np.ndarray
    overlap: np.ndarray
    half_width: float
    middle: float


def _pair(a: PlaneFace, b: PlaneFace, max_opening: float, pad_area: float) -> _Pair | None:
    if a.normal @ b.normal > -math.cos(math.radians(ANTIPARALLEL_DEG)):
        return None
    closing = a.normal - b.normal
    closing /= np.linalg.norm(closing)
    separation = float((a.center - b.center) @ closing)
    if not 0 < separation <= max_opening:
        return None
    basis = _plane_basis(closing)
    hull_a, hull_b = _hull_2d(a.points @ basis.T), _hull_2d(b.points @ basis.T)
    if hull_a is None or hull_b is None:
        return None
    overlap = clip_convex(hull_a, hull_b)
    area, _ = polygon_area_centroid(overlap)
    if area < MIN_OVERLAP * pad_area:
        return None
    middle = 0.5 * float((a.center + b.center) @ closing)
    return _Pair(a, b, closing, basis, overlap, 0.5 * separation, middle)


def _pair_postures(pair: _Pair, pad_width: float, pad_height: float) -> list:
    _, centroid = polygon_area_centroid(pair.overlap)
    out = []
    axes_2d = _principal_axes(pair.overlap, centroid)
    directions = [axes_2d[0], -axes_2d[0], axes_2d[1], -axes_2d[1]]
    for index, direction in enumerate(directions):
        approach = direction @ pair.basis
        across_2d = np.array([-direction[1], direction[0]])
        along = pair.overlap @ direction
        # A pad height in from the entry edge, with a margin: flush with the edge, any
        # rounding would put part of the pad off the face.
        start = min(float(centroid @ direction),
                    float(along.min()) + (0.5 + EDGE_MARGIN) * pad_height)
        width = float(np.ptp(pair.overlap @ across_2d))
        offsets = (0.0, 0.25 * width, -0.25 * width) if width > pad_width else (0.0,)
        for offset in offsets:
            point = (centroid + (start - centroid @ direction) * direction
                     + offset * across_2d)
            position = point @ pair.basis + pair.middle * pair.closing
            # The posture's across axis is approach x closing; keep the offset's sign in it.
            across = np.cross(approach, pair.closing)
            height = float(offset * (across_2d @ pair.basis) @ across)
            out.append(Posture(segment_id=pair.first.segment_id, surface=PLANE_PAIR,
                               position=position, approach=approach,
                               closing=pair.closing.copy(), approach_axis=index,
                               closing_axis=-1, height=height,
                               half_width=pair.half_width, curvatures=np.zeros(2),
                               partner_id=pair.second.segment_id))
    return out


def plane_pair_postures(faces: list, max_opening: float, pad_width: float,
                        pad_height: float) -> list:
    """The postures of every plane pair among ``faces`` (see the module docstring).

    Parameters
    ----------
    faces : list of PlaneFace
    max_opening, pad_width, pad_height : float
        The gripper's, m.

    Returns
    -------
    list of Posture
        Surface ``"plane_pair"``, ``segment_id`` the first face's region and
        ``partner_id`` the second's, in the order of the faces.
    """
    out = []
    faces = sorted(faces, key=lambda f: f.segment_id)
    for i, a in enumerate(faces):
        for b in faces[i + 1:]:
            pair = _pair(a, b, max_opening, pad_width * pad_height)
            if pair is not None:
                out.extend(_pair_postures(pair, pad_width, pad_height))
    return out
