"""Built-in test objects: the five models of the paper's Section VII (Fig. 9), made by code.

The paper plans grasps on a duck, a seasoning bottle, a sake bottle, a snack bottle and a
PET bottle, but publishes no meshes, so this module generates look-alikes with realistic
dimensions. Every generated mesh is a closed, watertight, consistently wound shell with
outward normals, **authored in millimetres** (``mesh.metadata["units"] == "mm"``; the
mesh loader converts to the SI metres used inside softgrasp). The same arguments give the
same mesh, bit for bit.

The objects are built from exact quadric pieces, so a quadric decomposition has a known
answer:

* ``duck``: a body ellipsoid, a smaller head ellipsoid above the front of the body and a
  flattened beak ellipsoid, joined by an exact boolean union (manifold3d, in double
  precision). Away from the two seams every vertex lies on its ellipsoid to rounding error
  (about 1e-15 relative); the seams are crisp creases, as on a moulded toy.
* ``seasoning_bottle``, ``sake_bottle``, ``snack_bottle``, ``pet_bottle``: surfaces of
  revolution about +z (base at z = 0, centred on the z axis) whose generating profile is a
  chain of pieces that are each exactly one quadric of revolution: flat discs and annuli
  (planes), vertical lines (circular cylinders), elliptic arcs centred on the axis
  (spheroids) and, for the sake flask's flared neck, a hyperbolic arc (a hyperboloid of one
  sheet). Each object's docstring says which joins are tangent and which are crisp.

``pybullet_duck`` loads the ``duck.obj`` that ships with ``pybullet_data`` (at run time;
it is never copied into this repository) as a realistic scanned-style mesh.

Resolution: each generator takes ``faces``, an approximate triangle count (default 8000).
Triangles are near-isotropic and spread uniformly over the surface, so the count comes in
steps (a geodesic ellipsoid has ``20 n**2`` faces, a revolved profile ``2 x sections x
rings``); from 2000 faces up the result is within 8 % of the target (measured over
2000-100000), and coarser below. The same arguments give a bit-identical mesh.

Every generated mesh carries ground truth in ``mesh.metadata`` (plain Python lists and
floats, JSON-serialisable):

``units``
    ``"mm"``.
``name``
    The object's registry name.
``primitives``
    One dict per quadric piece: ``name``, ``type`` (``"ellipsoid"``,
    ``"elliptic_cylinder"``, ``"plane"`` or ``"hyperboloid_of_one_sheet"``), ``center``
    [3], ``axes`` [3][3] (rows are unit vectors, right-handed, sorted by semi-axis length,
    shortest first, except that a cylinder's generatrix and a hyperboloid's axis of
    revolution come last), ``semi_axes`` [3] (``None`` on a cylinder's generatrix; for the
    hyperboloid the third entry is its imaginary semi-axis ``c`` in
    ``(x'^2 + y'^2) / a^2 - z'^2 / c^2 = 1``), and ``coefficients`` [10]: the quadric
    ``a0..a9`` multiplying ``[x², y², z², xy, yz, zx, x, y, z, 1]`` (the convention of the
    paper's Eq. (1), cross terms without a factor 1/2), in millimetres, scaled so that the
    value is positive outside the object and, for curved pieces, equals ``-1`` at the
    centre (for planes the value is the signed distance in mm). Pieces of revolution also
    give ``z_range`` [2]; planes give ``normal`` [3] (outward) and ``radial_range`` [2].
``face_primitive``
    One int per face: the index into ``primitives`` of the piece that face lies on.
"""

from __future__ import annotations

import importlib.util
import math
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

DEFAULT_FACES = 8000
MIN_FACES = 500
MAX_FACES = 2_000_000

# pybullet's duck_vhacd.urdf draws duck.obj with <mesh scale=".05 .05 .05"/>: one OBJ unit
# is 0.05 m = 50 mm.
PYBULLET_DUCK_SCALE_MM = 50.0


