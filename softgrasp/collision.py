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
   the face): a neighbouring region that meets the target tangentially at a seam (a
   bottle's shoulder above its cylinder) then grazes the pad without counting, while a
   surface that the pad really presses (anything the pad touches first presses in by the
   full press depth) does.

Every test is an exact box-versus-triangle-mesh overlap (FCL's BVH of OBB-RSS nodes and
triangle-box separating-axis tests), so faces entirely inside a box count too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CollisionReport", "MeshCollider", "check_gripper"]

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
        self._request = fcl.CollisionRequest(num_max_contacts=_MAX_CONTACTS,
                                             enable_contact=False)

    def faces_in_box(self, extents, transform) -> np.ndarray:
        """Sorted indices of the faces that overlap a box.

        Parameters
        ----------
        extents : (3,) array_like
            Box sides along the transform's columns, m.
        transform : (4, 4) array_like
            Rigid transform of the box centre (rotation columns are the box axes).
        """
        fcl = _fcl()
        transform = np.asarray(transform, dtype=float)
        box = fcl.CollisionObject(fcl.Box(*np.asarray(extents, dtype=float)),
                                  fcl.Transform(transform[:3, :3], transform[:3, 3]))
        result = fcl.CollisionResult()
        fcl.collide(self._object, box, self._request, result)
        # With the mesh first, b1 is its triangle index (b2 the box's, -1).
        return np.unique(np.fromiter((c.b1 for c in result.contacts), dtype=np.int64))


@dataclass(frozen=True)
class CollisionReport:
    """Outcome of :func:`check_gripper`.

    Attributes
    ----------
    collided : bool
    parts : tuple of str
        Names of the colliding bodies (``"pad1"``, ``"finger2"``, ``"palm"``, ...).
    faces : (n,) int ndarray
        Mesh faces (outside the pressed patches) that some body overlaps.
    pressed : tuple of two (n_i,) int ndarrays
        The pressed patch of each pad (target faces the pad box overlaps).
    """

    collided: bool
    parts: tuple
    faces: np.ndarray
    pressed: tuple


def check_gripper(collider: MeshCollider, boxes, target_faces, seam_tolerance: float
                  ) -> CollisionReport:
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
        How far (m) another region may reach into a pad without counting (see the module
        docstring); 0 counts every overlap.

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
            hits[name] = inner[~target[inner]]
        else:
            hits[name] = np.zeros(0, dtype=np.int64)
    allowed = np.zeros(collider.n_faces, dtype=bool)
    for faces in pressed:
        allowed[faces] = True
    for name, extents, transform in boxes:
        if name.startswith("pad"):
            continue
        faces = collider.faces_in_box(extents, transform)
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
