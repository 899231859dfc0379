"""Hierarchical decomposition of a mesh into quadric surface regions.

Greedy face clustering after Garland et al. (2001): every face starts as a cluster; the
merge of two adjacent clusters whose union fits a quadric best (smallest Taubin error,
paper Sec. IV-B) is done first, its costs to the neighbours are renewed, and merging
stops when the cheapest merge's error exceeds the threshold. The sequence of merges is a
binary tree; because the greedy order does not depend on the threshold, the segmentation
at any smaller threshold is a prefix of it, read off without recomputing
(:meth:`Segmentation.at`).

A merge's error is the larger of the union's fit error and the smaller part's mean
squared distance to the union's quadric, so a large region cannot dilute a strip of a
neighbouring surface into its mean. Errors below a floor (``tie_tolerance``, relative to
the object's size) tie; among ties the smallest, most compact union goes first, which
keeps regions from growing ragged and the hierarchy balanced. ``docs/decomposition.md``
gives the reasons and the tests behind each choice.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import trimesh

from . import _kernels
from ._validation import positive_finite_float
from .mesh import LoadedMesh
from .moments import triangle_moments
from .quadric import (
    ELLIPSOID,
    ELLIPTIC_CYLINDER,
    PLANE,
    PLANE_TYPE,
    RANK_TOL,
    QuadricShape,
    _plane_frame,
    classify_quadric,
    fit_moments,
    principal_curvatures_at_tips,
    transform_coefficients,
)

DEFAULT_RELATIVE_THRESHOLD = 5e-3
"""Default threshold as an RMS distance relative to the object's half-diagonal."""
ERROR_FLOOR = 1e-12
"""Fit errors below this (normalised units², i.e. 1e-6 of the half-diagonal) are ties."""


