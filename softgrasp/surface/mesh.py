"""Triangle meshes as surfaces: loading, validation and cleaning with units, the face graph.

Internally softgrasp works in metres (forces in N, torques in N·m); a mesh is converted
here, once, and every public output converts lengths back to the input's units.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh

from .._kernels import triangle_geometry
from ..moments import TriangleMoments
from ..outputs import atomic_output
from ..units import unit_scale
from .base import ObjectProperties, SurfaceError, SurfaceGraph, normalising_frame
from .bodies import mesh_mass_properties, stray_faces
from .colliders import MeshCollider
from .orientation import OrientationRepair, repair_orientation

__all__ = ["MESH_SUFFIXES", "MeshError", "MeshSurface", "dual_edges", "load_mesh",
           "mesh_graph", "mesh_mass_properties"]

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")


MeshError = SurfaceError
"""A mesh that cannot be used (the message names the source and the reason)."""


@dataclass(frozen=True)
class MeshSurface:
    """A validated mesh in metres, and what was done to it on loading.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        Vertices in metres; vertices merged by position, degenerate and duplicate faces
        removed.
    units : str
        The units of the input ('m', 'cm' or 'mm'); outputs report lengths in these.
    source : str
        File path or built-in object name.
    merged_vertices : int
        Vertices removed by merging coincident positions (texture or normal seams).
    dropped_degenerate : int
        Faces of zero area (or with a repeated vertex) removed.
    dropped_duplicate : int
        Faces repeating another face's vertices removed.
    orientation : OrientationRepair
        Faces re-wound to agree with their neighbours, and pieces turned outward.
    dropped_stray : int
        Faces of stray pieces removed: apart from the object and together under 1 % of
        its area (:func:`softgrasp.surface.bodies.stray_faces`).
    """

    mesh: trimesh.Trimesh
    units: str
    source: str
    merged_vertices: int = 0
    dropped_degenerate: int = 0
    dropped_duplicate: int = 0
    orientation: OrientationRepair = field(default_factory=OrientationRepair)
    dropped_stray: int = 0
    extra: dict = field(default_factory=dict)

    element_name = "faces"

    @property
    def scale(self) -> float:
        """Metres per input unit."""
        return unit_scale(self.units)

    @property
    def element_count(self) -> int:
        return len(self.mesh.faces)

    @property
    def points(self) -> np.ndarray:
        return self.mesh.vertices

    @property
    def noise(self) -> float:
        return 0.0

    @property
    def threshold_floor(self) -> float:
        return 0.0

    @property
    def contact_mesh(self) -> trimesh.Trimesh:
        return self.mesh

    def graph(self) -> SurfaceGraph:
        return mesh_graph(self.mesh)

    def element_points(self, elements: np.ndarray) -> np.ndarray:
        corners = self.mesh.faces[elements]
        if corners.size * 8 < len(self.mesh.vertices):
            return self.mesh.vertices[np.unique(corners)]
        # The same sorted vertex indices as np.unique, by a mask: far faster for large
        # regions (hashing a million faces' corners took a second).
        used = np.zeros(len(self.mesh.vertices), dtype=bool)
        used[corners.ravel()] = True
        return self.mesh.vertices[used]

    def element_corners(self) -> np.ndarray:
        return self.mesh.vertices[self.mesh.faces]

    def element_normals(self) -> np.ndarray:
        return self.mesh.face_normals

    def collider(self) -> MeshCollider:
        return MeshCollider(self.mesh)

    @property
    def may_be_unseen(self) -> bool:
        return False

    def seen_fraction(self, points: np.ndarray, weights: np.ndarray) -> float | None:
        return None

    def mass_properties(self, density: float, bodies: str = "main", mass: float | None = None,
                        center_of_mass: np.ndarray | None = None) -> ObjectProperties:
        return mesh_mass_properties(self.mesh, density, bodies, mass, center_of_mass)

    def summary(self) -> dict:
        m = self.mesh
        return {
            "source": self.source,
            "units": self.units,
            "vertices": int(len(m.vertices)),
            "faces": int(len(m.faces)),
            "merged_vertices": self.merged_vertices,
            "dropped_degenerate_faces": self.dropped_degenerate,
            "dropped_duplicate_faces": self.dropped_duplicate,
            "dropped_stray_faces": self.dropped_stray,
            "rewound_faces": self.orientation.rewound_faces,
            "inverted_bodies": self.orientation.inverted_bodies,
            "non_orientable_edges": self.orientation.non_orientable_edges,
            "watertight": bool(m.is_watertight),
            "bodies": int(m.body_count),
        }

    def describe(self) -> str:
        o = self.orientation
        rewound = (f"; {o.rewound_faces} faces re-wound to face outward"
                   + (f" ({o.inverted_bodies} bodies were inside out)" if o.inverted_bodies
                      else "") if o.changed else "")
        stray = (f", {self.dropped_stray} faces of stray pieces dropped" if self.dropped_stray
                 else "")
        return (f"{self.source}: {len(self.mesh.faces)} faces ({self.merged_vertices} "
                f"vertices merged, {self.dropped_degenerate} degenerate and "
                f"{self.dropped_duplicate} duplicate faces dropped{stray}{rewound})")

    def region_fields(self, elements: np.ndarray, segment: Any) -> dict:
        return {"face_count": int(len(elements))}

    def write_colored(self, path: str, colors: np.ndarray) -> None:
        rgba = (np.asarray(colors) * 255).astype(np.uint8)
        out = trimesh.Trimesh(self.mesh.vertices / self.scale, self.mesh.faces,
                              face_colors=rgba, process=False)
        with atomic_output(path) as tmp:
            out.export(tmp)


def dual_edges(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of faces sharing an edge, with the shared edge's length.

    Every pair of faces on an edge is connected, so non-manifold edges (three or more
    faces) join their faces too instead of being dropped.

    Returns
    -------
    face_a, face_b : (E,) int arrays
    length : (E,) float array
    """
    edges = mesh.edges_sorted
    edge_face = mesh.edges_face
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    e = edges[order]
    f = edge_face[order]
    starts = np.flatnonzero(np.r_[True, np.any(e[1:] != e[:-1], axis=1)])
    counts = np.diff(np.r_[starts, len(e)])
    two = starts[counts == 2]
    fa, fb = [f[two]], [f[two + 1]]
    elen = [np.linalg.norm(mesh.vertices[e[two, 0]] - mesh.vertices[e[two, 1]], axis=1)]
    for s, c in zip(starts[counts > 2], counts[counts > 2], strict=True):
        ii, jj = np.triu_indices(c, 1)
        fa.append(f[s + ii])
        fb.append(f[s + jj])
        elen.append(
            np.full(len(ii), np.linalg.norm(mesh.vertices[e[s, 0]] - mesh.vertices[e[s, 1]]))
        )
    return np.concatenate(fa), np.concatenate(fb), np.concatenate(elen)


