"""Point clouds as surfaces: reading (open3d), cleaning, normals, area weights, adjacency.

A cloud is turned into what the clustering needs of a surface (a
:class:`softgrasp.segmentation.SurfaceGraph`), so the quadric decomposition, its
thresholds and its JSON are the same for clouds as for meshes.

Reading. ``.pcd``, ``.xyz``, ``.pts`` and face-less ``.ply`` files are clouds (read with
open3d); a ``.ply`` with faces stays a mesh (:func:`load_surface` decides from its header).
Units are handled exactly as :mod:`softgrasp.mesh` does: the input's units are given
(default m), coordinates are converted to metres once, and outputs report lengths in the
input's units.

Cleaning, in this order, each step recorded in :attr:`LoadedCloud.steps`:

1. statistical outlier removal (open3d): a point goes when its mean distance to its
   ``outlier_neighbors`` nearest points exceeds the cloud's mean of that by
   ``outlier_std`` standard deviations;
2. voxel down-sampling (open3d, optional): the points (and normals) in each voxel of side
   ``voxel_size`` are replaced by their mean;
3. normals: used from the file when present (normalised); otherwise estimated by local
   PCA over ``normal_neighbors`` points and oriented consistently with open3d's
   tangent-plane propagation (on a subsample of at most ``ORIENT_SUBSAMPLE`` points, whose
   orientation each point then copies from its nearest subsample point: open3d's
   propagation grows faster than linearly, 10 s at 160k points), and finally flipped as a
   whole to point away from the centroid (outward on a closed or a single-view surface).

Area weights and adjacency: the tangent-plane Voronoi cell. Each point's neighbours are
projected onto its tangent plane and the point's Voronoi cell among them is cut out of a
disc of radius half the distance to its ``cell_neighbors``-th neighbour (which bounds the
cell of an interior point and caps a boundary point's). The cell's area is the point's
share of the surface, so the surface integrals of the Taubin fit do not depend on the
sampling density; its edges give the natural neighbours (the graph) and the border
length each pair shares; its perimeter is the element's perimeter. Neighbours on the
opposite side of a thin wall (oriented normals at more than ~105° apart) are not
neighbours.

Moments: each point stands for a flat disc of its cell's area in its tangent plane,
integrated by a 7-point rule exact to degree 5 (the moments need degree 4). The disc
gives every element the planar support of a mesh face: two discs across a crease do not
fit one quadric exactly, so crease-straddling merges are no longer ties and come late.
On noisy (0.1 mm) capped cylinders it kept 85-89 % of the side in the cylinder region
against 75-76 % for single points (``quadrature="point"``: ``M = w p pᵀ``,
``V = w ∇p ∇pᵀ`` about the point, the discrete Taubin sums, kept for comparison). Its
cost: a lone point whose residual exceeds ~2.4 σ may stay a region of its own (the merge
test bounds the smaller part's own distance to the union's quadric); on a 3000-point
ellipsoid 0.5 % of the points did.

Noise: the standard deviation of the points about the surface is estimated from local
quadratic fits (curvature does not bias it) and raises the default decomposition
threshold to at least ``(2 σ)²`` (:data:`NOISE_THRESHOLD_FACTOR`): below it a correctly
fitting region's error is noise alone and would stop every merge.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from .mesh import LoadedMesh, MeshError, load_mesh, unit_scale
from .moments import monomial_gradients, monomials

__all__ = [
    "CLOUD_SUFFIXES",
    "CloudError",
    "CloudOptions",
    "LoadedCloud",
    "MIN_POINTS",
    "cloud_graph",
    "export_colored_cloud",
    "is_cloud_file",
    "load_cloud",
    "load_surface",
    "plot_cloud_segmentation",
    "reconstruct_mesh",
    "segment_coverage",
    "write_cloud",
]

CLOUD_SUFFIXES = (".ply", ".pcd", ".xyz", ".pts")
CLOUD_ONLY_SUFFIXES = (".pcd", ".xyz", ".pts")
MIN_POINTS = 10
"""A quadric has 9 degrees of freedom: fewer points cannot determine one."""
ORIENT_SUBSAMPLE = 20_000
NOISE_THRESHOLD_FACTOR = 2.0
RECONSTRUCTIONS = ("none", "poisson", "ball_pivoting")
QUADRATURES = ("disc", "point")

# A disc rule exact to degree 5 (Stroud S2 5-1 shape): the centre with weight 1/4 and six
# points at radius sqrt(2/3) with weight 1/8 each, for a unit disc of unit total weight.
_DISC_RADIUS = math.sqrt(2.0 / 3.0)
_DISC_ANGLES = np.arange(6) * (np.pi / 3.0)
_DISC_UV = np.vstack([[0.0, 0.0], _DISC_RADIUS * np.c_[np.cos(_DISC_ANGLES),
                                                         np.sin(_DISC_ANGLES)]])
_DISC_WEIGHTS = np.r_[0.25, np.full(6, 0.125)]


class CloudError(MeshError):
    """A point cloud that cannot be used, with the source and the reason in the message."""


def _positive_int(name, value, minimum=1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class CloudOptions:
    """How a point cloud is cleaned and turned into a surface (lengths in input units).

    Attributes
    ----------
    voxel_size : float or None
        Side of the down-sampling voxels, in the input's units; None or 0: no
        down-sampling.
    outlier_neighbors : int
        Neighbours of the statistical outlier test; 0 disables it.
    outlier_std : float
        Standard deviations above the mean neighbour distance at which a point is an
        outlier.
    normal_neighbors : int
        Neighbours of the PCA normal estimate and of the orientation propagation.
    cell_neighbors : int
        Neighbours among which each point's tangent-plane Voronoi cell is cut.
    quadrature : {'disc', 'point'}
        Each point's moments: a tangent disc of its cell's area, or the point alone.
    reconstruct : {'none', 'poisson', 'ball_pivoting'}
        Reconstruct a mesh (open3d) for the planner's collision test and mesh contact
        patch; 'none' plans on the points and the fitted quadrics.
    poisson_depth : int
        Octree depth of the Poisson reconstruction.
    drop_nonfinite : bool
        Drop points with NaN or infinite coordinates (depth images mark missing pixels so)
        instead of refusing the cloud.
    """

    voxel_size: float | None = None
    outlier_neighbors: int = 20
    outlier_std: float = 3.0
    normal_neighbors: int = 30
    cell_neighbors: int = 16
    quadrature: str = "disc"
    reconstruct: str = "none"
    poisson_depth: int = 8
    drop_nonfinite: bool = False

    def __post_init__(self):
        v = self.voxel_size
        if v is not None and not (isinstance(v, (int, float, np.floating))
                                  and math.isfinite(v) and v >= 0):
            raise ValueError(f"voxel_size: must be a non-negative number, got {v!r}")
        _positive_int("outlier_neighbors", self.outlier_neighbors, 0)
        if not (math.isfinite(self.outlier_std) and self.outlier_std > 0):
            raise ValueError(f"outlier_std: must be a positive number, got {self.outlier_std!r}")
        _positive_int("normal_neighbors", self.normal_neighbors, 3)
        _positive_int("cell_neighbors", self.cell_neighbors, 3)
        _positive_int("poisson_depth", self.poisson_depth, 1)
        if self.quadrature not in QUADRATURES:
            raise ValueError(f"quadrature: unknown value {self.quadrature!r}; expected one "
                             f"of {list(QUADRATURES)}")
        if self.reconstruct not in RECONSTRUCTIONS:
            raise ValueError(f"reconstruct: unknown value {self.reconstruct!r}; expected one "
                             f"of {list(RECONSTRUCTIONS)}")


@dataclass(frozen=True, eq=False)
class LoadedCloud:
    """A validated, cleaned point cloud in metres, with its surface elements.

    Duck-types :class:`softgrasp.mesh.LoadedMesh` where the pipeline needs it (``units``,
    ``source``, ``scale``, ``mesh``, ``summary()``); ``element`` says that the
    decomposition's elements are points.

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
        What was done on loading, in order (each with ``step`` and counts).
    options : CloudOptions
    mesh : trimesh.Trimesh or None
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
    options: CloudOptions
    mesh: object = None
    points_read: int = 0
    extra: dict = field(default_factory=dict)

    element = "point"

    @property
    def scale(self) -> float:
        """Metres per input unit."""
        return unit_scale(self.units)

    @property
    def threshold_floor(self) -> float:
        """Smallest default decomposition threshold, ``(2 σ)²`` in m² (see module doc)."""
        return (NOISE_THRESHOLD_FACTOR * self.noise) ** 2

    def __len__(self) -> int:
        return len(self.points)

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
            "reconstruction": self.options.reconstruct,
        }
        if self.mesh is not None:
            out["reconstructed_faces"] = int(len(self.mesh.faces))
            out["reconstructed_vertices"] = int(len(self.mesh.vertices))
        return out