@dataclass(frozen=True)
class DecompositionParams:
    """Parameters of :func:`decompose`.

    Attributes
    ----------
    threshold : float or None
        Largest fit error (mean squared distance, in the input's units squared) of a merge.
        None: ``(5e-3 · half-diagonal)²``.
    shape_weight : float
        Weight of the compactness term that orders tied merges (0 disables it).
    tie_tolerance : float
        Merges whose RMS error is below this fraction of the object's half-diagonal count
        as equally good (they fit to within the mesh's own faceting); among them the
        smallest, most compact union goes first. Independent of the threshold, so the
        merge tree serves every threshold.
    plane_ratio : float
        A region is a plane when the best plane's error is within this factor of the
        best quadric's.
    flat_tol : float
        Flatness tolerance of the canonical form (see
        :func:`softgrasp.quadric.classify_quadric`).
    rank_tol : float
        Rank test that rejects plane-pair fits.
    """

    threshold: float | None = None
    shape_weight: float = 1.0
    tie_tolerance: float = 1e-3
    plane_ratio: float = 2.0
    flat_tol: float = 0.005
    rank_tol: float = RANK_TOL

    def __post_init__(self):
        t = self.threshold
        if t is not None and not (np.isfinite(t) and t > 0):
            raise ValueError(f"threshold: must be a positive number, got {t!r}")
        for name in ("shape_weight", "tie_tolerance", "plane_ratio", "flat_tol", "rank_tol"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: must be a non-negative number, got {v!r}")


@dataclass(frozen=True)
class Segment:
    """One quadric region. Lengths in metres (the internal unit).

    Attributes
    ----------
    id : int
        Index in :attr:`Segmentation.segments` (regions sorted by area, largest first).
    type : str
        ``"ellipsoid"``, ``"elliptic_cylinder"``, ``"plane"`` or another quadric type
        (see :class:`softgrasp.quadric.QuadricShape`).
    center : (3,) array
    axes : (3, 3) array
        Rows are unit vectors, right-handed, sorted by semi-axis (shortest first); a
        cylinder's generatrix last, a plane's normal first.
    semi_axes : (3,) array
        NaN where undefined (a cylinder's generatrix, planes, paraboloids).
    tip_curvatures : (3, 2) array
        Principal curvatures (1/m) at the tips of each axis; NaN where there is no tip.
    area : float
        m².
    fit_error : float
        Taubin error of the region's fit: a mean squared distance, m².
    plane_error : float
        Mean squared distance to the best plane, m².
    face_count : int
    faces : (face_count,) int array
        Indices into the mesh's faces.
    coefficients : (10,) array
        Quadric coefficients in world coordinates (metres), unit norm, order of Eq. 1.
    extent : (3,) array
        Length of the region along each axis, m (for a cylinder the last entry is the
        length l between its end faces).
    element : str
        ``"face"`` for a mesh; ``"point"`` for a point cloud, whose regions are sets of
        points: ``faces`` then holds point indices and ``face_count`` the point count.
    """

    id: int
    type: str
    center: np.ndarray
    axes: np.ndarray
    semi_axes: np.ndarray
    tip_curvatures: np.ndarray
    area: float
    fit_error: float
    plane_error: float
    face_count: int
    faces: np.ndarray
    coefficients: np.ndarray
    extent: np.ndarray
    element: str = "face"

    @property
    def is_graspable_type(self) -> bool:
        return self.type in (ELLIPSOID, ELLIPTIC_CYLINDER)


@dataclass(frozen=True)
class MergeTree:
    """The full merge sequence, enough to cut the hierarchy at any smaller threshold.

    Merge ``k`` joins nodes ``left[k]`` and ``right[k]`` into node ``n_faces + k``; faces
    are nodes ``0..n_faces-1``. ``error[k]`` is the fit error (m²) of the merged cluster.
    Node moments are kept (normalised frame) so any node's fit is immediate.
    """

    n_faces: int
    left: np.ndarray
    right: np.ndarray
    error: np.ndarray
    threshold: float
    origin: np.ndarray = field(repr=False)
    scale: float = field(repr=False)
    node_area: np.ndarray = field(repr=False)
    node_centroid: np.ndarray = field(repr=False)
    node_M: np.ndarray = field(repr=False)
    node_V: np.ndarray = field(repr=False)

    def n_merges_at(self, threshold: float) -> int:
        """Number of merges the greedy process makes with this threshold (m²)."""
        if threshold > self.threshold * (1 + 1e-12):
            raise ValueError(
                f"threshold: {threshold!r} exceeds the threshold the tree was built with "
                f"({self.threshold!r}); decompose again with the larger one"
            )
        over = np.flatnonzero(self.error > threshold)
        return int(over[0]) if len(over) else len(self.error)

    def face_roots(self, n_merges: int) -> np.ndarray:
        """Root node of every face after the first ``n_merges`` merges."""
        n = self.n_faces
        parent = np.arange(n + n_merges)
        new = np.arange(n, n + n_merges)
        parent[self.left[:n_merges]] = new
        parent[self.right[:n_merges]] = new
        while True:
            nxt = parent[parent]
            if np.array_equal(nxt, parent):
                break
            parent = nxt
        return parent[:n]


@dataclass(frozen=True)
class Segmentation:
    """Result of :func:`decompose`.

    Attributes
    ----------
    loaded : LoadedMesh
    segments : list of Segment
        Sorted by area, largest first.
    face_labels : (F,) int array
        Segment id of every face.
    threshold : float
        Threshold used, m².
    params : DecompositionParams
    tree : MergeTree
    """

    loaded: LoadedMesh
    segments: list
    face_labels: np.ndarray
    threshold: float
    params: DecompositionParams
    tree: MergeTree

    @property
    def mesh(self) -> trimesh.Trimesh:
        return self.loaded.mesh

    def at(self, threshold: float) -> Segmentation:
        """The segmentation at another threshold (input units²), read from the merge tree.

        :func:`decompose` keeps the whole hierarchy, so any threshold, finer or coarser,
        gives exactly what decomposing again with it would, without recomputing.
        """
        t = positive_finite_float("threshold", threshold) * self.loaded.scale**2
        return _segments_from_tree(self.loaded, self.tree, t, self.params)

    def by_type(self, kind: str) -> list:
        return [s for s in self.segments if s.type == kind]


def dual_edges(mesh: trimesh.Trimesh):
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


@dataclass(frozen=True)
class SurfaceGraph:
    """What the clustering needs of a surface: elements with exact moments, and adjacency.

    Elements are a mesh's faces, or a point cloud's area-weighted points; everything is in
    a normalised frame ``x_norm = (x − origin) / scale`` (metres for origin and scale).

    Attributes
    ----------
    area : (n,) array
        Element areas (normalised units²).
    centroid : (n, 3) array
    M, V : (n, 10, 10) arrays
        Each element's moments about its own centroid (see :mod:`softgrasp.moments`).
    perimeter : (n,) array
        Element boundary lengths, for the compactness tie-break.
    edge_a, edge_b : (E,) int arrays
        Adjacent element pairs.
    edge_length : (E,) array
        Length of the boundary each pair shares (normalised units).
    origin : (3,) array
    scale : float
    """

    area: np.ndarray
    centroid: np.ndarray
    M: np.ndarray
    V: np.ndarray
    perimeter: np.ndarray
    edge_a: np.ndarray
    edge_b: np.ndarray
    edge_length: np.ndarray
    origin: np.ndarray
    scale: float

    def __len__(self) -> int:
        return len(self.area)


def normalising_frame(points: np.ndarray):
    """Bounding-box centre and half-diagonal (the frame every kernel works in)."""
    origin = 0.5 * (points.min(axis=0) + points.max(axis=0))
    scale = 0.5 * float(np.linalg.norm(np.ptp(points, axis=0)))
    if not scale > 0:
        raise ValueError(f"mesh: all vertices coincide (size {scale!r})")
    return origin, scale


def mesh_graph(mesh: trimesh.Trimesh) -> SurfaceGraph:
    """The faces of a mesh (metres) as a :class:`SurfaceGraph`."""
    origin, scale = normalising_frame(mesh.vertices)
    tri = (mesh.vertices[mesh.faces] - origin) / scale
    area, centroid, M, V = triangle_moments(tri)
    fa, fb, elen = dual_edges(mesh)
    perimeter = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).sum(axis=1)
    return SurfaceGraph(area, centroid, M, V, perimeter, fa.astype(np.int64),
                        fb.astype(np.int64), elen / scale, origin, scale)


