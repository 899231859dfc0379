"""Gripper-versus-object collision tests on the real mesh (FCL via python-fcl).

What counts as a collision (paper Sec. V: "a collision between a finger and the surface
which is not the target quadric surface"): the pads are *meant* to press into the target
region, so the test cannot simply ask whether the gripper overlaps the mesh. Excluding the
whole target region would be wrong the other way: a finger passing through the far side
of a large region that wraps round the object would go unnoticed. The rule here is

1. each pad, in its pressed pose, is a box of the pad's footprint and thickness; the
   **pressed patch** is the set of target-region faces that this box overlaps (the faces
   the pad legitimately pushes into);
2. a gripper body (pad, finger, palm) collides when it overlaps any face outside the two
   pressed patches;
3. for the pads only, a face of another region counts when it reaches more than
   ``seam_tolerance`` past the pressed pad face (the box tested starts that far behind
   the face) **and** lies farther than ``seam_tolerance`` from the target's quadric
   (first-order distance ``|f| / |grad f|`` at each of its vertices). A surface that
   merely grazes the pad does not count, and neither does one that continues the target
   surface: a neighbouring region meeting it tangentially at a seam (a bottle's shoulder
   above its cylinder), or a piece of the same smooth surface that the segmentation put
   in another region (common on scanned meshes). A surface that the pad really presses
   into elsewhere (anything the pad touches first it presses by the full press depth)
   does count.

Every test is an exact box-versus-triangle-mesh overlap (FCL's BVH of OBB-RSS nodes and
triangle-box separating-axis tests), so faces entirely inside a box count too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CollisionReport", "MeshCollider", "PointCollider", "check_gripper",
           "quadric_distance"]

_MAX_CONTACTS = 1_000_000


def _fcl():
    try:
        import fcl
    except ImportError:  # pragma: no cover - a dependency; the message says how to fix it
        raise ModuleNotFoundError(
            "softgrasp's collision test needs python-fcl: pip install python-fcl"
        ) from None
    return fcl


class MeshCollider:
    """A triangle mesh (metres) prepared once for many box queries.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    """

    def __init__(self, mesh):
        fcl = _fcl()
        self.n_faces = len(mesh.faces)
        model = fcl.BVHModel()
        model.beginModel(len(mesh.vertices), len(mesh.faces))
        model.addSubModel(np.asarray(mesh.vertices, dtype=np.float64),
                          np.asarray(mesh.faces, dtype=np.int32))
        model.endModel()
        self._object = fcl.CollisionObject(model, fcl.Transform())

    def faces_in_box(self, extents, transform, limit: int = _MAX_CONTACTS) -> np.ndarray:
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
    planned on without a reconstructed mesh. Its elements are points, so everything
    :func:`check_gripper` says of faces holds of points (a point counts when it lies in the
    closed box).

    Parameters
    ----------
    points : (n, 3) array_like
    """

    def __init__(self, points):
        from scipy.spatial import cKDTree

        self.points = np.asarray(points, dtype=np.float64)
        self.n_faces = len(self.points)
        self._tree = cKDTree(self.points)

    def faces_in_box(self, extents, transform, limit: int = _MAX_CONTACTS) -> np.ndarray:
        """Sorted indices of the points inside a box (same arguments as
        :meth:`MeshCollider.faces_in_box`)."""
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


def _element_corners(elements, indices) -> np.ndarray:
    """(n, k, 3) corners of faces of a mesh, or (n, 1, 3) points of an (N, 3) array."""
    if hasattr(elements, "faces"):
        return np.asarray(elements.vertices)[np.asarray(elements.faces)[indices]]
    return np.asarray(elements)[indices][:, None, :]


@dataclass(frozen=True)
class CollisionReport:
    """Outcome of :func:`check_gripper`.

    Attributes
    ----------
    collided : bool
    parts : tuple of str
        Names of the colliding bodies (``"pad1"``, ``"finger2"``, ``"palm"``, ...).
    faces : (n,) int ndarray
        Mesh faces (outside the pressed patches) that some body overlaps; for fingers
        and the palm the search stops once a collision is proven, so this may be a subset.
    pressed : tuple of two (n_i,) int ndarrays
        The pressed patch of each pad (target faces the pad box overlaps).
    """

    collided: bool
    parts: tuple
    faces: np.ndarray
    pressed: tuple