# --------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------


def _open3d():
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    return o3d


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


def is_cloud_file(path) -> bool:
    """Whether ``path`` names a point-cloud file (a PLY only when it declares no faces)."""
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix in CLOUD_ONLY_SUFFIXES:
        return True
    if suffix == ".ply" and os.path.isfile(path):
        return _ply_face_count(path) == 0
    return False


def load_surface(source, units: str | None = None, options: CloudOptions | None = None):
    """A mesh or a cloud, whichever ``source`` is.

    Parameters
    ----------
    source : path, built-in object name, trimesh.Trimesh, (n, 3) array,
        open3d.geometry.PointCloud, LoadedMesh or LoadedCloud
        Cloud files (``.pcd``, ``.xyz``, ``.pts``, a ``.ply`` without faces), arrays and
        open3d clouds give a :class:`LoadedCloud`; everything else goes to
        :func:`softgrasp.mesh.load_mesh`.
    units : {'m', 'cm', 'mm'}, optional
    options : CloudOptions, optional
        Used for clouds only.

    Returns
    -------
    LoadedMesh or LoadedCloud
    """
    if isinstance(source, (LoadedMesh, LoadedCloud)):
        return source
    if isinstance(source, np.ndarray) or type(source).__name__ == "PointCloud":
        return load_cloud(source, units, options)
    if isinstance(source, (str, os.PathLike)) and is_cloud_file(source):
        return load_cloud(source, units, options)
    return load_mesh(source, units)


