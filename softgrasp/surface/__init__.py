"""The surface layer: every input (mesh, point cloud, built-in object) as one :class:`Surface`.

Below the quadric fit and the segmentation; see :mod:`softgrasp.surface.base` for the
protocol, :mod:`~softgrasp.surface.mesh` and :mod:`~softgrasp.surface.cloud` for its two
implementations, :func:`load_surface` for the one loader.
"""

from .base import (
    Collider,
    ObjectProperties,
    Surface,
    SurfaceError,
    SurfaceGraph,
    object_radius,
)
from .cloud import (
    CLOUD_SUFFIXES,
    MIN_POINTS,
    CloudError,
    CloudSettings,
    CloudSurface,
    load_cloud,
    segment_coverage,
    write_cloud,
)
from .colliders import MeshCollider, PointCollider
from .load import is_cloud_file, load_surface
from .mesh import MESH_SUFFIXES, MeshError, MeshSurface, load_mesh, mesh_mass_properties

__all__ = [
    "CLOUD_SUFFIXES",
    "MESH_SUFFIXES",
    "MIN_POINTS",
    "CloudError",
    "CloudSettings",
    "CloudSurface",
    "Collider",
    "MeshCollider",
    "MeshError",
    "MeshSurface",
    "ObjectProperties",
    "PointCollider",
    "Surface",
    "SurfaceError",
    "SurfaceGraph",
    "is_cloud_file",
    "load_cloud",
    "load_mesh",
    "load_surface",
    "mesh_mass_properties",
    "object_radius",
    "segment_coverage",
    "write_cloud",
]