def build_merge_tree(
    graph: SurfaceGraph,
    threshold: float,
    params: DecompositionParams,
    progress: bool = False,
    noise: float = 0.0,
) -> MergeTree:
    """Run the greedy clustering over a surface graph up to ``threshold`` (m²).

    ``noise`` is the data's measurement noise (an RMS distance in metres, 0 for meshes):
    a merge error (a mean squared distance) below its square ties as well: any cluster of
    noisy points fits that badly, and nothing distinguishes such merges.
    """
    origin, scale = graph.origin, graph.scale
    n = len(graph)
    area, centroid, M, V = graph.area, graph.centroid, graph.M, graph.V
    fa, fb, elen = graph.edge_a, graph.edge_b, graph.edge_length
    face_perimeter = graph.perimeter

    n_nodes = 2 * n
    node_area = np.zeros(n_nodes)
    node_centroid = np.zeros((n_nodes, 3))
    node_M = np.zeros((n_nodes, 10, 10))
    node_V = np.zeros((n_nodes, 10, 10))
    perimeter = np.zeros(n_nodes)
    alive = np.zeros(n_nodes, dtype=np.bool_)
    node_area[:n], node_centroid[:n], node_M[:n], node_V[:n] = area, centroid, M, V
    perimeter[:n] = face_perimeter
    alive[:n] = True
    t_norm = threshold / scale**2
    # Normalised units: the half-diagonal is 1. Below the noise variance, errors are all
    # alike: as ties they merge small-first, which keeps a noisy cloud's hierarchy balanced
    # (40k points with 0.1 mm noise: 4.8 s instead of 20 s, the same regions). A floor of
    # (2σ)² was faster still but blurred sharp rims: crease-straddling clusters then tie.
    floor = max(ERROR_FLOOR, params.tie_tolerance**2, (noise / scale) ** 2)
    args = (floor, params.shape_weight, params.rank_tol)
    capacity = 2 * len(fa) + 64
    heap = _empty_queue(capacity)
    pool = (np.empty(6 * len(fa) + 64, dtype=np.int64), np.empty(6 * len(fa) + 64))
    start = np.zeros(2 * n, dtype=np.int64)
    count = np.zeros(2 * n, dtype=np.int64)
    parent = np.arange(2 * n, dtype=np.int64)
    stamp = np.full(2 * n, -1, dtype=np.int64)
    slot = np.zeros(2 * n, dtype=np.int64)
    pool_size, size = _kernels.init_state(
        n, fa.astype(np.int64), fb.astype(np.int64), elen, node_area, perimeter,
        floor, params.shape_weight, *heap, *pool, start, count,
    )
    left = np.zeros(max(n - 1, 0), dtype=np.int64)
    right = np.zeros_like(left)
    error = np.zeros(len(left))
    counters = np.array([0, 0, size, pool_size], dtype=np.int64)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(left), desc="clustering faces", unit="merge", leave=False)
    while True:
        status = _kernels.run(
            *heap, *pool, start, count, parent, stamp, slot,
            n, node_area, node_centroid, node_M, node_V, perimeter, alive,
            left, right, error, counters, t_norm, *args, 5000,
        )
        if bar is not None:
            bar.update(int(counters[0]) - bar.n)
        if status == _kernels.RUN_FINISHED:
            break
        if status == _kernels.RUN_QUEUE_FULL:
            heap = _grow(heap, int(counters[2]))
        elif status == _kernels.RUN_POOL_FULL:
            pool = _grow(pool, int(counters[3]))
    if bar is not None:
        bar.close()
    k = int(counters[0])
    used = n + k
    return MergeTree(
        n_faces=n,
        left=left[:k].copy(),
        right=right[:k].copy(),
        error=error[:k] * scale**2,
        threshold=threshold,
        origin=origin,
        scale=scale,
        node_area=node_area[:used],
        node_centroid=node_centroid[:used],
        node_M=node_M[:used],
        node_V=node_V[:used],
    )


