"""Loading and validating triangle meshes, with units.

Internally softgrasp works in metres (forces in N, torques in N·m); a mesh is converted
here, once, and every public output converts lengths back to the input's units.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
import trimesh

UNITS_TO_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")


class MeshError(ValueError):
    """A mesh that cannot be used, with the source and the reason in the message."""


def unit_scale(units: str) -> float:
    """Metres per one unit of ``units`` ('m', 'cm' or 'mm')."""
    try:
        return UNITS_TO_METRES[units]
    except (KeyError, TypeError):
        raise ValueError(
            f"units: unknown value {units!r}; expected one of {sorted(UNITS_TO_METRES)}"
        ) from None


@dataclass(frozen=True)
class LoadedMesh:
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
    """

    mesh: trimesh.Trimesh
    units: str
    source: str
    merged_vertices: int = 0
    dropped_degenerate: int = 0
    dropped_duplicate: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def scale(self) -> float:
        """Metres per input unit."""
        return unit_scale(self.units)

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
            "watertight": bool(m.is_watertight),
            "bodies": int(m.body_count),
        }


def load_mesh(source, units: str | None = None) -> LoadedMesh:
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
    LoadedMesh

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
    else:
        path = os.fspath(source)
        if not os.path.exists(path) and _is_builtin(path):
            from .objects import builtin_object

            built = builtin_object(path)
            return load_mesh(built, units or built.metadata.get("units", "mm"))
        name = path
        vertices, faces = _read_file(path)
        units = units or "m"
    scale = unit_scale(units)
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

    mesh = trimesh.Trimesh(vertices * scale, faces, process=False, validate=False)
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
    n_degenerate = int(degenerate.sum())
    unique = np.zeros(len(f), dtype=bool)
    unique[trimesh.grouping.unique_rows(np.sort(f, axis=1))[0]] = True
    n_duplicate = int((keep & ~unique).sum())
    keep &= unique
    if not keep.any():
        raise MeshError(f"{name}: no faces left after removing degenerate and duplicate faces")
    mesh.update_faces(keep)
    mesh.remove_unreferenced_vertices()
    mesh.metadata.update({"name": str(name), "units": units})
    return LoadedMesh(mesh, units, str(name), merged, n_degenerate, n_duplicate)


def _is_builtin(name: str) -> bool:
    from .objects import builtin_names

    return name in builtin_names()


def _read_file(path: str):
    if not os.path.isfile(path):
        raise MeshError(f"{path}: no such file")
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in MESH_SUFFIXES:
        raise MeshError(
            f"{path}: unsupported file type {suffix!r}; expected one of {list(MESH_SUFFIXES)}"
        )
    try:
        loaded = trimesh.load(path, process=False)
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
