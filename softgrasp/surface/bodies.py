"""Mass properties of a mesh as it comes: several bodies, open pieces, stray triangles.

A mesh file is often not one closed solid: a mug's handle is an open tube stuck into the
cup, a teddy is fifteen overlapping convex hulls, a scan brings stray triangles metres
away. Each of these, taken naively, gives wrong physics in silence (a convex-hull mass for
the mug, 2.9 times its real volume; a torque scale from a stray triangle). Here:

* the mesh is split into bodies (connected by shared edges);
* an open body has its holes filled (a fan per hole); one that still is not closed is
  replaced by its convex hull, and flagged;
* bodies whose bounding boxes touch form one object; the object with the largest volume
  is the main one (``bodies="main"``), the rest are stray and left out of the mass, or
  all are kept (``bodies="all"``);
* the solid is the union of the object's closed bodies (manifold3d), so overlaps count
  once.

Every such step is recorded in :attr:`ObjectProperties.notes`, and the sources of the
centre and of the mass are named.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy import sparse
from scipy.sparse import csgraph

from .base import ObjectProperties

__all__ = ["BODY_CHOICES", "STRAY_AREA", "Body", "mesh_bodies", "mesh_mass_properties",
           "stray_faces", "touching_groups"]

BODY_CHOICES = ("main", "all")
TOUCH_TOLERANCE = 0.01
"""Bounding boxes closer than this fraction of the larger one's diagonal touch."""


@dataclass(frozen=True)
class Body:
    """One connected piece of a mesh, closed for the volume integral.

    Attributes
    ----------
    solid : trimesh.Trimesh
        The piece itself when closed; with its holes filled, or its convex hull, when not.
    closure : str
        ``"closed"``, ``"filled"`` (holes filled) or ``"convex_hull"``.
    faces : int
        Faces of the piece as given.
    vertices : (V, 3) ndarray
        The piece's own vertices, m.
    """

    solid: trimesh.Trimesh
    closure: str
    faces: int
    vertices: np.ndarray


def _closed(piece: trimesh.Trimesh) -> tuple[trimesh.Trimesh, str]:
    # trimesh divides by the volume for the centroid: 0/0 on a closed-up sheet.
    with np.errstate(invalid="ignore", divide="ignore"):
        return _closed_solid(piece)


def _closed_solid(piece: trimesh.Trimesh) -> tuple[trimesh.Trimesh, str]:
    if piece.is_watertight and piece.volume > 0:
        return piece, "closed"
    filled = piece.copy()
    trimesh.repair.fill_holes(filled, use_fan=True)
    if filled.is_watertight and filled.volume > 0:
        return filled, "filled"
    try:
        hull = piece.convex_hull
    except Exception:  # qhull on a flat or degenerate piece: no volume to give
        return piece, "flat"
    return hull, "convex_hull" if hull.volume > 0 else "flat"


def mesh_bodies(mesh: trimesh.Trimesh) -> list[Body]:
    """The mesh's connected pieces, each closed for the volume integral (see
    :class:`Body`); largest volume first."""
    bodies = []
    for piece in mesh.split(only_watertight=False):
        solid, closure = _closed(piece)
        bodies.append(Body(solid, closure, len(piece.faces), np.asarray(piece.vertices)))
    bodies.sort(key=lambda b: -_volume(b))
    return bodies


def _volume(body: Body) -> float:
    return 0.0 if body.closure == "flat" else float(body.solid.volume)


