"""One loader for every input: a path, a built-in name, a trimesh, points, or a surface."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from .base import Surface
from .cloud import CLOUD_ONLY_SUFFIXES, CloudError, CloudSettings, load_cloud
from .mesh import load_mesh

__all__ = ["is_cloud_file", "load_surface"]


def _ply_face_count(path: str) -> int:
    """Faces declared in a PLY header (0 when there is no face element)."""
    with open(path, "rb") as fh:
        if fh.readline().strip() != b"ply":
            raise CloudError(f"{path}: not a PLY file (no 'ply' magic line)")
        for _ in range(10_000):
            line = fh.readline()
            if not line:
                break
            words = line.split()
            if words[:1] == [b"end_header"]:
                break
            if len(words) == 3 and words[0] == b"element" and words[1] == b"face":
                return int(words[2])
    return 0


def is_cloud_file(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a point-cloud file (a PLY only when it declares no faces)."""
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix in CLOUD_ONLY_SUFFIXES:
        return True
    if suffix == ".ply" and os.path.isfile(path):
        return _ply_face_count(path) == 0
    return False


def load_surface(source: Any, units: str | None = None,
                 cloud_settings: CloudSettings | None = None) -> Surface:
    """The surface of any input, loaded once.

    Parameters
    ----------
    source : path, built-in object name, trimesh.Trimesh, (n, 3) array,
        open3d.geometry.PointCloud, or a Surface (returned as it is)
        Cloud files (``.pcd``, ``.xyz``, ``.pts``, a ``.ply`` without faces), arrays and
        open3d clouds give a :class:`~softgrasp.surface.cloud.CloudSurface`; everything
        else a :class:`~softgrasp.surface.mesh.MeshSurface`.
    units : {'m', 'cm', 'mm'}, optional
        Units of the input (default m; mm for the built-in objects).
    cloud_settings : CloudSettings, optional
        Used for clouds only.
    """
    if isinstance(source, Surface):
        return source
    if isinstance(source, np.ndarray) or type(source).__name__ == "PointCloud":
        return load_cloud(source, units, cloud_settings)
    if isinstance(source, str | os.PathLike) and is_cloud_file(source):
        return load_cloud(source, units, cloud_settings)
    return load_mesh(source, units)
