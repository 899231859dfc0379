"""Consistent, outward face winding for meshes as they come (mixed winding, inside-out
bodies).

A face's winding decides which side is outside: the contact model presses pads against
the side its normal points to, and the divergence theorem gives the volume (so the mass)
from it. Half the faces flipped gives a volume hundreds of times too small and a grip
force to match, so winding is repaired on loading and the count is reported.

trimesh's :func:`trimesh.repair.fix_winding` walks the face graph one pair at a time in
Python (4.5 s for 82k faces); here the same breadth-first propagation is vectorised:
every face's flip is the parity of the inconsistent edges on its tree path to the root,
found by pointer doubling in O(F log F).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import sparse
from scipy.sparse import csgraph

__all__ = ["OrientationRepair", "repair_orientation"]


@dataclass(frozen=True)
class OrientationRepair:
    """What :func:`repair_orientation` changed.

    Attributes
    ----------
    rewound_faces : int
        Faces whose winding was reversed (relative to the input).
    inverted_bodies : int
        Connected pieces given wholly inside out (every face reversed).
    non_orientable_edges : int
        Edges still wound the same way by both faces after the repair (a Möbius-like
        surface cannot be made consistent); 0 for any orientable mesh.
    """

    rewound_faces: int = 0
    inverted_bodies: int = 0
    non_orientable_edges: int = 0

    @property
    def changed(self) -> bool:
        return bool(self.rewound_faces or self.inverted_bodies)


def _manifold_pairs(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs of faces sharing an edge that exactly two faces have (each pair once), and
    whether the pair winds that edge consistently (in opposite directions)."""
    edges = mesh.edges  # (3F, 2), directed as each face winds
    groups = np.asarray(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=2))
    if len(groups) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0, dtype=bool)
    first, second = groups[:, 0], groups[:, 1]
    a, b = mesh.edges_face[first], mesh.edges_face[second]
    consistent = edges[first, 0] != edges[second, 0]
    pairs = np.sort(np.column_stack([a, b]), axis=1)
    keep = np.unique(pairs, axis=0, return_index=True)[1]  # faces sharing two edges
    return a[keep], b[keep], consistent[keep]


def _face_graph(n: int, a: np.ndarray, b: np.ndarray, odd: np.ndarray) -> sparse.csr_matrix:
    """Symmetric adjacency of the faces; entry 2 where the pair's winding disagrees, 1
    where it agrees (sparse matrices drop explicit zeros)."""
    weights = odd.astype(np.int8) + 1
    return sparse.coo_matrix((np.r_[weights, weights], (np.r_[a, b], np.r_[b, a])),
                             shape=(n, n)).tocsr()


def _tree_parity(graph: sparse.csr_matrix, labels: np.ndarray) -> np.ndarray:
    """For every face, the parity of disagreeing pairs on its path from the root of its
    piece in a breadth-first spanning tree: the faces to reverse."""
    n = graph.shape[0]
    parent = np.arange(n)
    sizes = np.bincount(labels)
    first = np.unique(labels, return_index=True)[1]
    for root in first[sizes[labels[first]] > 1]:  # one walk per piece with neighbours
        order, pred = csgraph.breadth_first_order(graph, root, directed=False,
                                                  return_predecessors=True)
        parent[order[1:]] = pred[order[1:]]
    child = np.flatnonzero(parent != np.arange(n))
    parity = np.zeros(n, dtype=bool)
    if len(child) == 0:
        return parity
    # Each tree edge's weight, looked up among the graph's entries by (row, column).
    coo = graph.tocoo()
    keys = coo.row.astype(np.int64) * n + coo.col
    order = np.argsort(keys)
    where = order[np.searchsorted(keys, parent[child].astype(np.int64) * n + child,
                                  sorter=order)]
    parity[child] = coo.data[where] == 2
    # Pointer doubling: parity[i] is the parity from i up to ancestor[i]; each round
    # doubles the path, until every ancestor is a root (whose own parity is 0).
    ancestor = parent
    while np.any(ancestor[ancestor] != ancestor):
        parity = parity ^ parity[ancestor]
        ancestor = ancestor[ancestor]
    return parity


def _signed_volumes(mesh: trimesh.Trimesh, labels: np.ndarray, count: int) -> np.ndarray:
    """Enclosed volume of each labelled piece about its own area centroid (a sign that
    means something for nearly closed pieces too)."""
    triangles = mesh.triangles
    areas = mesh.area_faces
    weight = np.bincount(labels, areas, minlength=count)
    moments = np.stack([np.bincount(labels, areas * mesh.triangles_center[:, k],
                                    minlength=count) for k in range(3)], axis=1)
    centroid = moments / np.where(weight > 0, weight, 1.0)[:, None]
    shifted = triangles - centroid[labels][:, None, :]
    det = np.einsum("ij,ij->i", shifted[:, 0], np.cross(shifted[:, 1], shifted[:, 2]))
    return np.bincount(labels, det / 6.0, minlength=count)


def repair_orientation(mesh: trimesh.Trimesh) -> OrientationRepair:
    """Make the winding consistent across every shared edge and every piece face outward,
    in place.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Modified in place (face rows reversed; vertices and face order unchanged).

    Returns
    -------
    OrientationRepair
    """
    n = len(mesh.faces)
    a, b, consistent = _manifold_pairs(mesh)
    graph = _face_graph(n, a, b, ~consistent)
    count, labels = csgraph.connected_components(graph, directed=False)
    flip = _tree_parity(graph, labels)
    if flip.any():
        faces = mesh.faces.copy()
        faces[flip] = faces[flip][:, ::-1]
        mesh.faces = faces
    # The walk keeps each root face as given, so a piece may now be consistently inside
    # out: turned whole when it encloses a clearly negative volume (a flat piece encloses
    # none and is left as it is).
    volumes = _signed_volumes(mesh, labels, count)
    area = np.bincount(labels, mesh.area_faces, minlength=count)
    turn = np.isin(labels, np.flatnonzero(volumes < -1e-6 * area ** 1.5))
    if turn.any():
        faces = mesh.faces.copy()
        faces[turn] = faces[turn][:, ::-1]
        mesh.faces = faces
    changed = flip ^ turn  # relative to the faces as given
    whole = (np.bincount(labels, changed, minlength=count)
             == np.bincount(labels, minlength=count)) & (np.bincount(labels, turn,
                                                                   minlength=count) > 0)
    _, _, after = _manifold_pairs(mesh)
    inside_out = int(whole.sum())
    return OrientationRepair(int(changed.sum()), inside_out, int((~after).sum()))