class PybulletNotInstalledError(ModuleNotFoundError, ValueError):
    """``pybullet_data`` (part of the ``pybullet`` package) is not importable."""


# --------------------------------------------------------------------------------------
# Ground-truth quadric records
# --------------------------------------------------------------------------------------


def _sorted_frame(axes, semi_axes, last_fixed: bool):
    """Sort axes (rows) by semi-axis, shortest first, and make the frame right-handed.

    When ``last_fixed`` the third axis (a cylinder's generatrix, a hyperboloid's axis)
    stays last and only the first two are sorted.
    """
    axes = np.asarray(axes, dtype=np.float64)
    semi = list(semi_axes)
    n_sorted = 2 if last_fixed else 3
    order = sorted(range(n_sorted), key=lambda i: semi[i])
    order += list(range(n_sorted, 3))
    axes = axes[order]
    semi = [semi[i] for i in order]
    if np.linalg.det(axes) < 0:
        # Flip a sorted (not fixed) axis so a fixed generatrix keeps its direction.
        axes[n_sorted - 1] = -axes[n_sorted - 1]
    return axes, semi


def _coefficients(matrix, center, constant):
    """Quadric ``(x-c)^T A (x-c) + constant`` as ``a0..a9`` of the paper's Eq. (1)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    center = np.asarray(center, dtype=np.float64)
    linear = -2.0 * matrix @ center
    return [
        float(matrix[0, 0]),
        float(matrix[1, 1]),
        float(matrix[2, 2]),
        float(2.0 * matrix[0, 1]),
        float(2.0 * matrix[1, 2]),
        float(2.0 * matrix[0, 2]),
        float(linear[0]),
        float(linear[1]),
        float(linear[2]),
        float(center @ matrix @ center + constant),
    ]


def _ellipsoid_record(name, center, axes, semi_axes, **extra):
    axes, semi = _sorted_frame(axes, semi_axes, last_fixed=False)
    matrix = sum(np.outer(e, e) / s**2 for e, s in zip(axes, semi, strict=True))
    return {
        "name": name,
        "type": "ellipsoid",
        "center": [float(v) for v in center],
        "axes": axes.tolist(),
        "semi_axes": [float(s) for s in semi],
        "coefficients": _coefficients(matrix, center, -1.0),
        **extra,
    }


def _vertical_cylinder_record(name, radius, z0, z1):
    axes = np.eye(3)
    matrix = np.diag([1.0 / radius**2, 1.0 / radius**2, 0.0])
    center = [0.0, 0.0, 0.5 * (z0 + z1)]
    return {
        "name": name,
        "type": "elliptic_cylinder",
        "center": center,
        "axes": axes.tolist(),
        "semi_axes": [float(radius), float(radius), None],
        "coefficients": _coefficients(matrix, center, -1.0),
        "z_range": [float(min(z0, z1)), float(max(z0, z1))],
    }


def _hyperboloid_record(name, z_center, waist_radius, c, z0, z1):
    axes = np.eye(3)
    matrix = np.diag([1.0 / waist_radius**2, 1.0 / waist_radius**2, -1.0 / c**2])
    center = [0.0, 0.0, float(z_center)]
    return {
        "name": name,
        "type": "hyperboloid_of_one_sheet",
        "center": center,
        "axes": axes.tolist(),
        "semi_axes": [float(waist_radius), float(waist_radius), float(c)],
        "coefficients": _coefficients(matrix, center, -1.0),
        "z_range": [float(min(z0, z1)), float(max(z0, z1))],
    }


def _horizontal_plane_record(name, z, normal_z, r0, r1):
    center = [0.0, 0.0, float(z)]
    coefficients = [0.0] * 6 + [0.0, 0.0, float(normal_z), float(-normal_z * z)]
    return {
        "name": name,
        "type": "plane",
        "center": center,
        "normal": [0.0, 0.0, float(normal_z)],
        "coefficients": coefficients,
        "radial_range": [float(min(r0, r1)), float(max(r0, r1))],
    }


def _quadric_values(coefficients, points):
    """Evaluate ``a . p(x)`` for each row of ``points`` (n, 3)."""
    x, y, z = np.asarray(points, dtype=np.float64).T
    monomials = np.stack([x * x, y * y, z * z, x * y, y * z, z * x, x, y, z, np.ones_like(x)])
    return np.asarray(coefficients, dtype=np.float64) @ monomials


# --------------------------------------------------------------------------------------
# Ellipsoids and the duck
# --------------------------------------------------------------------------------------


def _geodesic_unit_sphere(frequency: int):
    """Class-I geodesic sphere: every icosahedron face split into ``frequency**2`` triangles.

    Near-uniform triangles (unlike a UV sphere's pole fans), ``20 * frequency**2`` faces,
    and any integer frequency, which gives the face-count control a fine step. Points on
    the icosahedron's edges are generated once per edge, so neighbouring faces share them
    exactly and the shell is closed without any merging tolerance.
    """
    n = int(frequency)
    ico = trimesh.creation.icosahedron()
    corners = np.asarray(ico.vertices, dtype=np.float64)
    ico_faces = np.asarray(ico.faces, dtype=np.int64)
    edges = np.sort(np.asarray(ico.edges_unique, dtype=np.int64), axis=1)
    edge_id = np.full((len(corners), len(corners)), -1, dtype=np.int64)
    edge_id[edges[:, 0], edges[:, 1]] = np.arange(len(edges))

    t = (np.arange(1, n) / n)[None, :, None]
    edge_points = corners[edges[:, 0]][:, None] * (1 - t) + corners[edges[:, 1]][:, None] * t
    edge_base = len(corners)
    interior_base = edge_base + len(edges) * (n - 1)

    # Barycentric grid (i, j, k), i + j + k = n, on corners (a, b, c) of one face.
    i, j = (g.ravel() for g in np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij"))
    keep = i + j <= n
    i, j = i[keep], j[keep]
    k = n - i - j
    local = -np.ones((n + 1, n + 1), dtype=np.int64)
    local[i, j] = np.arange(len(i))
    # Template triangles, "up" and "down", in local grid numbering.
    ui, uj = (g.ravel() for g in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    up = ui + uj <= n - 1
    down = ui + uj <= n - 2
    template = np.concatenate(
        [
            np.stack([local[ui, uj], local[ui + 1, uj], local[ui, uj + 1]], 1)[up],
            np.stack([local[ui + 1, uj], local[ui + 1, uj + 1], local[ui, uj + 1]], 1)[down],
        ]
    )

    is_interior = (i > 0) & (j > 0) & (k > 0)
    n_interior = int(is_interior.sum())
    points = [corners, edge_points.reshape(-1, 3)]
    faces = []
    for face_index, (a, b, c) in enumerate(ico_faces):
        global_index = np.empty(len(i), dtype=np.int64)
        global_index[i == n] = a
        global_index[j == n] = b
        global_index[k == n] = c
        # Edge points: (u, v, steps from u toward v) for each face edge.
        for mask, u, v, steps in (
            ((k == 0) & (i < n) & (j < n), a, b, j),
            ((i == 0) & (j < n) & (k < n), b, c, k),
            ((j == 0) & (i < n) & (k < n), a, c, k),
        ):
            lo, hi = min(u, v), max(u, v)
            along = steps[mask] if u < v else n - steps[mask]
            global_index[mask] = edge_base + edge_id[lo, hi] * (n - 1) + along - 1
        start = interior_base + face_index * n_interior
        global_index[is_interior] = start + np.arange(n_interior)
        bary = np.stack([i[is_interior], j[is_interior], k[is_interior]], 1) / n
        points.append(bary @ corners[[a, b, c]])
        faces.append(global_index[template])
    vertices = np.concatenate(points)
    vertices /= np.linalg.norm(vertices, axis=1, keepdims=True)
    return vertices, np.concatenate(faces)


@dataclass(frozen=True)
class _Ellipsoid:
    name: str
    center: tuple[float, float, float]
    semi_axes: tuple[float, float, float]
    axes: tuple[tuple[float, ...], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    def mesh(self, frequency: int):
        unit, faces = _geodesic_unit_sphere(frequency)
        rotation = np.asarray(self.axes, dtype=np.float64)
        vertices = (unit * np.asarray(self.semi_axes)) @ rotation + np.asarray(self.center)
        return vertices, faces

    def implicit(self, points):
        """``sum(((x - c) . e_i / s_i)^2) - 1``: negative inside, positive outside."""
        local = (np.asarray(points) - np.asarray(self.center)) @ np.asarray(self.axes).T
        return ((local / np.asarray(self.semi_axes)) ** 2).sum(axis=1) - 1.0

    def record(self):
        return _ellipsoid_record(self.name, self.center, self.axes, self.semi_axes)


def _union_of_ellipsoids(pieces: list[_Ellipsoid], faces: int):
    """Exact boolean union of ellipsoid meshes with about ``faces`` faces in the result.

    The union runs in manifold3d's double-precision interface (``Mesh64``).
    ``trimesh.boolean.union(engine="manifold")`` rounds vertices to float32 on the way in,
    which would move every vertex off its ellipsoid by about 1e-7 relative; here the
    vertices away from the seams come out bit-identical to the generated ones.
    """
    try:
        import manifold3d
    except ModuleNotFoundError as error:  # a declared dependency, but say what to do
        raise ModuleNotFoundError(
            "building the duck needs manifold3d for the boolean union: pip install manifold3d"
        ) from error

    # Spread faces uniformly over the visible surface: measure each piece's area and the
    # share of it outside the other pieces on a coarse mesh, then pick frequencies.
    coarse_frequency = 12
    visible_area = []
    total_area = []
    for index, piece in enumerate(pieces):
        vertices, tri = piece.mesh(coarse_frequency)
        areas = trimesh.triangles.area(vertices[tri])
        centroids = vertices[tri].mean(axis=1)
        outside = np.ones(len(tri), dtype=bool)
        for other_index, other in enumerate(pieces):
            if other_index != index:
                outside &= other.implicit(centroids) > 0
        total_area.append(areas.sum())
        visible_area.append(areas[outside].sum())

    def frequencies_for(target):
        density = target / sum(visible_area)  # faces per mm^2
        return [max(3, round(math.sqrt(density * area / 20.0))) for area in total_area]

    vertices, tri, face_piece = _union(manifold3d, pieces, frequencies_for(faces))
    # The seams add triangles (cut faces are re-triangulated); one proportional correction
    # brings the count to within about 2 % of the target.
    if abs(len(tri) / faces - 1.0) > 0.02:
        vertices, tri, face_piece = _union(
            manifold3d, pieces, frequencies_for(faces * faces / len(tri))
        )
    return vertices, tri, face_piece


def _union(manifold3d, pieces, frequencies):
    manifolds = []
    for piece, frequency in zip(pieces, frequencies, strict=True):
        vertices, tri = piece.mesh(frequency)
        mesh64 = manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(vertices, dtype=np.float64),
            tri_verts=np.ascontiguousarray(tri, dtype=np.uint64),
        )
        manifolds.append(manifold3d.Manifold(mesh64).as_original())
    original_ids = [m.original_id() for m in manifolds]
    result = manifold3d.Manifold.batch_boolean(manifolds, manifold3d.OpType.Add).to_mesh64()
    if result.tri_verts.shape[0] == 0:
        raise RuntimeError("manifold3d returned an empty union")  # pragma: no cover

    vertices = np.array(result.vert_properties[:, :3], dtype=np.float64)
    tri = np.array(result.tri_verts, dtype=np.int64)
    # Each run of output triangles comes from one input mesh; map runs back to pieces.
    run_index = np.asarray(result.run_index, dtype=np.int64) // 3
    face_piece = np.empty(len(tri), dtype=np.int64)
    for run, original in enumerate(np.asarray(result.run_original_id)):
        face_piece[run_index[run] : run_index[run + 1]] = original_ids.index(int(original))
    return vertices, tri, face_piece


def duck(faces: int = DEFAULT_FACES) -> trimesh.Trimesh:
    """A rubber-duck-like toy, 99 mm long, 64 mm wide, 82 mm tall, in millimetres.

    Three ellipsoids joined by a boolean union: the body (semi-axes 45 x 32 x 28 mm along
    x, y, z, centred at (0, 0, 28) so it rests on z = 0), the head (22 x 19 x 20 mm at
    (24, 0, 62), above the front of the body, sunk about 10 mm into it) and a flat beak
    (10 x 8 x 3.5 mm at (44, 0, 58)). The duck looks along +x, up is +z. The seams where
    the pieces meet are crisp creases.

    Parameters
    ----------
    faces : int, default 8000
        Approximate number of triangles wanted, 500 to 2,000,000 (see the module
        docstring on how closely it is met).

    Returns
    -------
    trimesh.Trimesh
        Closed, watertight, outward-wound shell in mm; ``metadata`` holds the ground truth
        (see the module docstring), with primitives ``body``, ``head``, ``beak``.
    """
    faces = _check_faces(faces)
    pieces = [
        _Ellipsoid("body", (0.0, 0.0, 28.0), (45.0, 32.0, 28.0)),
        _Ellipsoid("head", (24.0, 0.0, 62.0), (22.0, 19.0, 20.0)),
        _Ellipsoid("beak", (44.0, 0.0, 58.0), (10.0, 8.0, 3.5)),
    ]
    vertices, tri, face_piece = _union_of_ellipsoids(pieces, faces)
    return _finish(vertices, tri, "duck", [p.record() for p in pieces], face_piece)


# --------------------------------------------------------------------------------------
# Surfaces of revolution: a profile of exact quadric pieces in the (r, z) half-plane
# --------------------------------------------------------------------------------------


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

    Parameters
    ----------
    faces : int, default 8000
        Approximate number of triangles wanted, 500 to 2,000,000 (see the module
        docstring on how closely it is met).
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

    Parameters
    ----------
    faces : int, default 8000
        Approximate number of triangles wanted, 500 to 2,000,000 (see the module
        docstring on how closely it is met).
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

    Parameters
    ----------
    faces : int, default 8000
        Approximate number of triangles wanted, 500 to 2,000,000 (see the module
        docstring on how closely it is met).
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

    Parameters
    ----------
    faces : int, default 8000
        Approximate number of triangles wanted, 500 to 2,000,000 (see the module
        docstring on how closely it is met).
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


def _pybullet_data_available() -> bool:
    return importlib.util.find_spec("pybullet_data") is not None


def pybullet_duck(z_up: bool = True) -> trimesh.Trimesh:
    """The ``duck.obj`` shipped with ``pybullet_data``, in millimetres, watertight.

    The file is read from the installed package at run time (it carries its own licence
    and is never copied into this repository). The OBJ is unitless; pybullet's
    ``duck_vhacd.urdf`` draws it with ``scale=".05 .05 .05"`` and no rotation, so one OBJ
    unit is 50 mm and the duck is about 83 x 77 x 58 mm (x, y, z). The OBJ (a Blender
    export) is **y-up** and the duck looks along -x: in pybullet's z-up world the URDF duck
    lies on its side unless it is loaded with a rotation. The file splits vertices at
    texture seams; they are merged here by exact position, which closes the shell (2108
    vertices, 4212 faces).

    Parameters
    ----------
    z_up : bool, default True
        When True rotate +90 degrees about x (OBJ +y becomes +z, OBJ +z becomes -y) so the
        duck stands upright in softgrasp's z-up convention; when False return the URDF's
        visual frame unchanged (y up). No translation either way: the origin is the URDF
        link origin.

    Raises
    ------
    PybulletNotInstalledError
        (a ``ModuleNotFoundError`` and ``ValueError``) when pybullet is not installed.
    """
    if not _pybullet_data_available():
        raise PybulletNotInstalledError(
            "pybullet_duck needs the pybullet_data package: pip install pybullet"
        )
    import pybullet_data

    path = os.path.join(pybullet_data.getDataPath(), "duck.obj")
    if not os.path.isfile(path):
        raise PybulletNotInstalledError(
            f"pybullet_data at {pybullet_data.getDataPath()!r} has no duck.obj; "
            "reinstall it: pip install --force-reinstall pybullet"
        )
    loaded = trimesh.load(path, force="mesh", process=False)
    vertices = np.asarray(loaded.vertices, dtype=np.float64) * PYBULLET_DUCK_SCALE_MM
    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    tri = inverse.reshape(-1)[np.asarray(loaded.faces, dtype=np.int64)]
    if z_up:
        unique = unique @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    mesh = trimesh.Trimesh(unique, tri, process=False)
    mesh.metadata.update(
        {
            "units": "mm",
            "name": "pybullet_duck",
            "source": "pybullet_data/duck.obj",
            "scale_mm_per_obj_unit": PYBULLET_DUCK_SCALE_MM,
            "up_axis": "z" if z_up else "y",
        }
    )
    return mesh


# --------------------------------------------------------------------------------------
# Shared helpers and the registry
# --------------------------------------------------------------------------------------


def _check_faces(faces) -> int:
    if isinstance(faces, bool) or not isinstance(faces, int | np.integer):
        raise ValueError(f"faces must be an integer, got {faces!r}")
    if not MIN_FACES <= faces <= MAX_FACES:
        raise ValueError(f"faces must be between {MIN_FACES} and {MAX_FACES}, got {faces}")
    return int(faces)


def _finish(vertices, tri, name, records, face_piece) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(tri, dtype=np.int64),
        process=False,
    )
    mesh.metadata.update(
        {
            "units": "mm",
            "name": name,
            "primitives": records,
            "face_primitive": [int(p) for p in face_piece],
        }
    )
    return mesh


_GENERATORS: dict[str, Callable[..., trimesh.Trimesh]] = {
    "duck": duck,
    "seasoning_bottle": seasoning_bottle,
    "sake_bottle": sake_bottle,
    "snack_bottle": snack_bottle,
    "pet_bottle": pet_bottle,
}

#: Registry of built-in objects, name -> function returning a ``trimesh.Trimesh`` in mm.
#: ``"pybullet_duck"`` is present only when ``pybullet_data`` is importable.
BUILTIN_OBJECTS: dict[str, Callable[..., trimesh.Trimesh]] = dict(_GENERATORS)
if _pybullet_data_available():
    BUILTIN_OBJECTS["pybullet_duck"] = pybullet_duck


def builtin_names() -> tuple[str, ...]:
    """Names accepted by :func:`builtin_object`, generated objects first."""
    return tuple(BUILTIN_OBJECTS)


def builtin_object(name: str, faces: int | None = None) -> trimesh.Trimesh:
    """A built-in object by name, in millimetres (``mesh.metadata["units"] == "mm"``).

    Parameters
    ----------
    name : str
        One of :func:`builtin_names`.
    faces : int or None
        Approximate face count for the generated objects (default 8000). ``pybullet_duck``
        has a fixed resolution and accepts only None.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the valid ones) or a bad ``faces``.
    """
    if name not in BUILTIN_OBJECTS:
        raise ValueError(
            f"unknown built-in object {name!r}; valid names: {', '.join(builtin_names())}"
        )
    if name == "pybullet_duck":
        if faces is not None:
            raise ValueError(
                f"faces must be None for 'pybullet_duck' (fixed resolution), got {faces!r}"
            )
        return pybullet_duck()
    if faces is None:
        return BUILTIN_OBJECTS[name]()
    return BUILTIN_OBJECTS[name](faces=faces)