def mesh_graph(mesh: trimesh.Trimesh) -> SurfaceGraph:
    """The faces of a mesh (metres) as a :class:`SurfaceGraph`; the faces' moments are
    computed when the clustering asks for them (:class:`~softgrasp.moments.TriangleMoments`)."""
    origin, scale = normalising_frame(mesh.vertices)
    vertices = (mesh.vertices - origin) / scale
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
    area, centroid, perimeter = triangle_geometry(vertices, faces)
    fa, fb, elen = dual_edges(mesh)
    return SurfaceGraph(area, centroid, TriangleMoments(vertices, faces), perimeter,
                        fa.astype(np.int64), fb.astype(np.int64), elen / scale, origin, scale)


def load_mesh(source: str | os.PathLike | trimesh.Trimesh, units: str | None = None) -> MeshSurface:
    """Load a mesh from a file, a built-in object name, or a ``trimesh.Trimesh``.

    Parameters
    ----------
    source : str, os.PathLike or trimesh.Trimesh
        A mesh file (OBJ, STL, PLY, OFF, GLB/GLTF), the name of a built-in object (see
        :func:`softgrasp.objects.builtin_names`), or a mesh already in memory.
    units : {'m', 'cm', 'mm'}, optional
        Units of the input coordinates. Default: 'm' for files and meshes, and the
        object's own units (mm) for built-in objects.

    Returns
    -------
    MeshSurface

    Raises
    ------
    MeshError
        When the file is missing, is not a mesh, has no faces, has non-finite
        coordinates, or has nothing left after cleaning; the message names the source.
    """
    if isinstance(source, trimesh.Trimesh):
        name = source.metadata.get("name", "<mesh>") if source.metadata else "<mesh>"
        vertices, faces = source.vertices, source.faces
        units = units or (source.metadata or {}).get("units", "m")
    elif not isinstance(source, str | os.PathLike):
        raise MeshError(f"source: must be a file path, a built-in object name, a mesh or an "
                        f"(n, 3) array of points, got {type(source).__name__} "
                        f"{repr(source)[:60]}")
    else:
        path = os.fspath(source)
        if not os.path.exists(path) and _is_builtin(path):
            from ..objects import builtin_object

            built = builtin_object(path)
            return load_mesh(built, units or built.metadata.get("units", "mm"))
        name = path
        vertices, faces = _read_file(path)
        units = units or "m"
    scale = unit_scale(units)
    vertices, faces = _validated_arrays(name, vertices, faces)
    mesh = trimesh.Trimesh(vertices * scale, faces, process=False, validate=False)
    merged, n_degenerate, n_duplicate = _clean(name, mesh)
    stray = stray_faces(mesh)
    if stray.any():
        mesh.update_faces(~stray)
        mesh.remove_unreferenced_vertices()
    orientation = repair_orientation(mesh)
    mesh.metadata.update({"name": str(name), "units": units})
    return MeshSurface(mesh, units, str(name), merged, n_degenerate, n_duplicate, orientation,
                       int(stray.sum()))