def _read_cloud_file(path: str):
    if not os.path.isfile(path):
        raise CloudError(f"{path}: no such file")
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in CLOUD_SUFFIXES:
        raise CloudError(f"{path}: unsupported point-cloud type {suffix!r}; expected one of "
                         f"{list(CLOUD_SUFFIXES)}")
    o3d = _open3d()
    try:
        cloud = o3d.io.read_point_cloud(path, remove_nan_points=False,
                                        remove_infinite_points=False)
    except Exception as exc:  # open3d raises RuntimeError and others; name file and reason
        raise CloudError(f"{path}: could not be read as a point cloud "
                         f"({type(exc).__name__}: {exc})") from None
    points = np.asarray(cloud.points, dtype=np.float64)
    if len(points) == 0 and suffix in (".xyz", ".pts"):
        # open3d's .pts reader wants a count on the first line; plain columns are common.
        points = _read_text_columns(path)
        return points, None
    normals = np.asarray(cloud.normals, dtype=np.float64) if cloud.has_normals() else None
    return points, normals


def _read_text_columns(path: str) -> np.ndarray:
    try:
        data = np.loadtxt(path, ndmin=2, comments="#")
    except ValueError as exc:
        raise CloudError(f"{path}: could not be read as columns of numbers ({exc})") from None
    if data.size == 0:
        return np.zeros((0, 3))
    if data.shape[1] < 3:
        raise CloudError(f"{path}: expected at least 3 columns (x y z), found {data.shape[1]}")
    return data[:, :3]