def touching_groups(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """A label per box (rows of ``lo``, ``hi``): boxes that touch, within
    :data:`TOUCH_TOLERANCE` of the larger one's diagonal, share one (transitively)."""
    diagonal = np.linalg.norm(hi - lo, axis=1)
    gap = TOUCH_TOLERANCE * np.maximum(diagonal[:, None], diagonal[None])
    touch = np.all((lo[:, None] <= hi[None] + gap[..., None])
                   & (lo[None] <= hi[:, None] + gap[..., None]), axis=2)
    return csgraph.connected_components(sparse.csr_matrix(touch), directed=False)[1]


def _objects(bodies: list[Body]) -> np.ndarray:
    lo = np.array([b.vertices.min(axis=0) for b in bodies])
    hi = np.array([b.vertices.max(axis=0) for b in bodies])
    return touching_groups(lo, hi)


STRAY_AREA = 0.01
"""Pieces apart from the main object with less than this share of the surface area are
stray (a scan's specks, a modelling leftover) and dropped on loading."""


def stray_faces(mesh: trimesh.Trimesh) -> np.ndarray:
    """A mask of the faces of stray pieces: apart from the main object (the touching
    pieces of largest area) and together under :data:`STRAY_AREA` of the area."""
    n = len(mesh.faces)
    components = trimesh.graph.connected_components(mesh.face_adjacency, nodes=np.arange(n),
                                                    min_len=1, engine="scipy")
    if len(components) < 2:
        return np.zeros(n, dtype=bool)
    corners = mesh.vertices[mesh.faces]
    lo = np.array([corners[c].reshape(-1, 3).min(axis=0) for c in components])
    hi = np.array([corners[c].reshape(-1, 3).max(axis=0) for c in components])
    area = np.array([mesh.area_faces[c].sum() for c in components])
    labels = touching_groups(lo, hi)
    group_area = np.bincount(labels, area)
    main = int(np.argmax(group_area))
    stray = np.zeros(n, dtype=bool)
    for label in np.flatnonzero(group_area < STRAY_AREA * area.sum()):
        if label != main:
            for c in np.flatnonzero(labels == label):
                stray[components[c]] = True
    return stray


def _solid(bodies: list[Body]) -> tuple[float, np.ndarray, str, list[str]]:
    """Volume, centre and source of the union of the bodies' solids."""
    solids = [b.solid for b in bodies if b.closure != "flat"]
    if not solids:
        return 0.0, np.full(3, np.nan), "none", []
    if len(solids) == 1:
        return float(solids[0].volume), np.asarray(solids[0].center_mass), "volume", []
    try:
        union = trimesh.boolean.union(solids, engine="manifold")
        if not (union.is_watertight and union.volume > 0):
            raise ValueError("the union is not a closed solid")
        return float(union.volume), np.asarray(union.center_mass), "union", []
    except Exception as exc:  # manifold refuses self-intersecting input; say so
        volumes = np.array([s.volume for s in solids])
        centres = np.array([s.center_mass for s in solids])
        note = (f"the union of {len(solids)} bodies failed ({type(exc).__name__}); their "
                "volumes are summed, so any overlap counts twice")
        return (float(volumes.sum()), volumes @ centres / volumes.sum(), "sum_of_bodies",
                [note])


def _describe(bodies: list[Body], used: np.ndarray) -> list[str]:
    notes = []
    stray = [b for b, u in zip(bodies, used, strict=True) if not u]
    if stray:
        faces = sum(b.faces for b in stray)
        notes.append(f"{len(stray)} of {len(bodies)} bodies ({faces} faces) do not touch the "
                     "main object and are left out of its mass (bodies 'all' keeps them)")
    for closure, what in (("filled", "open: holes filled to compute the volume"),
                          ("convex_hull", "open and could not be closed: the convex hull "
                                          "stands in (an upper bound on the volume; give "
                                          "the mass and centre if known)"),
                          ("flat", "flat or degenerate, with no volume")):
        n = sum(1 for b, u in zip(bodies, used, strict=True) if u and b.closure == closure)
        if n:
            notes.append(f"{n} {'body' if n == 1 else 'bodies'} {what}")
    return notes


def mesh_mass_properties(mesh: trimesh.Trimesh, density: float, bodies: str = "main",
                         mass: float | None = None,
                         center_of_mass: np.ndarray | None = None) -> ObjectProperties:
    """Centre of mass, mass and torque scale of a mesh in metres.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Vertices in metres, winding repaired (:func:`~softgrasp.surface.orientation.
        repair_orientation`).
    density : float
        kg/m³, uniform over the solid.
    bodies : {'main', 'all'}
        Which bodies make the object (see the module docstring).
    mass : float, optional
        kg; replaces density × volume (``mass_source`` ``"given"``).
    center_of_mass : (3,) array, optional
        m, object frame; replaces the solid's centroid (``center_source`` ``"given"``).

    Returns
    -------
    ObjectProperties
    """
    if bodies not in BODY_CHOICES:
        raise ValueError(f"bodies: unknown value {bodies!r}; expected one of "
                         f"{list(BODY_CHOICES)}")
    pieces = mesh_bodies(mesh)
    labels = _objects(pieces)
    main = labels[0]  # the body of largest volume sits in the main object
    used = np.ones(len(pieces), dtype=bool) if bodies == "all" else labels == main
    chosen = [b for b, u in zip(pieces, used, strict=True) if u]
    volume, center, source, notes = _solid(chosen)
    vertices = np.vstack([b.vertices for b in chosen])
    if source == "none":  # nothing has volume: a flat sheet; its area centroid
        areas = mesh.area_faces
        center = (mesh.triangles_center * areas[:, None]).sum(axis=0) / areas.sum()
        source = "surface"
    elif any(b.closure in ("filled", "convex_hull") for b in chosen):
        source = "convex_hull" if any(b.closure == "convex_hull" for b in chosen) else "filled"
    notes = _describe(pieces, used) + notes
    mass_source = source if source != "surface" else "none"
    if center_of_mass is not None:
        center, source = np.asarray(center_of_mass, dtype=float).reshape(3), "given"
    if mass is None:
        mass = density * volume
    else:
        mass_source = "given"
    scale = float(np.max(np.linalg.norm(vertices - center, axis=1)))
    return ObjectProperties(center, source, volume, float(mass), density, scale,
                            mass_source=mass_source, bodies=len(pieces),
                            bodies_used=int(used.sum()), notes=tuple(notes))
