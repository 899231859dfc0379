"""What one depth camera sees of a mesh: a single-view point cloud by ray casting (open3d).

A pinhole camera at ``camera_position`` looks at ``target``; one ray per pixel is cast
against the mesh (``open3d.t.geometry.RaycastingScene``) and the first hit is the pixel's
point. Depth noise is Gaussian along each ray (a time-of-flight or stereo camera errs in
depth, not across the image), with a given standard deviation and seed; the same
arguments and seed give the same cloud, bit for bit. Hits more oblique than
``max_incidence`` (the angle between the ray and the surface normal) are dropped, as a
real sensor loses them.

Every length is in metres (the camera, its target and distance, the noise); the CLI
converts its options from the input's units.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import finite_point, positive_finite_float
from ..units import unit_scale
from .cloud import CloudSettings, CloudSurface, load_cloud, write_cloud
from .mesh import MeshSurface, load_mesh

__all__ = ["PartialView", "camera_position", "render_view"]


@dataclass(frozen=True)
class PartialView:
    """A rendered single-view cloud (SI units inside).

    Attributes
    ----------
    points : (n, 3) ndarray
        Noisy hit points, m.
    true_points : (n, 3) ndarray
        The same hits without noise, m.
    normals : (n, 3) ndarray
        Outward normals of the faces hit (what a camera does not measure; for evaluation).
    faces : (n,) int ndarray
        Index of the face each ray hit.
    camera : (3,) ndarray
        Camera position, m.
    target : (3,) ndarray
        Point looked at, m.
    units : str
        The mesh's input units.
    noise : float
        Depth noise standard deviation, m.
    seed : int
    source : str
    """

    points: np.ndarray
    true_points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    camera: np.ndarray
    target: np.ndarray
    units: str
    noise: float
    seed: int
    source: str

    @property
    def scale(self) -> float:
        return unit_scale(self.units)

    def to_cloud(self, settings: CloudSettings | None = None,
                 with_normals: bool = False) -> CloudSurface:
        """The view as a :class:`~softgrasp.surface.cloud.CloudSurface` (normals
        estimated unless ``with_normals``)."""
        return load_cloud(self.points / self.scale, self.units, settings,
                          normals=self.normals if with_normals else None)

    def save(self, path: str | os.PathLike, with_normals: bool = False) -> None:
        """Write the noisy points in the input's units (PLY, PCD, XYZ or PTS by suffix)."""
        write_cloud(path, self.points / self.scale, self.normals if with_normals else None)