def _empty_queue(capacity: int):
    return (np.empty(capacity), np.empty(capacity), np.empty(capacity),
            np.empty(capacity, dtype=np.int64), np.empty(capacity, dtype=np.int64))


def _grow(arrays, used: int):
    """Twice the capacity, keeping the first ``used`` entries of each array."""
    grown = tuple(np.empty(2 * len(a), dtype=a.dtype) for a in arrays)
    for old, new in zip(arrays, grown, strict=True):
        new[:used] = old[:used]
    return grown


def decompose(
    source,
    units: str | None = None,
    threshold: float | None = None,
    params: DecompositionParams | None = None,
    progress: bool = False,
) -> Segmentation:
    """Decompose a mesh or a point cloud into quadric regions.

    Parameters
    ----------
    source : path, built-in object name, trimesh.Trimesh, LoadedMesh or a point cloud
        A point cloud is a cloud file, an (n, 3) array or a
        :class:`softgrasp.pointcloud.LoadedCloud` (see
        :func:`softgrasp.pointcloud.load_surface`); its elements are points, not faces.
    units : {'m', 'cm', 'mm'}, optional
        Units of the input (see :func:`softgrasp.mesh.load_mesh`).
    threshold : float, optional
        Largest fit error of a merge, as a mean squared distance in the input's units
        squared; overrides ``params.threshold``. For a cloud the default is at least
        ``(2 σ)²`` with σ its estimated noise (a region's error is never below σ²).
    params : DecompositionParams, optional
    progress : bool
        Show a progress bar while clustering.

    Returns
    -------
    Segmentation
    """
    loaded = _load_surface(source, units)
    params = params or DecompositionParams()
    if threshold is not None:
        threshold = positive_finite_float("threshold", threshold)
        params = dataclasses.replace(params, threshold=threshold)
    cloud = _is_cloud(loaded)
    vertices = loaded.points if cloud else loaded.mesh.vertices
    if params.threshold is None:
        half_diagonal = 0.5 * float(np.linalg.norm(np.ptp(vertices, axis=0)))
        t = (DEFAULT_RELATIVE_THRESHOLD * half_diagonal) ** 2
        if cloud:
            t = max(t, loaded.threshold_floor)
    else:
        t = params.threshold * loaded.scale**2
    if cloud:
        from .pointcloud import cloud_graph

        graph = cloud_graph(loaded)
    else:
        graph = mesh_graph(loaded.mesh)
    # The whole hierarchy, not just up to t: merges past the threshold are few (at most
    # one per region) and cheap, and any coarser threshold can then be read with .at().
    noise = float(getattr(loaded, "noise", 0.0) or 0.0)
    tree = build_merge_tree(graph, np.inf, params, progress=progress, noise=noise)
    return _segments_from_tree(loaded, tree, t, params)