def load_cloud(source, units: str | None = None, options: CloudOptions | None = None,
               normals=None) -> LoadedCloud:
    """Read, validate and clean a point cloud, and build its surface elements.

    Parameters
    ----------
    source : path, (n, 3) array or open3d.geometry.PointCloud
        A ``.ply`` (without faces), ``.pcd``, ``.xyz`` or ``.pts`` file, or points in
        memory (in ``units``).
    units : {'m', 'cm', 'mm'}, optional
        Units of the coordinates (default m).
    options : CloudOptions, optional
    normals : (n, 3) array, optional
        Normals of in-memory points (a file's own normals are read from the file).

    Returns
    -------
    LoadedCloud

    Raises
    ------
    CloudError
        Missing or unreadable file, no points, non-finite coordinates (unless
        ``options.drop_nonfinite``), fewer than :data:`MIN_POINTS` points (before or after
        cleaning), or points that span no surface (all on one line or at one spot); the
        message names the source.
    """
    options = options or CloudOptions()
    units = units or "m"
    scale = unit_scale(units)
    if isinstance(source, (str, os.PathLike)):
        name = os.fspath(source)
        points, file_normals = _read_cloud_file(name)
        if normals is None:
            normals = file_normals
    elif type(source).__name__ == "PointCloud" and hasattr(source, "points"):
        name = "<open3d cloud>"
        points = np.asarray(source.points, dtype=np.float64)
        if normals is None and source.has_normals():
            normals = np.asarray(source.normals, dtype=np.float64)
    else:
        name = "<points>"
        points = np.asarray(source, dtype=np.float64)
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
    steps = []
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        if not options.drop_nonfinite:
            raise CloudError(
                f"{name}: {int(bad.sum())} of {n_read} points have non-finite coordinates "
                f"(first: point {first} = {points[first].tolist()}); pass "
                "drop_nonfinite=True (--drop-nonfinite) to drop them")
        points = points[~bad]
        normals = None if normals is None else normals[~bad]
        steps.append({"step": "drop_nonfinite", "removed": int(bad.sum()),
                      "remaining": int(len(points))})
    _check_count(name, len(points), "in the input")
    points = points * scale
    if normals is not None:
        length = np.linalg.norm(normals, axis=1)
        if not (np.isfinite(length).all() and (length > 0).all()):
            steps.append({"step": "file_normals_ignored",
                          "reason": "some normals are zero or non-finite"})
            normals = None
        else:
            normals = normals / length[:, None]
    _check_extent(name, points)

    o3d = _open3d()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if normals is not None:
        cloud.normals = o3d.utility.Vector3dVector(normals)
    if options.outlier_neighbors > 0 and len(cloud.points) > options.outlier_neighbors:
        before = len(cloud.points)
        cloud, _ = cloud.remove_statistical_outlier(options.outlier_neighbors,
                                                    options.outlier_std)
        steps.append({"step": "statistical_outlier_removal",
                      "neighbors": options.outlier_neighbors, "std_ratio": options.outlier_std,
                      "removed": before - len(cloud.points), "remaining": len(cloud.points)})
        _check_count(name, len(cloud.points), "after outlier removal")
    if options.voxel_size:
        before = len(cloud.points)
        cloud = cloud.voxel_down_sample(options.voxel_size * scale)
        steps.append({"step": "voxel_down_sample", "voxel_size": options.voxel_size,
                      "removed": before - len(cloud.points), "remaining": len(cloud.points)})
        _check_count(name, len(cloud.points), f"after voxel down-sampling "
                     f"(voxel_size {options.voxel_size} {units})")
    points = np.asarray(cloud.points, dtype=np.float64).copy()
    _check_extent(name, points)
    tree = cKDTree(points)
    if normals is not None:
        normals = np.asarray(cloud.normals, dtype=np.float64).copy()
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        normals_source = "file"
    else:
        normals = _estimate_normals(cloud, tree, options.normal_neighbors)
        normals_source = "estimated"
        steps.append({"step": "estimate_normals", "neighbors": options.normal_neighbors,
                      "orientation": "consistent tangent plane (open3d), outward"})
    k_noise = min(max(options.normal_neighbors, 12), len(points) - 1)
    noise = _noise_estimate(points, tree, normals, k_noise)
    k_cell = min(options.cell_neighbors, len(points) - 1)
    area, perimeter, ea, eb, elen = tangent_voronoi_cells(points, normals, tree, k_cell)
    spacing = float(np.median(tree.query(points, k=2)[0][:, 1]))
    steps.append({"step": "surface_elements", "cell_neighbors": k_cell,
                  "quadrature": options.quadrature, "edges": int(len(ea))})
    loaded = LoadedCloud(points, normals, area, perimeter, ea, eb, elen, units, str(name),
                         normals_source, spacing, noise, tuple(steps), options, None, n_read)
    if options.reconstruct != "none":
        mesh, info = reconstruct_mesh(loaded, options.reconstruct, options.poisson_depth)
        loaded = _with_mesh(loaded, mesh, info)
    return loaded


def _with_mesh(loaded: LoadedCloud, mesh, info: dict) -> LoadedCloud:
    import dataclasses

    return dataclasses.replace(loaded, mesh=mesh, steps=loaded.steps + (info,))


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