def camera_position(center: ArrayLike, distance: float, azimuth_deg: float,
                    elevation_deg: float) -> np.ndarray:
    """A camera ``distance`` from ``center``, at an azimuth about +z (from +x toward +y)
    and an elevation above the xy-plane (degrees)."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    direction = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                          math.sin(el)])
    return np.asarray(center, dtype=float) + distance * direction


def render_view(
    source: Any,
    camera: ArrayLike | None = None,
    target: ArrayLike | None = None,
    units: str | None = None,
    *,
    azimuth: float = 30.0,
    elevation: float = 25.0,
    distance: float | None = None,
    noise: float = 0.0,
    seed: int = 0,
    resolution: tuple = (320, 240),
    fov_deg: float = 45.0,
    max_incidence_deg: float = 85.0,
) -> PartialView:
    """Render the cloud one pinhole camera sees of a mesh.

    Parameters
    ----------
    source : path, built-in name, trimesh.Trimesh or MeshSurface
    camera : (3,) array_like, optional
        Camera position, m. Default: ``distance`` from the target at ``azimuth`` and
        ``elevation`` (degrees; see :func:`camera_position`).
    target : (3,) array_like, optional
        Point looked at, m (default: the centre of the mesh's bounding box).
    units : {'m', 'cm', 'mm'}, optional
        Units of the mesh file (as :func:`softgrasp.surface.load_mesh`).
    distance : float, optional
        m; default 3 times the bounding box's half-diagonal.
    noise : float
        Standard deviation of the depth noise along each ray, m.
    seed : int
        Seed of the noise.
    resolution : (int, int)
        Image width and height in pixels.
    fov_deg : float
        Horizontal field of view.
    max_incidence_deg : float
        Hits whose ray meets the surface more obliquely than this are dropped.

    Returns
    -------
    PartialView

    Raises
    ------
    ValueError
        Bad camera, noise, resolution or angles, or a view that sees nothing.
    """
    loaded = source if isinstance(source, MeshSurface) else load_mesh(source, units)
    s = loaded.scale
    mesh = loaded.mesh
    lo, hi = mesh.bounds
    target_m = 0.5 * (lo + hi) if target is None else _vector("target", target)
    if camera is None:
        d = (3.0 * 0.5 * float(np.linalg.norm(hi - lo)) if distance is None
             else positive_finite_float("distance", distance))
        camera_m = camera_position(target_m, d, azimuth, elevation)
    else:
        camera_m = _vector("camera", camera)
    if noise is None or not (math.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise: must be a non-negative number, got {noise!r}")
    directions = _pixel_rays(camera_m, target_m, resolution, fov_deg)
    t, faces = _first_hits(mesh, camera_m, directions)
    ok = np.isfinite(t)
    normals = np.zeros_like(directions)
    normals[ok] = mesh.face_normals[faces[ok]]
    cos_incidence = -np.einsum("ij,ij->i", directions, normals)
    ok &= cos_incidence >= math.cos(math.radians(max_incidence_deg))
    if not ok.any():
        raise ValueError(f"camera: the view from {(camera_m / s).tolist()} {loaded.units} "
                         f"toward {(target_m / s).tolist()} sees no surface of "
                         f"{loaded.source}")
    directions, t, faces, normals = directions[ok], t[ok], faces[ok], normals[ok]
    true_points = camera_m + t[:, None] * directions
    depth_noise = np.random.default_rng(seed).normal(scale=noise, size=len(t))
    points = true_points + depth_noise[:, None] * directions
    return PartialView(points, true_points, normals, faces, camera_m, target_m,
                       loaded.units, float(noise), int(seed), loaded.source)


MAX_PIXELS = 16_000_000
"""Largest view, in pixels (4000 x 4000): about 1.6 GB of rays and hits."""


def _pixel_rays(camera: np.ndarray, target: np.ndarray, resolution, fov_deg: float):
    """(w·h, 3) unit directions of a pinhole camera's pixel rays, row by row."""
    width, height = (int(v) for v in resolution)
    if width < 2 or height < 2:
        raise ValueError(f"resolution: must be at least 2 x 2 pixels, got {resolution!r}")
    if width * height > MAX_PIXELS:
        raise ValueError(f"resolution: {width} x {height} pixels is more than the "
                         f"{MAX_PIXELS:,} a view may have (a ray per pixel takes about 100 "
                         f"bytes; this one would need {width * height * 100 / 2**30:.1f} GiB)")
    if not 0 < fov_deg < 180:
        raise ValueError(f"fov_deg: must lie in (0, 180), got {fov_deg!r}")
    forward = target - camera
    if not np.linalg.norm(forward) > 0:
        raise ValueError("camera: coincides with the target")
    forward /= np.linalg.norm(forward)
    up = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.99 else np.array([0.0, 1.0, 0.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    focal = 0.5 * width / math.tan(math.radians(fov_deg) / 2)
    u = (np.arange(width) + 0.5 - 0.5 * width) / focal
    v = (np.arange(height) + 0.5 - 0.5 * height) / focal
    uu, vv = np.meshgrid(u, v)
    directions = (forward + uu[..., None] * right + vv[..., None] * down).reshape(-1, 3)
    return directions / np.linalg.norm(directions, axis=1)[:, None]


def _first_hits(mesh, camera: np.ndarray, directions: np.ndarray):
    """Distance along each ray to the first face it hits (inf: none), and that face."""
    import open3d as o3d

    o3d_any: Any = o3d
    # Ray origins are relative to the camera so that float32 keeps its digits near 0.
    scene = o3d_any.t.geometry.RaycastingScene()
    scene.add_triangles(o3d_any.core.Tensor((mesh.vertices - camera).astype(np.float32)),
                        o3d_any.core.Tensor(mesh.faces.astype(np.uint32)))
    rays = np.hstack([np.zeros_like(directions), directions]).astype(np.float32)
    hit = scene.cast_rays(o3d_any.core.Tensor(rays))
    return (hit["t_hit"].numpy().astype(np.float64),
            hit["primitive_ids"].numpy().astype(np.int64))


def _vector(name, value) -> np.ndarray:
    return finite_point(name, value)