def _load_surface(source, units):
    if isinstance(source, LoadedMesh) or _is_cloud(source):
        return source
    from .pointcloud import load_surface  # a cloud file or array, else load_mesh

    return load_surface(source, units)


def _is_cloud(loaded) -> bool:
    """Whether the elements are points (a softgrasp.pointcloud.LoadedCloud), not faces."""
    return getattr(loaded, "element", "face") == "point"


def _element_points(loaded, elements: np.ndarray) -> np.ndarray:
    """The points of a region: its faces' vertices on a mesh, its points on a cloud."""
    if _is_cloud(loaded):
        return loaded.points[elements]
    mesh = loaded.mesh
    return mesh.vertices[np.unique(mesh.faces[elements])]


def _segments_from_tree(loaded, tree: MergeTree, threshold: float, params) -> Segmentation:
    roots = tree.face_roots(tree.n_merges_at(threshold))
    uniq, inverse = np.unique(roots, return_inverse=True)
    areas = tree.node_area[uniq] * tree.scale**2
    order = np.argsort(-areas, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    labels = rank[inverse]
    faces_by_label = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[faces_by_label], np.arange(len(uniq) + 1))
    segments = []
    for sid, node in enumerate(uniq[order]):
        faces = faces_by_label[bounds[sid] : bounds[sid + 1]]
        segments.append(_fit_segment(sid, node, faces, loaded, tree, params))
    return Segmentation(loaded, segments, labels, threshold, params, tree)


def _fit_segment(sid, node, faces, loaded, tree: MergeTree, params) -> Segment:
    s = tree.scale
    kind, err, plane_err, a_local = fit_moments(
        tree.node_M[node], tree.node_V[node], tree.node_area[node], params.rank_tol
    )
    # a_local is in normalised coordinates about the node centroid: x = c_world + s·y.
    c_world = tree.origin + s * tree.node_centroid[node]
    coefficients = transform_coefficients(a_local, c_world, s)
    points = _element_points(loaded, faces)
    if kind == PLANE or plane_err <= params.plane_ratio * err:
        shape = _plane_shape(points)
    else:
        shape = classify_quadric(coefficients, points, flat_tol=params.flat_tol)
    if shape.type == PLANE_TYPE:
        # A plane's own fit: the coefficients of its plane, not of the quadric.
        centroid = points.mean(axis=0)
        n = shape.axes[0]
        coefficients = np.r_[np.zeros(6), n, -n @ centroid]
        err = plane_err
    extent = np.ptp((points - shape.center) @ shape.axes.T, axis=0)
    return Segment(
        id=sid,
        type=shape.type,
        center=shape.center,
        axes=shape.axes,
        semi_axes=shape.semi_axes,
        tip_curvatures=principal_curvatures_at_tips(shape),
        area=float(tree.node_area[node] * s**2),
        fit_error=float(err * s**2),
        plane_error=float(plane_err * s**2),
        face_count=int(len(faces)),
        faces=faces,
        coefficients=coefficients,
        extent=extent,
        element="point" if _is_cloud(loaded) else "face",
    )


def _plane_shape(points: np.ndarray) -> QuadricShape:
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    nan3 = np.full(3, np.nan)
    return QuadricShape(PLANE_TYPE, centroid, _plane_frame(vt[-1]), nan3, nan3)
