"""A triangle mesh through a point cloud (open3d), for the collision test and contact patches."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.spatial import cKDTree

from .cloud_elements import CloudError, open3d_quiet

if TYPE_CHECKING:
    import trimesh

__all__ = ["RECONSTRUCTIONS", "reconstruct_mesh"]

RECONSTRUCTIONS = ("none", "poisson", "ball_pivoting")


def reconstruct_mesh(cloud: Any, method: str = "poisson",
                     depth: int = 8) -> tuple[trimesh.Trimesh, dict]:
    """A triangle mesh through the cloud (open3d), in metres with outward normals.

    ``"poisson"``: screened Poisson at octree ``depth``; vertices of the lowest 5 % of
    support density are removed (Poisson closes holes with surface far from any point).
    ``"ball_pivoting"``: balls of 1, 2 and 4 times the point spacing.

    Returns
    -------
    mesh : trimesh.Trimesh
    info : dict
        The step as recorded in :attr:`CloudSurface.steps`.
    """
    import trimesh

    if method not in RECONSTRUCTIONS[1:]:
        raise ValueError(f"reconstruct: unknown method {method!r}; expected one of "
                         f"{list(RECONSTRUCTIONS[1:])}")
    o3d = open3d_quiet()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud.points))
    pcd.normals = o3d.utility.Vector3dVector(cloud.normals)
    if method == "poisson":
        mesh, density = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(
            pcd, depth=depth)
        density = np.asarray(density)
        if len(density):
            mesh.remove_vertices_by_mask(density < np.quantile(density, 0.05))
    else:
        radii = o3d.utility.DoubleVector([cloud.spacing * f for f in (1.0, 2.0, 4.0)])
        mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(pcd, radii)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.triangles, dtype=np.int64)
    if len(faces) == 0:
        raise CloudError(f"{cloud.source}: {method} reconstruction produced no faces")
    tm = trimesh.Trimesh(vertices, faces, process=True)
    tm.remove_unreferenced_vertices()
    # Outward: face normals should agree with the cloud's normals at the nearest points.
    _, nearest = cKDTree(cloud.points).query(tm.triangles_center)
    agree = np.einsum("ij,ij->i", tm.face_normals, cloud.normals[nearest])
    if np.sum(agree * tm.area_faces) < 0:
        tm.invert()
    info = {"step": f"reconstruct_{method}", "faces": int(len(tm.faces)),
            "vertices": int(len(tm.vertices)), "watertight": bool(tm.is_watertight)}
    if method == "poisson":
        info["depth"] = depth
    return tm, info

