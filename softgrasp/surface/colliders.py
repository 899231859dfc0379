"""A surface's elements prepared for many box queries: FCL for meshes, a k-d tree for points.

Both colliders answer the same question, which elements overlap a box, so the planner's
collision rule (:mod:`softgrasp.planner.collide`) is written once for meshes and clouds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    import trimesh

__all__ = ["MAX_CONTACTS", "MeshCollider", "PointCollider"]

MAX_CONTACTS = 1_000_000


def _fcl():
    try:
        import fcl
    except ImportError:  # pragma: no cover - a dependency; the message says how to fix it
        raise ModuleNotFoundError(
            "softgrasp's collision test needs python-fcl: pip install python-fcl"
        ) from None
    return fcl


class MeshCollider:
    """A triangle mesh (metres) prepared once for many box queries (FCL's BVH of OBB-RSS
    nodes and exact triangle-box separating-axis tests, so faces entirely inside a box
    count too).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    """

    element_name = "faces"

    def __init__(self, mesh: trimesh.Trimesh):
        fcl = _fcl()
        self.vertices = np.asarray(mesh.vertices, dtype=np.float64)
        self.faces = np.asarray(mesh.faces, dtype=np.int64)
        model = fcl.BVHModel()
        model.beginModel(len(self.vertices), len(self.faces))
        model.addSubModel(self.vertices, self.faces.astype(np.int32))
        model.endModel()
        self._object = fcl.CollisionObject(model, fcl.Transform())

    @property
    def n_elements(self) -> int:
        return len(self.faces)

    def corners(self, indices: np.ndarray) -> np.ndarray:
        """(n, 3, 3) corners of the faces ``indices``, m."""
        return self.vertices[self.faces[indices]]

    def elements_in_box(self, extents: ArrayLike, transform: ArrayLike,
                        limit: int = MAX_CONTACTS) -> np.ndarray:
        """Sorted indices of the faces that overlap a box.

        Parameters
        ----------
        extents : (3,) array_like
            Box sides along the transform's columns, m.
        transform : (4, 4) array_like
            Rigid transform of the box centre (rotation columns are the box axes).
        limit : int
            Stop after this many faces (the answer is then a subset of that size).
        """
        fcl = _fcl()
        transform = np.asarray(transform, dtype=float)
        box = fcl.CollisionObject(fcl.Box(*np.asarray(extents, dtype=float)),
                                  fcl.Transform(transform[:3, :3], transform[:3, 3]))
        result = fcl.CollisionResult()
        request = fcl.CollisionRequest(num_max_contacts=int(limit), enable_contact=False)
        fcl.collide(self._object, box, request, result)
        # With the mesh first, b1 is its triangle index (b2 the box's, -1).
        return np.unique(np.fromiter((c.b1 for c in result.contacts), dtype=np.int64))


class PointCollider:
    """A point cloud (metres) prepared once for many box queries: the collider of a cloud
    planned on without a reconstructed mesh. A point counts when it lies in the closed box.

    Parameters
    ----------
    points : (n, 3) array_like
    """

    element_name = "points"

    def __init__(self, points: ArrayLike):
        from scipy.spatial import cKDTree

        self.points = np.asarray(points, dtype=np.float64)
        self._tree = cKDTree(self.points)

    @property
    def n_elements(self) -> int:
        return len(self.points)

    def corners(self, indices: np.ndarray) -> np.ndarray:
        """(n, 1, 3): each point is its own corner, m."""
        return self.points[indices][:, None, :]

    def elements_in_box(self, extents: ArrayLike, transform: ArrayLike,
                        limit: int = MAX_CONTACTS) -> np.ndarray:
        """Sorted indices of the points inside a box (arguments as
        :meth:`MeshCollider.elements_in_box`)."""
        extents = np.asarray(extents, dtype=float)
        transform = np.asarray(transform, dtype=float)
        centre, rotation = transform[:3, 3], transform[:3, :3]
        near = np.asarray(self._tree.query_ball_point(centre, 0.5 * np.linalg.norm(extents)),
                          dtype=np.int64)
        if not len(near):
            return near
        local = (self.points[near] - centre) @ rotation
        inside = np.all(np.abs(local) <= 0.5 * extents * (1 + 1e-12), axis=1)
        return np.sort(near[inside])[:int(limit)]
