"""The bottles: surfaces of revolution whose profile pieces are each one exact quadric."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import trimesh

from ._quadrics import (
    DEFAULT_FACES,
    _check_faces,
    _ellipsoid_record,
    _finish,
    _horizontal_plane_record,
    _hyperboloid_record,
    _vertical_cylinder_record,
)


class _Profile:
    """A chain of profile pieces from the axis at the bottom to the axis at the top.

    The profile runs counter-clockwise in the (r, z) half-plane (outward along the base,
    up the side, inward across the top), so the revolved surface's normals point out.
    Each piece is a curve ``t -> (r, z)`` for ``t`` in [t0, t1] lying exactly on one
    quadric of revolution; consecutive pieces share their joining point exactly.
    """

    def __init__(self, start):
        self.points_fn: list[Callable] = []
        self.ranges: list[tuple[float, float]] = []
        self.records: list[dict] = []
        self.end = np.asarray(start, dtype=np.float64)

    def _add(self, fn, t0, t1, record):
        self.points_fn.append(fn)
        self.ranges.append((t0, t1))
        self.records.append(record)
        self.end = fn(np.array([t1]))[0]

    def line_to(self, name, r, z):
        """A horizontal (plane) or vertical (cylinder) straight piece."""
        p0, p1 = self.end.copy(), np.array([r, z], dtype=np.float64)
        # An arc computed to end at radius r (or height z) does so only to rounding; snap
        # the line onto the arc's end so it is exactly vertical (horizontal).
        for coordinate in (0, 1):
            if abs(p1[coordinate] - p0[coordinate]) <= 1e-9 * max(1.0, abs(p0[coordinate])):
                p1[coordinate] = p0[coordinate]
        if p0[1] == p1[1]:
            normal_z = -1.0 if p1[0] > p0[0] else 1.0
            record = _horizontal_plane_record(name, z, normal_z, p0[0], p1[0])
        elif p0[0] == p1[0]:
            record = _vertical_cylinder_record(name, r, p0[1], p1[1])
        else:
            raise ValueError(f"profile line {name!r} must be horizontal or vertical")

        def fn(t, p0=p0, p1=p1):
            out = p0 + (p1 - p0) * t[:, None]
            out[t == 1.0] = p1  # exact end point
            return out

        self._add(fn, 0.0, 1.0, record)

    def spheroid_to(self, name, z_center, a, c, phi1):
        """Arc of ``r = a cos(phi), z = z_center + c sin(phi)`` up to angle ``phi1``.

        Starts where the current end point lies on the ellipse (checked).
        """
        r0, z0 = self.end
        phi0 = math.atan2((z0 - z_center) / c, r0 / a)
        if abs((r0 / a) ** 2 + ((z0 - z_center) / c) ** 2 - 1.0) > 1e-9:
            raise ValueError(f"profile arc {name!r} does not start on its ellipse")

        def fn(t, a=a, c=c, z_center=z_center):
            return np.stack([a * np.cos(t), z_center + c * np.sin(t)], axis=1)

        record = _ellipsoid_record(
            name,
            (0.0, 0.0, z_center),
            np.eye(3),
            (a, a, c),
            z_range=sorted([float(z0), float(z_center + c * math.sin(phi1))]),
        )
        self._add(fn, phi0, phi1, record)

    def hyperboloid_to(self, name, z_center, a, c, u1):
        """Arc of ``r = a cosh(u), z = z_center + c sinh(u)`` up to ``u1`` (a waisted neck)."""
        r0, z0 = self.end
        u0 = math.asinh((z0 - z_center) / c)
        if abs((r0 / a) ** 2 - ((z0 - z_center) / c) ** 2 - 1.0) > 1e-9:
            raise ValueError(f"profile arc {name!r} does not start on its hyperbola")

        def fn(t, a=a, c=c, z_center=z_center):
            return np.stack([a * np.cosh(t), z_center + c * np.sinh(t)], axis=1)

        z1 = z_center + c * math.sinh(u1)
        self._add(fn, u0, u1, _hyperboloid_record(name, z_center, a, c, z0, z1))

    def sample(self, spacing):
        """Profile points about ``spacing`` mm apart along the arc, and each segment's piece.

        Returns ``points`` (m, 2) and ``segment_piece`` (m - 1,), the index of the piece
        each consecutive pair of points belongs to.
        """
        points = [self.points_fn[0](np.array([self.ranges[0][0]]))]
        segment_piece = []
        for index, (fn, (t0, t1)) in enumerate(zip(self.points_fn, self.ranges, strict=True)):
            # Arc-length parametrisation from a dense table (the points stay exact on the
            # curve because they are computed from the curve's own parameter).
            dense_t = np.linspace(t0, t1, 2049)
            dense = fn(dense_t)
            arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
            count = max(1, round(arc[-1] / spacing))
            t = np.interp(np.linspace(0.0, arc[-1], count + 1), arc, dense_t)
            piece_points = fn(t[1:])
            points.append(piece_points)
            segment_piece += [index] * count
        points = np.concatenate(points)
        # Pieces that start or end on the axis must do so exactly, or the caps stay open.
        points[[0, -1], 0] = 0.0
        return points, np.asarray(segment_piece, dtype=np.int64)

    def area_and_length(self):
        points, _ = self.sample(0.05)
        lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
        mean_r = 0.5 * (points[1:, 0] + points[:-1, 0])
        return float(2.0 * math.pi * (mean_r * lengths).sum()), float(lengths.sum())


def _revolve(profile: _Profile, faces: int, name: str) -> trimesh.Trimesh:
    """Revolve ``profile`` about +z into about ``faces`` near-isotropic triangles."""
    area, length = profile.area_and_length()
    mean_radius = area / (2.0 * math.pi * length)
    # faces ~ 2 * sections * (length / spacing) with spacing ~ 2 pi mean_radius / sections.
    sections = max(12, round(math.sqrt(math.pi * mean_radius * faces / length)))
    spacing = 2.0 * math.pi * mean_radius / sections
    points, segment_piece = profile.sample(spacing)

    mesh = trimesh.creation.revolve(points, sections=sections, process=False)
    # Before merging, vertex v of the revolved mesh is profile point v % len(points), so a
    # face's profile segment is the lower of its vertices' profile indices.
    segment = (np.asarray(mesh.faces) % len(points)).min(axis=1)
    face_piece = segment_piece[segment]
    vertices = np.asarray(mesh.vertices)
    tri = np.asarray(mesh.faces)
    # The axis points are repeated once per section; weld them (only them, exactly).
    on_axis = (vertices[:, 0] == 0.0) & (vertices[:, 1] == 0.0)
    vertices = vertices.copy()
    vertices[on_axis, :2] = 0.0  # cos(theta) * 0 can be -0.0; make them bit-identical
    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    tri = inverse.reshape(-1)[tri]
    keep = (tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])
    return _finish(unique, tri[keep], name, profile.records, face_piece[keep])


def seasoning_bottle(faces: int = DEFAULT_FACES) -> trimesh.Trimesh:
    """A soy-sauce table dispenser, 66 mm wide and 132 mm tall, in millimetres.

    From the base up: a flat base disc (r <= 22 mm), a prolate spheroid body (radius
    33 mm, half-height 55 mm, centre 41 mm above the base; crisp edge where it meets the
    base), a neck cylinder r = 11 mm (crisp concave crease into the body), a flat ledge out
    to the cap skirt r = 15 mm, a spheroidal cap dome (radius 15 mm, half-height 8 mm,
    tangent to the skirt), a spout cylinder r = 5 mm (crisp) and a flat spout top. The
    body is the ellipsoid a grasp planner should pick (the paper's Section VII).

    ``faces`` is the approximate number of triangles wanted, 500 to 2,000,000 (the
    package docstring says how closely it is met).
    """
    faces = _check_faces(faces)
    body_zc, body_a, body_c = 41.0, 33.0, 55.0
    base_r = body_a * math.sqrt(1.0 - (body_zc / body_c) ** 2)
    neck_r, skirt_r, skirt_top = 11.0, 15.0, 115.0
    dome_c, spout_r, top = 8.0, 5.0, 132.0
    profile = _Profile((0.0, 0.0))
    profile.line_to("base", base_r, 0.0)
    profile.spheroid_to("body", body_zc, body_a, body_c, math.acos(neck_r / body_a))
    neck_top = profile.end[1] + 3.0
    profile.line_to("neck", neck_r, neck_top)
    profile.line_to("cap_ledge", skirt_r, neck_top)
    profile.line_to("cap_skirt", skirt_r, skirt_top)
    profile.spheroid_to("cap_dome", skirt_top, skirt_r, dome_c, math.acos(spout_r / skirt_r))
    profile.line_to("spout", spout_r, top)
    profile.line_to("spout_top", 0.0, top)
    return _revolve(profile, faces, "seasoning_bottle")


def sake_bottle(faces: int = DEFAULT_FACES) -> trimesh.Trimesh:
    """A tokkuri sake flask, 90 mm wide and 170 mm tall, in millimetres.

    From the base up: a flat foot disc and foot ring (cylinder r = 30 mm, 6 mm high,
    crisp edge), a bulbous prolate spheroid body (radius 45 mm, half-height 55 mm, centre
    at z = 47 mm; crisp concave crease at the foot), then a narrow neck that is a
    hyperboloid of one sheet (waist radius 11 mm at z = 140 mm, flaring to a 15 mm lip at
    z = 170 mm; it meets the body in a crisp concave crease) and a flat top (the mouth,
    modelled closed). The body is the ellipsoid a grasp planner should pick.

    ``faces`` is the approximate number of triangles wanted, 500 to 2,000,000 (the
    package docstring says how closely it is met).
    """
    faces = _check_faces(faces)
    foot_r, foot_h = 30.0, 6.0
    body_a, body_c = 45.0, 55.0
    body_zc = foot_h + body_c * math.sqrt(1.0 - (foot_r / body_a) ** 2)
    waist_r, waist_z, top, lip_r = 11.0, 140.0, 170.0, 15.0
    neck_c = (top - waist_z) / math.sqrt((lip_r / waist_r) ** 2 - 1.0)

    # Where the neck hyperboloid meets the body spheroid: r^2 equal on both, on the body's
    # upper side below the waist (one root there; bisection is exact enough at 1e-13 mm).
    def gap(z):
        body_r2 = body_a**2 * (1.0 - ((z - body_zc) / body_c) ** 2)
        neck_r2 = waist_r**2 * (1.0 + ((z - waist_z) / neck_c) ** 2)
        return body_r2 - neck_r2

    lo, hi = body_zc, body_zc + body_c
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gap(mid) > 0 else (lo, mid)
    z_join = 0.5 * (lo + hi)
    r_join = waist_r * math.sqrt(1.0 + ((z_join - waist_z) / neck_c) ** 2)
    # The joining point is taken on the hyperbola; put the body arc's end on it exactly by
    # choosing the body's end angle from the same point.
    phi_join = math.atan2((z_join - body_zc) / body_c, r_join / body_a)

    profile = _Profile((0.0, 0.0))
    profile.line_to("base", foot_r, 0.0)
    profile.line_to("foot", foot_r, foot_h)
    profile.spheroid_to("body", body_zc, body_a, body_c, phi_join)
    profile.hyperboloid_to("neck", waist_z, waist_r, neck_c, math.asinh((top - waist_z) / neck_c))
    profile.line_to("mouth", 0.0, float(profile.end[1]))
    return _revolve(profile, faces, "sake_bottle")


def snack_bottle(faces: int = DEFAULT_FACES) -> trimesh.Trimesh:
    """A Pringles-like snack can, 77 mm wide (lid) and 172 mm tall, in millimetres.

    A flat base disc, a cylinder r = 37.5 mm from z = 0 to 160 mm (crisp edge at the
    base), a plastic lid: a flat ledge out to r = 38.5 mm, the lid's cylindrical rim up to
    z = 172 mm and a flat lid top (all edges crisp).

    ``faces`` is the approximate number of triangles wanted, 500 to 2,000,000 (the
    package docstring says how closely it is met).
    """
    faces = _check_faces(faces)
    profile = _Profile((0.0, 0.0))
    profile.line_to("base", 37.5, 0.0)
    profile.line_to("body", 37.5, 160.0)
    profile.line_to("lid_ledge", 38.5, 160.0)
    profile.line_to("lid_rim", 38.5, 172.0)
    profile.line_to("lid_top", 0.0, 172.0)
    return _revolve(profile, faces, "snack_bottle")


def pet_bottle(faces: int = DEFAULT_FACES) -> trimesh.Trimesh:
    """A 500 ml PET bottle, 65 mm wide and 205 mm tall, in millimetres.

    From the base up: a flat base disc (r <= 21.5 mm), a heel that is an oblate spheroid
    zone (radius 32.5 mm, half-height 8 mm, centre z = 6 mm; crisp edge at the base,
    tangent to the body), the cylindrical body r = 32.5 mm up to z = 140 mm, a spheroidal
    shoulder (radius 32.5 mm, half-height 42 mm, centre z = 140 mm; tangent to the body),
    the neck r = 12.5 mm (crisp concave crease at the shoulder), the support ring (flat
    underside, cylinder r = 16.5 mm, flat top), the neck again, and the cap: a flat ledge,
    a cylinder r = 15 mm and a flat top at z = 205 mm (crisp edges).

    ``faces`` is the approximate number of triangles wanted, 500 to 2,000,000 (the
    package docstring says how closely it is met).
    """
    faces = _check_faces(faces)
    body_r, heel_zc, heel_c = 32.5, 6.0, 8.0
    base_r = body_r * math.sqrt(1.0 - (heel_zc / heel_c) ** 2)
    shoulder_zc, shoulder_c, neck_r = 135.0, 46.0, 12.5
    profile = _Profile((0.0, 0.0))
    profile.line_to("base", base_r, 0.0)
    profile.spheroid_to("heel", heel_zc, body_r, heel_c, 0.0)
    profile.line_to("body", body_r, shoulder_zc)
    profile.spheroid_to("shoulder", shoulder_zc, body_r, shoulder_c, math.acos(neck_r / body_r))
    ring_z = math.ceil(profile.end[1]) + 3.0
    profile.line_to("neck", neck_r, ring_z)
    profile.line_to("support_ring_bottom", 16.5, ring_z)
    profile.line_to("support_ring", 16.5, ring_z + 2.0)
    profile.line_to("support_ring_top", neck_r, ring_z + 2.0)
    profile.line_to("neck_upper", neck_r, ring_z + 5.0)
    profile.line_to("cap_ledge", 15.0, ring_z + 5.0)
    profile.line_to("cap", 15.0, 205.0)
    profile.line_to("cap_top", 0.0, 205.0)
    return _revolve(profile, faces, "pet_bottle")


# --------------------------------------------------------------------------------------
# pybullet's duck
# --------------------------------------------------------------------------------------