def _validated_arrays(name, vertices, faces):
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise MeshError(f"{name}: the mesh has no vertices")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise MeshError(f"{name}: the mesh has no triangle faces (is it a point cloud?)")
    if not np.issubdtype(faces.dtype, np.integer):
        raise MeshError(f"{name}: face indices are not integers")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise MeshError(
            f"{name}: face indices out of range [0, {len(vertices) - 1}] "
            f"(found {int(faces.min())}..{int(faces.max())})"
        )
    bad = ~np.isfinite(vertices).all(axis=1)
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    if (bad & used).any():
        idx = int(np.flatnonzero(bad & used)[0])
        raise MeshError(
            f"{name}: {int((bad & used).sum())} vertices have non-finite coordinates "
            f"(first: vertex {idx} = {vertices[idx].tolist()})"
        )
    return vertices, faces


def _clean(name, mesh: trimesh.Trimesh) -> tuple[int, int, int]:
    """Merge coincident vertices, drop degenerate and duplicate faces (in place)."""
    n_vertices = len(mesh.vertices)
    mesh.remove_unreferenced_vertices()
    # Merge by position only: real meshes split vertices at texture and normal seams.
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    merged = n_vertices - len(mesh.vertices)
    f = mesh.faces
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    # Zero area relative to the mesh size, so the test is independent of units.
    size = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0))) or 1.0
    degenerate = repeated | (mesh.area_faces <= (1e-12 * size) ** 2)
    keep = ~degenerate
    unique = np.zeros(len(f), dtype=bool)
    unique[trimesh.grouping.unique_rows(np.sort(f, axis=1))[0]] = True
    n_duplicate = int((keep & ~unique).sum())
    keep &= unique
    if not keep.any():
        raise MeshError(f"{name}: no faces left after removing degenerate and duplicate faces")
    mesh.update_faces(keep)
    mesh.remove_unreferenced_vertices()
    return merged, int(degenerate.sum()), n_duplicate


def _is_builtin(name: str) -> bool:
    from ..objects import builtin_names

    return name in builtin_names()


def _read_file(path: str):
    if os.path.isdir(path):
        raise MeshError(f"{path}: is a folder; give a file in it")
    if not os.path.isfile(path):
        raise MeshError(f"{path}: no such file")
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported file type {suffix!r}; expected one of {list(MESH_SUFFIXES)}"
        )
    try:
        loaded: Any = trimesh.load(path, process=False)
    except Exception as exc:  # trimesh raises many kinds; the user needs the file and reason
        reason = f"{type(exc).__name__}: {exc}"
        raise MeshError(f"{path}: could not be read as a mesh ({reason})") from None
    if isinstance(loaded, trimesh.Scene):
        parts = list(loaded.dump()) if loaded.geometry else []
        meshes = [g for g in parts if isinstance(g, trimesh.Trimesh)]
        if not meshes:
            if parts:
                raise MeshError(f"{path}: the file holds points but no triangle faces "
                                "(is it a point cloud?)")
            raise MeshError(f"{path}: the file holds no geometry")
        loaded = trimesh.util.concatenate(meshes)
    if isinstance(loaded, trimesh.PointCloud):
        raise MeshError(f"{path}: the file holds points but no triangle faces "
                        "(is it a point cloud?)")
    if not hasattr(loaded, "faces"):
        raise MeshError(f"{path}: the file holds no triangle mesh ({type(loaded).__name__})")
    return np.asarray(loaded.vertices), np.asarray(loaded.faces)
