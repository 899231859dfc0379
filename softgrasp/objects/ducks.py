"""The ducks: a union of three exact ellipsoids, and pybullet's scanned-style duck."""

from __future__ import annotations

import importlib.util
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

from ._quadrics import DEFAULT_FACES, _check_faces, _ellipsoid_record, _finish

# pybullet's duck_vhacd.urdf draws duck.obj with <mesh scale=".05 .05 .05"/>: one OBJ unit
# is 0.05 m = 50 mm.
PYBULLET_DUCK_SCALE_MM = 50.0


class PybulletNotInstalledError(ModuleNotFoundError, ValueError):
    """``pybullet_data`` (part of the ``pybullet`` package) is not importable."""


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
    loaded: Any = trimesh.load(path, force="mesh", process=False)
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