def quadric_distance(coefficients, points) -> np.ndarray:
    """First-order distance ``|f(p)| / |grad f(p)|`` of points (n, 3) to a quadric, m."""
    from .contact.gap import quadric_matrices, validate_coefficients

    quadratic, linear, constant = quadric_matrices(validate_coefficients(coefficients))
    p = np.asarray(points, dtype=float)
    value = np.einsum("ni,ij,nj->n", p, quadratic, p) + p @ linear + constant
    gradient = 2.0 * p @ quadratic + linear
    norm = np.linalg.norm(gradient, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(norm > 0, np.abs(value) / norm, np.inf)


def check_gripper(collider: MeshCollider, boxes, target_faces, seam_tolerance: float,
                  surface=None, mesh=None) -> CollisionReport:
    """Test the gripper's bodies against the mesh minus the pads' pressed patches.

    Parameters
    ----------
    collider : MeshCollider
    boxes : list of (name, extents, transform)
        From :func:`softgrasp.gripper.gripper_boxes`: pads first (``"pad1"``, ``"pad2"``,
        whose first box axis is the closing direction and which pad faces on the inner
        side), then the other bodies.
    target_faces : (n,) int array_like or (F,) bool array
        Faces of the target region.
    seam_tolerance : float
        How far (m) another region may reach into a pad, or lie from the target quadric,
        without counting (see the module docstring); 0 counts every overlap.
    surface : (10,) array_like or object with ``coefficients``, optional
        The target's quadric (metres); with ``mesh``, faces of other regions that lie
        within ``seam_tolerance`` of it count as the target for the pads.
    mesh : trimesh.Trimesh or (n, 3) array, optional
        The mesh the collider was built from (for the vertices of those faces), or the
        points of a :class:`PointCollider`.

    Returns
    -------
    CollisionReport
    """
    target = np.zeros(collider.n_faces, dtype=bool)
    target_faces = np.asarray(target_faces)
    if target_faces.dtype == bool:
        target[:] = target_faces
    else:
        target[target_faces] = True
    pressed, hits = [], {}
    for name, extents, transform in boxes:
        if not name.startswith("pad"):
            continue
        faces = collider.faces_in_box(extents, transform)
        pressed.append(faces[target[faces]])
        if seam_tolerance > 0:
            extents, transform = _recessed(name, extents, transform, seam_tolerance)
        if extents is not None:
            inner = collider.faces_in_box(extents, transform)
            other = inner[~target[inner]]
            if len(other) and surface is not None and mesh is not None and seam_tolerance > 0:
                corners = _element_corners(mesh, other)
                distance = quadric_distance(surface, corners.reshape(-1, 3)).reshape(
                    corners.shape[:2])
                other = other[distance.max(axis=1) > seam_tolerance]
            hits[name] = other
        else:
            hits[name] = np.zeros(0, dtype=np.int64)
    allowed = np.zeros(collider.n_faces, dtype=bool)
    for faces in pressed:
        allowed[faces] = True
    n_allowed = int(allowed.sum())
    for name, extents, transform in boxes:
        if name.startswith("pad"):
            continue
        # More overlapping faces than allowed ones prove a collision: no need to list all.
        faces = collider.faces_in_box(extents, transform, limit=n_allowed + 1)
        hits[name] = faces[~allowed[faces]]
    parts = tuple(name for name, _, _ in boxes if len(hits[name]))
    faces = np.unique(np.concatenate([hits[name] for name, _, _ in boxes]))
    return CollisionReport(bool(parts), parts, faces, tuple(pressed))


def _recessed(name, extents, transform, tolerance):
    """The pad box with its pressing face moved ``tolerance`` back into the pad."""
    extents = np.asarray(extents, dtype=float).copy()
    thickness = extents[0]
    if tolerance >= thickness:
        return None, None
    transform = np.asarray(transform, dtype=float).copy()
    # Pad 1's face is its -closing side (it pushes along -closing); pad 2's the +closing side.
    inward = -1.0 if name == "pad1" else 1.0
    transform[:3, 3] -= inward * 0.5 * tolerance * transform[:3, 0]
    extents[0] = thickness - tolerance
    return extents, transform