def _estimate_normals(cloud, tree: cKDTree, k: int) -> np.ndarray:
    o3d = _open3d()
    points = np.asarray(cloud.points)
    k = min(k, len(points) - 1)
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(k))
    normals = np.asarray(cloud.normals, dtype=np.float64).copy()
    n = len(points)
    k_orient = min(k, 10)  # the propagation's graph; more only costs time
    if n <= ORIENT_SUBSAMPLE:
        cloud.orient_normals_consistent_tangent_plane(k_orient)
        normals = np.asarray(cloud.normals, dtype=np.float64).copy()
    else:
        # A fixed stride keeps it deterministic and spread over the whole cloud.
        pick = np.linspace(0, n - 1, ORIENT_SUBSAMPLE).astype(np.int64)
        sub = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[pick]))
        sub.normals = o3d.utility.Vector3dVector(normals[pick])
        sub.orient_normals_consistent_tangent_plane(k_orient)
        sub_normals = np.asarray(sub.normals)
        _, nearest = cKDTree(points[pick]).query(points, k=3)
        reference = sub_normals[nearest].sum(axis=1)
        flip = np.einsum("ij,ij->i", normals, reference) < 0
        normals[flip] *= -1
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    # One global sign: outward, judged from the centroid (open3d leaves it arbitrary).
    if np.einsum("ij,ij->", points - points.mean(axis=0), normals) < 0:
        normals = -normals
    return normals


