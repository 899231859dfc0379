"""Point clouds as surfaces: reading (open3d), cleaning, normals, area weights, adjacency.

A cloud is turned into what the clustering needs of a surface (a
:class:`~softgrasp.surface.base.SurfaceGraph`), so the quadric decomposition, its
thresholds and its JSON are the same for clouds as for meshes.

Reading. ``.pcd``, ``.xyz``, ``.pts`` and face-less ``.ply`` files are clouds (read with
open3d); a ``.ply`` with faces stays a mesh (:func:`softgrasp.surface.load_surface`
decides from its header). The input's units are given (default m), coordinates are
converted to metres once, and outputs report lengths in the input's units.

Cleaning, in this order, each step recorded in :attr:`CloudSurface.steps`:

0. duplicate points merged (positions within :data:`DUPLICATE_TOL` of the extent);
1. statistical outlier removal (open3d): a point goes when its mean distance to its
   ``outlier_neighbors`` nearest points exceeds the cloud's mean of that by
   ``outlier_std`` standard deviations;
2. voxel down-sampling (open3d, optional): the points (and normals) in each voxel of side
   ``voxel_size`` are replaced by their mean;
3. normals: used from the file when present (normalised); otherwise estimated by local
   PCA over ``normal_neighbors`` points and oriented consistently with open3d's
   tangent-plane propagation (on a subsample of at most 20,000 points, whose orientation
   each point then copies from its nearest subsample point: open3d's propagation grows
   faster than linearly, 10 s at 160k points), and finally flipped as a whole to point
   away from the centroid (outward on a closed or a single-view surface).

The surface elements (tangent-plane Voronoi cells and their disc moments) are described
in :mod:`softgrasp.surface.cloud_elements`. The measured noise raises the default
decomposition threshold to at least ``(2 σ)²`` (:data:`NOISE_THRESHOLD_FACTOR`): below it
a correctly fitting region's error is noise alone and would stop every merge.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import trimesh
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from ..outputs import atomic_output
from ..parameters import check_parameters, parameter
from ..shapes import ELLIPSOID, ELLIPTIC_CYLINDER
from ..units import unit_scale
from .base import ObjectProperties, SurfaceGraph, normalising_frame
from .cloud_elements import (
    QUADRATURES,
    CloudError,
    PointMoments,
    estimate_normals,
    noise_estimate,
    open3d_quiet,
    tangent_voronoi_cells,
)
from .colliders import MeshCollider, PointCollider
from .mesh import mesh_mass_properties
from .reconstruct import RECONSTRUCTIONS, reconstruct_mesh

__all__ = ["CLOUD_ONLY_SUFFIXES", "CLOUD_SUFFIXES", "CloudError", "CloudSettings",
           "CloudSurface", "MIN_POINTS", "RECONSTRUCTIONS", "load_cloud", "segment_coverage",
           "write_cloud"]

CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz", ".pts")
CLOUD_ONLY_SUFFIXES = (".pcd", ".xyz", ".pts")
MIN_POINTS = 10
"""A quadric has 9 degrees of freedom: fewer points cannot determine one."""
NOISE_THRESHOLD_FACTOR = 2.0


@dataclass(frozen=True)
class CloudSettings:
    """How a point cloud is cleaned and turned into a surface (SI units)."""

    voxel_size: float | None = parameter(
        None, unit="length", minimum=0.0, optional=True,
        doc="side of the down-sampling voxels, m; None or 0: no down-sampling")
    outlier_neighbors: int = parameter(
        20, kind="int", minimum=0, doc="neighbours of the statistical outlier test; 0 "
        "disables it")
    outlier_std: float = parameter(
        3.0, minimum=0.0, strict=True, doc="standard deviations above the mean neighbour "
        "distance at which a point is an outlier")
    normal_neighbors: int = parameter(
        30, kind="int", minimum=3, doc="neighbours of the PCA normal estimate and of the "
        "orientation propagation")
    cell_neighbors: int = parameter(
        16, kind="int", minimum=3, doc="neighbours among which each point's tangent-plane "
        "Voronoi cell is cut")
    quadrature: str = parameter(
        "disc", kind="choice", choices=QUADRATURES, doc="each point's moments: a tangent "
        "disc of its cell's area, or the point alone")
    reconstruct: str = parameter(
        "none", kind="choice", choices=RECONSTRUCTIONS, doc="reconstruct a mesh (open3d) "
        "for the collision test and the contact patch; 'none' plans on the points and the "
        "fitted quadrics")
    poisson_depth: int = parameter(8, kind="int", minimum=1,
                                   doc="octree depth of the Poisson reconstruction")
    drop_nonfinite: bool = parameter(
        False, kind="bool", doc="drop points with NaN or infinite coordinates (depth images "
        "mark missing pixels so) instead of refusing the cloud")

    def __post_init__(self):
        check_parameters(self)


@dataclass(frozen=True, eq=False)
class CloudSurface:
    """A validated, cleaned point cloud in metres, with its surface elements.

    Attributes
    ----------
    points : (n, 3) ndarray
        Metres.
    normals : (n, 3) ndarray
        Unit normals, oriented outward as well as the data allows.
    area : (n,) ndarray
        Each point's share of the surface (its tangent-plane Voronoi cell), m².
    perimeter : (n,) ndarray
        Perimeter of each cell, m.
    edge_a, edge_b : (E,) int ndarrays
        Natural-neighbour pairs (``edge_a < edge_b``).
    edge_length : (E,) ndarray
        Border length the two cells share, m.
    units : str
    source : str
    normals_source : str
        ``"file"`` or ``"estimated"``.
    spacing : float
        Median distance from a point to its nearest neighbour, m.
    noise : float
        Estimated standard deviation of the points about the surface, m.
    steps : tuple of dict
        What was done on loading, in order (each with ``step`` and counts; lengths in the
        input's units).
    settings : CloudSettings
    reconstruction : trimesh.Trimesh or None
        The reconstructed mesh (metres, outward normals) when asked for, else None.
    points_read : int
        Points in the input before cleaning.
    """

    points: np.ndarray
    normals: np.ndarray
    area: np.ndarray
    perimeter: np.ndarray
    edge_a: np.ndarray
    edge_b: np.ndarray
    edge_length: np.ndarray
    units: str
    source: str
    normals_source: str
    spacing: float
    noise: float
    steps: tuple
    settings: CloudSettings
    reconstruction: trimesh.Trimesh | None = None
    points_read: int = 0
    extra: dict = field(default_factory=dict)

    element_name = "points"

    @property
    def scale(self) -> float:
        """Metres per input unit."""
        return unit_scale(self.units)

    @property
    def element_count(self) -> int:
        return len(self.points)

    @property
    def threshold_floor(self) -> float:
        """Smallest default decomposition threshold, ``(2 σ)²`` in m² (see module doc)."""
        return (NOISE_THRESHOLD_FACTOR * self.noise) ** 2

    @property
    def contact_mesh(self) -> trimesh.Trimesh | None:
        return self.reconstruction

    @property
    def seen_radius(self) -> float:
        """Patch points this close to an observed point count as seen, m."""
        return max(2.0 * self.spacing, 3.0 * self.noise)

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.points)

    def __len__(self) -> int:
        return len(self.points)

    def graph(self) -> SurfaceGraph:
        """The points as a :class:`SurfaceGraph` (tangent discs, natural neighbours)."""
        origin, scale = normalising_frame(self.points)
        local = (self.points - origin) / scale
        area = self.area / scale**2
        moments = PointMoments(local, self.normals, area, self.settings.quadrature)
        return SurfaceGraph(area, local, moments, self.perimeter / scale, self.edge_a,
                            self.edge_b, self.edge_length / scale, origin, scale)

    def element_points(self, elements: np.ndarray) -> np.ndarray:
        return self.points[elements]

    def element_corners(self) -> np.ndarray:
        return self.points[:, None, :]

    def element_normals(self) -> np.ndarray:
        return self.normals

    def collider(self) -> PointCollider | MeshCollider:
        """The points themselves, or the reconstructed mesh with each face labelled as
        its nearest point."""
        if self.reconstruction is None:
            return PointCollider(self.points)
        return MeshCollider(self.reconstruction)

    @property
    def may_be_unseen(self) -> bool:
        return True

    def seen_fraction(self, points: np.ndarray, weights: np.ndarray) -> float | None:
        """Share of ``weights`` at ``points`` within :attr:`seen_radius` of an observed
        point. On a single view the far side of a region is the quadric's
        extrapolation."""
        distance, _ = self.tree.query(points, distance_upper_bound=self.seen_radius)
        return float(weights[np.isfinite(distance)].sum() / weights.sum())

    def mass_properties(self, density: float, bodies: str = "main", mass: float | None = None,
                        center_of_mass: np.ndarray | None = None) -> ObjectProperties:
        """The reconstruction's, or uniform density over the points' convex hull."""
        from dataclasses import replace

        if self.reconstruction is not None:
            return mesh_mass_properties(self.reconstruction, density, bodies, mass,
                                        center_of_mass)
        with np.errstate(invalid="ignore", divide="ignore"):  # trimesh's 0/0 centroid
            try:
                hull = trimesh.convex.convex_hull(self.points)
            except Exception:  # qhull on a flat cloud: a sheet, with no volume to give
                hull = None
            flat = hull is None or not hull.volume > 0
        if flat:
            return _flat_cloud_properties(self.points, density, mass, center_of_mass)
        props = mesh_mass_properties(hull, density, "all", mass, center_of_mass)
        return replace(props,
                       center_source=props.center_source if center_of_mass is not None
                       else "convex_hull",
                       mass_source=props.mass_source if mass is not None else "convex_hull",
                       notes=("the points' convex hull stands in for the solid (an upper "
                              "bound on the volume: give the mass and centre if known)",))

    def summary(self) -> dict:
        """Plain data about the cloud, lengths in the input's units."""
        k = 1.0 / self.scale
        out = {
            "kind": "point_cloud",
            "source": self.source,
            "units": self.units,
            "points": int(len(self.points)),
            "points_read": int(self.points_read),
            "normals": self.normals_source,
            "spacing": float(self.spacing * k),
            "noise_estimate": float(self.noise * k),
            "surface_area": float(self.area.sum() * k * k),
            "steps": [dict(s) for s in self.steps],
            "reconstruction": self.settings.reconstruct,
        }
        if self.reconstruction is not None:
            out["reconstructed_faces"] = int(len(self.reconstruction.faces))
            out["reconstructed_vertices"] = int(len(self.reconstruction.vertices))
        return out

    def describe(self) -> str:
        steps = "; ".join(f"{st['step']}" + (f" -{st['removed']}" if "removed" in st else "")
                          for st in self.steps)
        return (f"{self.source}: {len(self.points)} of {self.points_read} points ({steps}); "
                f"noise ~{self.noise / self.scale:.3g} {self.units}")

    def region_fields(self, elements: np.ndarray, segment: Any) -> dict:
        return {"face_count": None, "point_count": int(len(elements)),
                "visible_fraction": segment_coverage(segment, self.points[elements])}

    def write_colored(self, path: str, colors: np.ndarray) -> None:
        write_cloud(path, self.points / self.scale, self.normals, np.asarray(colors)[:, :3])


# --------------------------------------------------------------------------------------
# Reading and cleaning
# --------------------------------------------------------------------------------------


def read_cloud_file(path: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (and the file's normals, or None) of a cloud file, in its own units."""
    if os.path.isdir(path):
        raise CloudError(f"{path}: is a folder; give a file in it")
    if not os.path.isfile(path):
        raise CloudError(f"{path}: no such file")
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in CLOUD_SUFFIXES:
        raise CloudError(f"{path}: unsupported point-cloud type {suffix!r}; expected one of "
                         f"{list(CLOUD_SUFFIXES)}")
    o3d = open3d_quiet()
    try:
        cloud = o3d.io.read_point_cloud(path, remove_nan_points=False,
                                        remove_infinite_points=False)
    except Exception as exc:  # open3d raises RuntimeError and others; name file and reason
        raise CloudError(f"{path}: could not be read as a point cloud "
                         f"({type(exc).__name__}: {exc})") from None
    points = np.asarray(cloud.points, dtype=np.float64)
    if len(points) == 0 and suffix in (".xyz", ".pts"):
        # open3d's .pts reader wants a count on the first line; plain columns are common.
        return _read_text_columns(path), None
    normals = np.asarray(cloud.normals, dtype=np.float64) if cloud.has_normals() else None
    return points, normals


def _read_text_columns(path: str) -> np.ndarray:
    try:
        with warnings.catch_warnings():  # an empty file is reported by the caller
            warnings.simplefilter("ignore", UserWarning)
            data = np.loadtxt(path, ndmin=2, comments="#")
    except ValueError as exc:
        raise CloudError(f"{path}: could not be read as columns of numbers ({exc})") from None
    if data.size == 0:
        return np.zeros((0, 3))
    if data.shape[1] < 3:
        raise CloudError(f"{path}: expected at least 3 columns (x y z), found {data.shape[1]}")
    return data[:, :3]


def _input_points(source, normals):
    """(name, points, normals) of a cloud file, an open3d cloud or an array."""
    if isinstance(source, str | os.PathLike):
        name = os.fspath(source)
        points, file_normals = read_cloud_file(name)
        return name, points, file_normals if normals is None else normals
    if type(source).__name__ == "PointCloud" and hasattr(source, "points"):
        if normals is None and source.has_normals():
            normals = np.asarray(source.normals, dtype=np.float64)
        return "<open3d cloud>", np.asarray(source.points, dtype=np.float64), normals
    return "<points>", np.asarray(source, dtype=np.float64), normals


def load_cloud(source: Any, units: str | None = None, settings: CloudSettings | None = None,
               normals: ArrayLike | None = None) -> CloudSurface:
    """Read, validate and clean a point cloud, and build its surface elements.

    Parameters
    ----------
    source : path, (n, 3) array or open3d.geometry.PointCloud
        A ``.ply`` (without faces), ``.pcd``, ``.xyz`` or ``.pts`` file, or points in
        memory (in ``units``).
    units : {'m', 'cm', 'mm'}, optional
        Units of the coordinates (default m).
    settings : CloudSettings, optional
        SI units (``voxel_size`` in metres).
    normals : (n, 3) array, optional
        Normals of in-memory points (a file's own normals are read from the file).

    Returns
    -------
    CloudSurface

    Raises
    ------
    CloudError
        Missing or unreadable file, no points, non-finite coordinates (unless
        ``settings.drop_nonfinite``), fewer than :data:`MIN_POINTS` points (before or
        after cleaning), or points that span no surface (all on one line or at one spot);
        the message names the source.
    """
    settings = settings or CloudSettings()
    units = units or "m"
    scale = unit_scale(units)
    name, points, normals = _input_points(source, normals)
    if points.ndim != 2 or points.shape[1] != 3:
        raise CloudError(f"{name}: points must have shape (n, 3), got {points.shape}")
    if normals is not None:
        normals = np.asarray(normals, dtype=np.float64)
        if normals.shape != points.shape:
            raise CloudError(f"{name}: normals have shape {normals.shape}, points "
                             f"{points.shape}")
    n_read = len(points)
    if n_read == 0:
        raise CloudError(f"{name}: the cloud has no points")
    steps: list = []
    points, normals = _finite_points(name, points, normals, settings, steps)
    points = points * scale
    normals = _usable_normals(normals, steps)
    _check_extent(name, points)
    points, normals = _merged_duplicates(points, normals, steps)
    cloud = _cleaned(name, points, normals, settings, units, steps)
    return _surface(name, cloud, normals is not None, settings, units, steps, n_read)


def _finite_points(name, points, normals, settings, steps):
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        if not settings.drop_nonfinite:
            raise CloudError(
                f"{name}: {int(bad.sum())} of {len(points)} points have non-finite "
                f"coordinates (first: point {first} = {points[first].tolist()}); pass "
                "drop_nonfinite=True (--drop-nonfinite) to drop them")
        points = points[~bad]
        normals = None if normals is None else normals[~bad]
        steps.append({"step": "drop_nonfinite", "removed": int(bad.sum()),
                      "remaining": int(len(points))})
    _check_count(name, len(points), "in the input")
    return points, normals


DUPLICATE_TOL = 1e-9
"""Points closer than this fraction of the cloud's extent are one point measured twice."""


def _merged_duplicates(points, normals, steps):
    """One point per position: a cloud saved several times over (or merged scans of one
    view) would otherwise give zero-area cells and thousands of regions."""
    extent = float(np.ptp(points, axis=0).max())
    keys = np.round((points - points.min(axis=0)) / (DUPLICATE_TOL * extent))
    first = np.sort(np.unique(keys, axis=0, return_index=True)[1])
    if len(first) == len(points):
        return points, normals
    steps.append({"step": "merge_duplicate_points", "removed": int(len(points) - len(first)),
                  "remaining": int(len(first))})
    return points[first], None if normals is None else normals[first]


def _usable_normals(normals, steps):
    if normals is None:
        return None
    length = np.linalg.norm(normals, axis=1)
    if not (np.isfinite(length).all() and (length > 0).all()):
        steps.append({"step": "file_normals_ignored",
                      "reason": "some normals are zero or non-finite"})
        return None
    return normals / length[:, None]


def _cleaned(name, points, normals, settings: CloudSettings, units: str, steps):
    """The open3d cloud after outlier removal and voxel down-sampling."""
    o3d = open3d_quiet()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if normals is not None:
        cloud.normals = o3d.utility.Vector3dVector(normals)
    if settings.outlier_neighbors > 0 and len(cloud.points) > settings.outlier_neighbors:
        before = len(cloud.points)
        cloud, _ = cloud.remove_statistical_outlier(settings.outlier_neighbors,
                                                    settings.outlier_std)
        steps.append({"step": "statistical_outlier_removal",
                      "neighbors": settings.outlier_neighbors,
                      "std_ratio": settings.outlier_std,
                      "removed": before - len(cloud.points), "remaining": len(cloud.points)})
        _check_count(name, len(cloud.points), "after outlier removal")
    if settings.voxel_size:
        before = len(cloud.points)
        voxel = settings.voxel_size / unit_scale(units)  # reported in the input's units
        cloud = cloud.voxel_down_sample(settings.voxel_size)
        steps.append({"step": "voxel_down_sample", "voxel_size": voxel,
                      "removed": before - len(cloud.points), "remaining": len(cloud.points)})
        _check_count(name, len(cloud.points), f"after voxel down-sampling "
                     f"(voxel_size {voxel:g} {units})")
    return cloud


def _surface(name, cloud, has_normals, settings, units, steps, n_read) -> CloudSurface:
    points = np.asarray(cloud.points, dtype=np.float64).copy()
    _check_extent(name, points)
    tree = cKDTree(points)
    if has_normals:
        normals = np.asarray(cloud.normals, dtype=np.float64).copy()
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        normals_source = "file"
    else:
        normals = estimate_normals(cloud, tree, settings.normal_neighbors)
        normals_source = "estimated"
        steps.append({"step": "estimate_normals", "neighbors": settings.normal_neighbors,
                      "orientation": "consistent tangent plane (open3d), outward"})
    k_noise = min(max(settings.normal_neighbors, 12), len(points) - 1)
    noise = noise_estimate(points, tree, normals, k_noise)
    k_cell = min(settings.cell_neighbors, len(points) - 1)
    area, perimeter, ea, eb, elen = tangent_voronoi_cells(points, normals, tree, k_cell)
    spacing = float(np.median(tree.query(points, k=2)[0][:, 1]))
    steps.append({"step": "surface_elements", "cell_neighbors": k_cell,
                  "quadrature": settings.quadrature, "edges": int(len(ea))})
    surface = CloudSurface(points, normals, area, perimeter, ea, eb, elen, units, str(name),
                           normals_source, spacing, noise, tuple(steps), settings, None,
                           n_read)
    if settings.reconstruct == "none":
        return surface
    from dataclasses import replace

    mesh, info = reconstruct_mesh(surface, settings.reconstruct, settings.poisson_depth)
    return replace(surface, reconstruction=mesh, steps=surface.steps + (info,))


def _check_count(name, n, when):
    if n < MIN_POINTS:
        raise CloudError(f"{name}: {n} points {when}; a quadric needs at least {MIN_POINTS}")


def _check_extent(name, points):
    """Refuse points that span no surface: one spot, or all on one line."""
    centred = points - points.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    size = float(sv[0])
    if not size > 0:
        raise CloudError(f"{name}: all {len(points)} points coincide")
    if sv[1] <= 1e-9 * size:
        raise CloudError(f"{name}: all {len(points)} points lie on one line; a surface "
                         "needs points spread in two directions")


# --------------------------------------------------------------------------------------
# Seen surface, files
# --------------------------------------------------------------------------------------


def segment_coverage(segment: Any, points: np.ndarray) -> float | None:
    """Fraction of a graspable quadric's surface that the region's points cover.

    An ellipsoid's points are mapped to the unit sphere through its canonical frame and
    counted in ``2 b²`` equal-area cells (``b`` bands of equal height, ``2 b`` sectors of
    longitude); an elliptic cylinder's in ``2 b`` sectors of angle about its axis. ``b``
    grows with the number of points (about 20 points per cell when the surface is covered
    uniformly), so a sparse but complete cloud still scores near 1. About 1 for a region
    seen from all sides, about 0.5 for one seen by a single camera; None for other types.

    Parameters
    ----------
    segment : softgrasp.segmentation.Segment
        Uses ``type``, ``center``, ``axes`` and ``semi_axes``.
    points : (n, 3) array
        The region's points, metres.
    """
    points = np.asarray(points, dtype=float)
    local = (points - segment.center) @ segment.axes.T
    n = len(points)
    if segment.type == ELLIPSOID:
        b = int(np.clip(math.sqrt(n / 40.0), 2, 24))
        y = local / segment.semi_axes
        y /= np.linalg.norm(y, axis=1)[:, None]
        # Bands of equal height in z have equal area on the sphere (Archimedes).
        band = np.clip(((y[:, 2] + 1) / 2 * b).astype(np.int64), 0, b - 1)
        sector = np.clip(((np.arctan2(y[:, 1], y[:, 0]) + np.pi) / (2 * np.pi) * 2 * b)
                         .astype(np.int64), 0, 2 * b - 1)
        return float(len(np.unique(band * 2 * b + sector)) / (2 * b * b))
    if segment.type == ELLIPTIC_CYLINDER:
        sectors = int(np.clip(n / 20.0, 4, 72))
        y = local[:, :2] / segment.semi_axes[:2]
        sector = np.clip(((np.arctan2(y[:, 1], y[:, 0]) + np.pi) / (2 * np.pi) * sectors)
                         .astype(np.int64), 0, sectors - 1)
        return float(len(np.unique(sector)) / sectors)
    return None


def _flat_cloud_properties(points: np.ndarray, density: float, mass: float | None,
                           center_of_mass: np.ndarray | None) -> ObjectProperties:
    center = points.mean(axis=0) if center_of_mass is None else np.asarray(center_of_mass)
    scale = float(np.max(np.linalg.norm(points - center, axis=1)))
    return ObjectProperties(
        center, "given" if center_of_mass is not None else "surface", 0.0,
        0.0 if mass is None else float(mass), density, scale,
        mass_source="given" if mass is not None else "none",
        notes=("the points lie in one plane: a sheet with no volume, so no mass (give the "
               "mass and centre if known)",))


def write_cloud(path: str | os.PathLike, points: ArrayLike, normals: ArrayLike | None = None,
                colors: ArrayLike | None = None) -> None:
    """Write points (and normals, RGB colours 0..1) to a PLY/PCD/XYZ/PTS file with open3d.

    Coordinates are written as given (convert to the output's units first).
    """
    o3d = open3d_quiet()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))
    if normals is not None:
        pcd.normals = o3d.utility.Vector3dVector(np.asarray(normals, float))
    if colors is not None:
        pcd.colors = o3d.utility.Vector3dVector(np.asarray(colors, float))
    with atomic_output(path) as tmp:
        if not o3d.io.write_point_cloud(tmp, pcd):
            raise ValueError(f"{path}: open3d could not write the cloud (unsupported suffix?)")