def _noise_estimate(points, tree: cKDTree, normals, k: int) -> float:
    """Standard deviation about the surface, from local quadratic fits (metres)."""
    if k < 8:
        return 0.0
    n = len(points)
    pick = np.arange(n) if n <= 20_000 else np.linspace(0, n - 1, 20_000).astype(np.int64)
    _, idx = tree.query(points[pick], k=k)
    local = points[idx] - points[pick][:, None, :]
    nrm = normals[pick]
    t1, t2 = _tangent_bases(nrm)
    u = np.einsum("nkd,nd->nk", local, t1)
    v = np.einsum("nkd,nd->nk", local, t2)
    w = np.einsum("nkd,nd->nk", local, nrm)
    A = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=-1)  # (m, k, 6)
    scale = np.sqrt(np.mean(u * u + v * v, axis=1))[:, None]
    scale[scale == 0] = 1.0
    As = A / np.c_[scale**2, scale**2, scale**2, scale, scale, np.ones_like(scale)][:, None, :]
    AtA = np.einsum("nki,nkj->nij", As, As) + 1e-12 * np.eye(6)
    Atw = np.einsum("nki,nk->ni", As, w)
    try:
        coef = np.linalg.solve(AtA, Atw[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return 0.0
    rss = np.sum((w - np.einsum("nki,ni->nk", As, coef)) ** 2, axis=1)
    dof = k - 6
    # The median of chi²_dof / dof is about (1 - 2/(9 dof))³ (Wilson-Hilferty).
    median_ratio = (1 - 2 / (9 * dof)) ** 3
    return float(math.sqrt(max(np.median(rss / dof) / median_ratio, 0.0)))


# --------------------------------------------------------------------------------------
# Tangent-plane Voronoi cells
# --------------------------------------------------------------------------------------

_CIRCLE_SIDES = 32


@njit(cache=True)
def _cells(points, normals, rows, neighbors, radius, skip_dot):
    """Cells of the points ``rows`` (one row of ``neighbors`` and ``radius`` each)."""
    n, k = neighbors.shape
    area = np.zeros(n)
    perimeter = np.zeros(n)
    open_cell = np.zeros(n, dtype=np.bool_)
    out_j = np.full((n, k), -1, dtype=np.int64)
    out_len = np.zeros((n, k))
    cap = _CIRCLE_SIDES + 2 * k + 8
    px = np.empty(cap)
    py = np.empty(cap)
    plab = np.empty(cap, dtype=np.int64)
    qx = np.empty(cap)
    qy = np.empty(cap)
    qlab = np.empty(cap, dtype=np.int64)
    for i in range(n):
        pi = rows[i]
        nx, ny, nz = normals[pi, 0], normals[pi, 1], normals[pi, 2]
        # Tangent basis: t1 = n x e (e the axis least aligned with n), t2 = n x t1.
        ax, ay, az = abs(nx), abs(ny), abs(nz)
        if ax <= ay and ax <= az:
            ex, ey, ez = 1.0, 0.0, 0.0
        elif ay <= az:
            ex, ey, ez = 0.0, 1.0, 0.0
        else:
            ex, ey, ez = 0.0, 0.0, 1.0
        t1x, t1y, t1z = ny * ez - nz * ey, nz * ex - nx * ez, nx * ey - ny * ex
        s = np.sqrt(t1x * t1x + t1y * t1y + t1z * t1z)
        t1x, t1y, t1z = t1x / s, t1y / s, t1z / s
        t2x, t2y, t2z = ny * t1z - nz * t1y, nz * t1x - nx * t1z, nx * t1y - ny * t1x
        r = radius[i]
        m = _CIRCLE_SIDES
        for c in range(m):
            ang = 2.0 * np.pi * c / m
            px[c] = r * np.cos(ang)
            py[c] = r * np.sin(ang)
            plab[c] = -1
        for slot in range(k):
            j = neighbors[i, slot]
            if j == pi or j < 0:
                continue
            if nx * normals[j, 0] + ny * normals[j, 1] + nz * normals[j, 2] < skip_dot:
                continue
            dx = points[j, 0] - points[pi, 0]
            dy = points[j, 1] - points[pi, 1]
            dz = points[j, 2] - points[pi, 2]
            u = dx * t1x + dy * t1y + dz * t1z
            v = dx * t2x + dy * t2y + dz * t2z
            h = 0.5 * (u * u + v * v)
            if h <= 1e-24 * r * r + 1e-300:
                continue
            # Keep the part x·(u, v) <= h (Sutherland-Hodgman on one half-plane).
            cnt = 0
            for a in range(m):
                b = a + 1 if a + 1 < m else 0
                fa = px[a] * u + py[a] * v - h
                fb = px[b] * u + py[b] * v - h
                if fa <= 0.0:
                    qx[cnt] = px[a]
                    qy[cnt] = py[a]
                    qlab[cnt] = plab[a]
                    cnt += 1
                    if fb > 0.0:
                        t = fa / (fa - fb)
                        qx[cnt] = px[a] + t * (px[b] - px[a])
                        qy[cnt] = py[a] + t * (py[b] - py[a])
                        qlab[cnt] = slot  # the edge from here runs along the bisector
                        cnt += 1
                elif fb <= 0.0:
                    t = fa / (fa - fb)
                    qx[cnt] = px[a] + t * (px[b] - px[a])
                    qy[cnt] = py[a] + t * (py[b] - py[a])
                    qlab[cnt] = plab[a]
                    cnt += 1
            if cnt < 3:
                m = 0
                break
            for c in range(cnt):
                px[c] = qx[c]
                py[c] = qy[c]
                plab[c] = qlab[c]
            m = cnt
        acc = 0.0
        per = 0.0
        for a in range(m):
            b = a + 1 if a + 1 < m else 0
            acc += px[a] * py[b] - px[b] * py[a]
            length = np.sqrt((px[b] - px[a]) ** 2 + (py[b] - py[a]) ** 2)
            per += length
            lab = plab[a]
            if lab >= 0:
                out_j[i, lab] = neighbors[i, lab]
                out_len[i, lab] += length
            else:
                open_cell[i] = True
        area[i] = 0.5 * acc
        perimeter[i] = per
    return area, perimeter, out_j, out_len, open_cell


def tangent_voronoi_cells(points, normals, tree: cKDTree | None = None, k: int = 16):
    """Tangent-plane Voronoi cells: area, perimeter and natural-neighbour borders.

    Each cell is cut from a disc of radius 0.6 times the distance to the ``k``-th
    neighbour, which bounds interior cells (the summed area of a uniformly random or a
    voxel-regular sample of an ellipsoid is within 0.2 % of the true area at k = 16). A
    point on the cloud's boundary (a scan's silhouette, a hole: its projected neighbours
    leave an angular gap over 162°, which 16 uniformly random directions leave with
    probability 0.2 %) whose cell is still open is cut again from a disc of half the mean
    distance to its 6 nearest points, so that it counts for about the half cell it borders
    rather than for a wide disc.

    Parameters
    ----------
    points, normals : (n, 3) arrays
        Metres; unit normals (their sign matters only to tell the sides of thin walls).
    tree : scipy.spatial.cKDTree, optional
        Of ``points``.
    k : int
        Neighbours among which each cell is cut.

    Returns
    -------
    area, perimeter : (n,) arrays
        m² and m.
    edge_a, edge_b : (E,) int arrays
        Natural neighbours, ``edge_a < edge_b``, each pair once.
    edge_length : (E,) array
        Shared border, m (the mean of what the two cells report).
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    normals = np.ascontiguousarray(normals, dtype=np.float64)
    tree = tree or cKDTree(points)
    dist, idx = tree.query(points, k=k + 1)
    idx = idx.astype(np.int64)
    radius = 0.6 * dist[:, -1]
    radius[radius <= 0] = np.max(dist) or 1.0
    skip_dot = math.cos(math.radians(105.0))
    everyone = np.arange(len(points), dtype=np.int64)
    area, perimeter, out_j, out_len, open_cell = _cells(points, normals, everyone, idx,
                                                        radius, skip_dot)
    boundary = open_cell & (_largest_angular_gap(points, normals, idx) > 0.9 * np.pi)
    if boundary.any():
        sub = np.flatnonzero(boundary)
        near = 0.5 * dist[sub, 1:min(7, k + 1)].mean(axis=1)
        near[near <= 0] = radius[sub][near <= 0]
        a2, p2, j2, l2, _ = _cells(points, normals, sub, idx[sub], near, skip_dot)
        area[sub], perimeter[sub], out_j[sub], out_len[sub] = a2, p2, j2, l2
    rows = np.repeat(np.arange(len(points)), out_j.shape[1])
    cols = out_j.ravel()
    lengths = out_len.ravel()
    keep = (cols >= 0) & (lengths > 0)
    a, b, lengths = rows[keep], cols[keep], lengths[keep]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * len(points) + hi
    uniq, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    total = np.bincount(inverse, weights=lengths)
    border = total / counts
    edge_a = (uniq // len(points)).astype(np.int64)
    edge_b = (uniq % len(points)).astype(np.int64)
    return area, perimeter, edge_a, edge_b, border


def _tangent_bases(normals):
    t1 = np.cross(normals, np.eye(3)[np.argmin(np.abs(normals), axis=1)])
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(normals, t1)


def _largest_angular_gap(points, normals, neighbors, chunk: int = 50000):
    """Largest angle between consecutive neighbours around each point's normal (radians)."""
    out = np.empty(len(points))
    for start in range(0, len(points), chunk):
        sl = slice(start, min(start + chunk, len(points)))
        t1, t2 = _tangent_bases(normals[sl])
        d = points[neighbors[sl, 1:]] - points[sl, None, :]
        angle = np.sort(np.arctan2(np.einsum("nkd,nd->nk", d, t2),
                                   np.einsum("nkd,nd->nk", d, t1)), axis=1)
        gaps = np.diff(np.concatenate([angle, angle[:, :1] + 2 * np.pi], axis=1), axis=1)
        out[sl] = gaps.max(axis=1)
    return out


# --------------------------------------------------------------------------------------
# The surface graph of a cloud
# --------------------------------------------------------------------------------------


def point_moments(points, normals, area, quadrature: str = "disc", chunk: int = 20000):
    """Moments of each point's surface element about the point itself.

    Parameters
    ----------
    points, normals : (n, 3) arrays
        Any consistent length unit; unit normals.
    area : (n,) array
        Element areas (that unit squared).
    quadrature : {'disc', 'point'}
        ``"disc"``: a flat disc of that area in the tangent plane, integrated by a
        7-point rule exact to degree 5 (the moments need degree 4). ``"point"``:
        ``M = w p pᵀ`` and ``V = w ∇p ∇pᵀ`` at the point.

    Returns
    -------
    centroid : (n, 3) array
        The points (a disc's centroid is its centre).
    M, V : (n, 10, 10) arrays
    """
    points = np.asarray(points, dtype=np.float64)
    n = len(points)
    area = np.asarray(area, dtype=np.float64)
    M = np.zeros((n, 10, 10))
    V = np.zeros((n, 10, 10))
    if quadrature == "point":
        M[:, 9, 9] = area
        for d in (6, 7, 8):
            V[:, d, d] = area
        return points.copy(), M, V
    t1, t2 = _tangent_bases(np.asarray(normals, dtype=np.float64))
    rho = np.sqrt(area / np.pi)
    for start in range(0, n, chunk):
        sl = slice(start, min(start + chunk, n))
        q = rho[sl, None, None] * (_DISC_UV[None, :, 0, None] * t1[sl, None, :]
                                   + _DISC_UV[None, :, 1, None] * t2[sl, None, :])  # (f,7,3)
        root_w = np.sqrt(_DISC_WEIGHTS[None, :] * area[sl, None])
        p = monomials(q) * root_w[:, :, None]
        M[sl] = np.matmul(p.transpose(0, 2, 1), p)
        g = (monomial_gradients(q) * root_w[:, :, None, None]).reshape(len(q), -1, 10)
        V[sl] = np.matmul(g.transpose(0, 2, 1), g)
    return points.copy(), M, V


def cloud_graph(cloud: LoadedCloud):
    """The points of a cloud as a :class:`softgrasp.segmentation.SurfaceGraph`."""
    from .segmentation import SurfaceGraph, normalising_frame

    origin, scale = normalising_frame(cloud.points)
    local = (cloud.points - origin) / scale
    area = cloud.area / scale**2
    centroid, M, V = point_moments(local, cloud.normals, area, cloud.options.quadrature)
    return SurfaceGraph(area, centroid, M, V, cloud.perimeter / scale, cloud.edge_a,
                        cloud.edge_b, cloud.edge_length / scale, origin, scale)


# --------------------------------------------------------------------------------------
# Mesh reconstruction
# --------------------------------------------------------------------------------------


def reconstruct_mesh(cloud: LoadedCloud, method: str = "poisson", depth: int = 8):
    """A triangle mesh through the cloud (open3d), in metres with outward normals.

    ``"poisson"``: screened Poisson at octree ``depth``; vertices of the lowest 5 % of
    support density are removed (Poisson closes holes with surface far from any point).
    ``"ball_pivoting"``: balls of 1, 2 and 4 times the point spacing.

    Returns
    -------
    mesh : trimesh.Trimesh
    info : dict
        The step as recorded in :attr:`LoadedCloud.steps`.
    """
    import trimesh

    if method not in RECONSTRUCTIONS[1:]:
        raise ValueError(f"reconstruct: unknown method {method!r}; expected one of "
                         f"{list(RECONSTRUCTIONS[1:])}")
    o3d = _open3d()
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


# --------------------------------------------------------------------------------------
# Seen surface
# --------------------------------------------------------------------------------------


def segment_coverage(segment, points: np.ndarray) -> float | None:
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
    points : (n, 3) array
        The region's points, metres.
    """
    points = np.asarray(points, dtype=float)
    local = (points - segment.center) @ segment.axes.T
    n = len(points)
    if segment.type == "ellipsoid":
        b = int(np.clip(math.sqrt(n / 40.0), 2, 24))
        y = local / segment.semi_axes
        y /= np.linalg.norm(y, axis=1)[:, None]
        # Bands of equal height in z have equal area on the sphere (Archimedes).
        band = np.clip(((y[:, 2] + 1) / 2 * b).astype(np.int64), 0, b - 1)
        sector = np.clip(((np.arctan2(y[:, 1], y[:, 0]) + np.pi) / (2 * np.pi) * 2 * b)
                         .astype(np.int64), 0, 2 * b - 1)
        return float(len(np.unique(band * 2 * b + sector)) / (2 * b * b))
    if segment.type == "elliptic_cylinder":
        sectors = int(np.clip(n / 20.0, 4, 72))
        y = local[:, :2] / segment.semi_axes[:2]
        sector = np.clip(((np.arctan2(y[:, 1], y[:, 0]) + np.pi) / (2 * np.pi) * sectors)
                         .astype(np.int64), 0, sectors - 1)
        return float(len(np.unique(sector)) / sectors)
    return None


# --------------------------------------------------------------------------------------
# Files and figures
# --------------------------------------------------------------------------------------


def write_cloud(path, points, normals=None, colors=None) -> None:
    """Write points (and normals, RGB colours 0..1) to a PLY/PCD/XYZ/PTS file with open3d.

    Coordinates are written as given (convert to the output's units first).
    """
    o3d = _open3d()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))
    if normals is not None:
        pcd.normals = o3d.utility.Vector3dVector(np.asarray(normals, float))
    if colors is not None:
        pcd.colors = o3d.utility.Vector3dVector(np.asarray(colors, float))
    if not o3d.io.write_point_cloud(os.fspath(path), pcd):
        raise ValueError(f"{path}: open3d could not write the cloud (unsupported suffix?)")


def export_colored_cloud(result, path) -> None:
    """Write a cloud decomposition's points coloured by region (input units)."""
    from .viz import segment_colors

    loaded = result.loaded
    colors = segment_colors(result)[result.face_labels][:, :3]
    write_cloud(path, loaded.points / loaded.scale, loaded.normals, colors)


def plot_cloud_segmentation(result, path: str, title: str | None = None,
                            max_legend: int = 8, max_points: int = 20000) -> None:
    """Scatter the points coloured by region (see :func:`softgrasp.viz.plot_segmentation`)."""
    from .viz import plot_segmentation

    plot_segmentation(result, path, title, max_legend, max_points)
