"""Pads on the surface: where each pad starts, the patch it presses, the quadric's closed form.

Each pad starts on the quadric at ``position ± half_width · closing``, slides along its
normal until it touches the surface and then presses ``press_depth`` further. Per pad:

* the Winkler patch on the surface's triangles (:func:`softgrasp.contact.contact_patch`)
  or, for a point cloud planned on without a mesh, on the region's fitted quadric: area,
  centre of pressure (the contact point), eccentricity ``en`` (Eqs. 13-14, integrated);
* the same on the fitted quadric in closed form: the osculating paraboloid at the tip of
  the closing axis gives an ellipse of semi-axes ``sqrt(2 d / k)`` with ``en`` from Eq. 16
  (ellipsoids) or a strip with ``en`` from the corrected Eq. 19 (cylinders); when that
  patch would not fit on the pad, the closed form does not hold and the numerical patch
  on the exact quadric is used instead (``model = "numerical"``);
* ``en_ciocarlie = 8/15 sqrt(area / pi)``: ref. [16]'s area-only value for the same area.

The contact normal is the pad normal (a flat Winkler pad pushes only along it).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from ..contact import (
    ContactPatch,
    Pad,
    contact_patch,
    eccentricity_ellipse,
    eccentricity_polygon,
    eccentricity_rectangle,
    eccentricity_strip,
    quadric_contact_patch,
)
from ..gripper import Gripper
from ..postures import Posture
from ..postures.plane_pairs import PLANE_PAIR, clip_convex, polygon_area_centroid
from ..shapes import ELLIPTIC_CYLINDER
from ..surface import Surface
from .results import ContactResult, QuadricContact

if TYPE_CHECKING:
    from ..segmentation import Segment

__all__ = ["FaceBounds", "ciocarlie_en", "faces_under_pad", "initial_pads", "patch_load_points",
           "planned_contacts", "quadric_contact", "surface_contact", "tip_on_pad",
           "with_quadric"]


def ciocarlie_en(area: float) -> float:
    """Ref. [16]'s area-only eccentricity ``8/15 sqrt(area / pi)``, m."""
    return 8.0 / 15.0 * math.sqrt(area / math.pi)


def initial_pads(posture: Posture, gripper: Gripper) -> tuple[Pad, Pad]:
    """The two pads placed on the quadric: finger 1 at ``+half_width`` along ``closing``."""
    c, w = posture.closing, posture.across
    offset = posture.half_width * c
    return (Pad(posture.position + offset, -c, w, gripper.pad_width, gripper.pad_height),
            Pad(posture.position - offset, c, w, gripper.pad_width, gripper.pad_height))


def planned_contacts(posture: Posture, gripper: Gripper) -> tuple:
    """The two contacts of a candidate whose patches were never computed: where the pads
    would touch the quadric, nothing measured."""
    return tuple(ContactResult(np.asarray(pad.center, dtype=float),
                               np.asarray(pad.normal, dtype=float))
                 for pad in initial_pads(posture, gripper))


def flat_contact(pad: Pad, face_points: np.ndarray) -> QuadricContact:
    """A flat pad pressed flat on a flat face: the pad clipped to the face's outline
    (its points' convex hull, seen along the pad normal), under uniform pressure.

    ``"rectangle"`` when the whole pad lies on the face (``e_n`` by
    :func:`softgrasp.contact.eccentricity_rectangle`), else ``"polygon"`` (the clipped
    outline, :func:`softgrasp.contact.eccentricity_polygon`); no patch when they miss.
    The centre of pressure is the outline's centroid on the face.
    """
    half_w, half_h = 0.5 * pad.width, 0.5 * pad.height
    rectangle = np.array([[-half_w, -half_h], [half_w, -half_h], [half_w, half_h],
                          [-half_w, half_h]])
    in_pad = pad.to_pad(face_points)
    face = float(np.mean(in_pad[:, 2])) if len(in_pad) else 0.0  # the face, along the normal
    hull = _outline(in_pad[:, :2])
    clipped = rectangle if hull is None else clip_convex(rectangle, hull)
    area = polygon_area_centroid(clipped)[0] if len(clipped) >= 3 else 0.0
    if area >= (1.0 - 1e-9) * pad.width * pad.height:
        area = pad.width * pad.height
        return QuadricContact("rectangle", area, None, np.array([half_w, half_h]),
                              eccentricity_rectangle(half_w, half_h), ciocarlie_en(area),
                              pad.to_world(0.0, 0.0, face))
    if not area > 0:
        return QuadricContact("polygon", 0.0, None, None, 0.0, 0.0, pad.to_world(0.0, 0.0, face))
    area, en, centroid = eccentricity_polygon(clipped)
    return QuadricContact("polygon", area, None, None, en, ciocarlie_en(area),
                          pad.to_world(centroid[0], centroid[1], face))


def _outline(points_2d: np.ndarray) -> np.ndarray | None:
    from scipy.spatial import ConvexHull, QhullError

    try:
        return points_2d[ConvexHull(points_2d).vertices]
    except (QhullError, ValueError):
        return None


ELLIPSE_COP_DEPTH = 1.0 / 3.0
"""The pressure-weighted mean gap of a paraboloid's elliptic patch, in press depths."""
STRIP_COP_DEPTH = 1.0 / 5.0
"""The same for a cylinder's strip (pressure ``1 - x^2/a^2`` across it)."""


def tip_on_pad(segment: Segment, posture: Posture, pad: Pad) -> tuple[float, float]:
    """Pad coordinates ``(xi, eta)`` of the quadric's tip, where the closing axis meets it:
    the pad's centre, unless the posture was lifted clear of the support
    (:mod:`softgrasp.planner.support` moves it in the plane of the pads)."""
    start = np.asarray(segment.center, dtype=float)
    if posture.surface == ELLIPTIC_CYLINDER:
        start = start + posture.height * np.asarray(segment.axes, dtype=float)[2]
    offset = start - np.asarray(posture.position, dtype=float)
    return float(offset @ pad.width_axis), float(offset @ pad.height_axis)


def quadric_contact(segment: Segment, posture: Posture, pad: Pad, gripper: Gripper,
                    resolution: int, face_points: np.ndarray | None = None,
                    at_tip: bool = False) -> QuadricContact:
    """The patch on the fitted quadric: closed form where it is exact, else numerical; on
    a plane pair the pad clipped to the face (``face_points``, see :func:`flat_contact`).

    The closed form is the osculating paraboloid at the tip (see the module docstring).
    It holds only when its patch lies on the pad: an ellipse of semi-axes ``a_w, a_h``
    within the pad's half-sides, a strip whose half-width across the generatrix is within
    the pad's half-height (along the generatrix it runs to the pad's edges, cut
    symmetrically to the nearer end of the region). Otherwise the pad clips the patch,
    and the Winkler patch integrated on the exact quadric
    (:func:`softgrasp.contact.quadric_contact_patch`) is used: ``model = "numerical"``.

    ``at_tip``: judge that fit about the quadric's tip, where the patch is
    (:func:`tip_on_pad`), rather than about the pad's centre. The two differ only on
    postures lifted clear of the support, whose tip is off the pad's centre; the planner
    always asks for it (``docs/contact_models.md``). The centre of pressure is at the tip
    either way.
    """
    if posture.surface == PLANE_PAIR and face_points is not None:
        return flat_contact(pad, face_points)
    d = gripper.press_depth
    k_width, k_height = posture.curvatures
    half_w, half_h = 0.5 * gripper.pad_width, 0.5 * gripper.pad_height
    xi, eta = tip_on_pad(segment, posture, pad)
    off_w, off_h = (abs(xi), abs(eta)) if at_tip else (0.0, 0.0)
    if posture.surface == ELLIPTIC_CYLINDER:
        if k_height > 0:
            across = math.sqrt(2 * d / k_height)
            region_end = 0.5 * float(segment.extent[2]) - abs(posture.height)
            along = min(half_w, region_end) if region_end > 0 else half_w
            if off_h + across <= half_h:
                area = 4 * across * along
                # Along the generatrix the strip spans the pad, or is cut about the tip.
                middle = xi if along < half_w else 0.0
                return QuadricContact("strip", area, None, np.array([across, along]),
                                      float(eccentricity_strip(across, along)),
                                      ciocarlie_en(area),
                                      pad.to_world(middle, eta, STRIP_COP_DEPTH * d))
    elif k_width > 0 and k_height > 0:
        a_w, a_h = math.sqrt(2 * d / k_width), math.sqrt(2 * d / k_height)
        if off_w + a_w <= half_w and off_h + a_h <= half_h:
            area = math.pi * a_w * a_h
            return QuadricContact("ellipse", area, np.sort([a_w, a_h]), None,
                                  float(eccentricity_ellipse(a_w, a_h, "exact")),
                                  ciocarlie_en(area),
                                  pad.to_world(xi, eta, ELLIPSE_COP_DEPTH * d))
    patch = quadric_contact_patch(segment.coefficients, pad, d, resolution)
    semi = None if patch.clipped else np.asarray(patch.semi_axes, dtype=float)
    return QuadricContact("numerical", float(patch.area), semi, None,
                          float(patch.eccentricity), ciocarlie_en(float(patch.area)),
                          np.asarray(patch.center_of_pressure, dtype=float))


class FaceBounds:
    """Each face's centroid and the radius of its smallest centred sphere: a face whose
    centroid projects farther from a pad than that radius cannot reach the pad, so
    :func:`faces_under_pad` tests its corners only on the few faces near the pad."""

    def __init__(self, mesh: trimesh.Trimesh):
        self.mesh = mesh
        # Plain arrays: indexing trimesh's tracked arrays costs more than the arithmetic.
        self.vertices = np.array(mesh.vertices, dtype=float)
        self.faces = np.array(mesh.faces, dtype=np.int64)
        corners = self.vertices[self.faces]
        self.centroids = corners.mean(axis=1)
        self.radii = np.linalg.norm(corners - self.centroids[:, None, :], axis=2).max(axis=1)


def faces_under_pad(mesh: trimesh.Trimesh, pad: Pad,
                    bounds: FaceBounds | None = None) -> np.ndarray:
    """Faces whose projection along the pad normal may overlap the pad (a superset).

    Every ray the patch model casts is parallel to the pad normal and starts inside the
    pad's rectangle, so only these faces can be hit; cropping to them changes no gap.
    ``bounds`` of the same mesh (optional) skips the faces far from the pad first; the
    faces returned are the same.
    """
    axes = np.stack([pad.width_axis, pad.height_axis]).T
    half = np.array([pad.width, pad.height]) * (0.5 + 1e-9)
    if bounds is None:
        corners = ((np.asarray(mesh.vertices) - pad.center) @ axes)[mesh.faces]
        near = None
    else:
        reach = half + bounds.radii[:, None] * (1 + 1e-9)
        offset = (bounds.centroids - pad.center) @ axes
        near = np.flatnonzero(np.all(np.abs(offset) <= reach, axis=1))
        corners = (bounds.vertices[bounds.faces[near]] - pad.center) @ axes
    low, high = corners.min(axis=1), corners.max(axis=1)
    under = np.flatnonzero(np.all((high >= -half) & (low <= half), axis=1))
    return under if near is None else near[under]


CROP_FACES = 100_000
"""Meshes with more faces than this are cropped to the faces under a pad before the ray
casts; on smaller ones the compiled casts skip the faces off the grid faster than the
crop finds them (the gaps are the same either way). Measured on the duck at 80k faces:
the pads' patches 0.75 s uncropped against 1.15 s cropped; teddy 2.3 against 3.2 s."""


def _mesh_patch(mesh: trimesh.Trimesh, pad: Pad, gripper: Gripper,
                resolution: int, bounds: FaceBounds | None = None) -> ContactPatch:
    if len(mesh.faces) <= CROP_FACES:
        return contact_patch(mesh, pad, gripper.press_depth, resolution,
                             slide_to_contact=True)
    under = faces_under_pad(mesh, pad, bounds)
    if len(under):
        cropped = trimesh.Trimesh(mesh.vertices, mesh.faces[under], process=False,
                                  validate=False)
    else:  # one face far away, so the patch model sees a mesh and reports no contact
        cropped = trimesh.Trimesh(mesh.vertices + 1e9, mesh.faces[:1], process=False,
                                  validate=False)
    return contact_patch(cropped, pad, gripper.press_depth, resolution,
                         slide_to_contact=True)


def patch_load_points(patch: ContactPatch) -> tuple[np.ndarray, np.ndarray]:
    """The surface points under a patch's grid nodes in contact, and their
    interpenetration (the load each carries), m."""
    xi, eta = np.meshgrid(patch.grid_x, patch.grid_y)
    delta = patch.interpenetration
    mask = delta > 0
    along = patch.slide_offset + patch.depth - delta[mask]
    return patch.pad.to_world(xi[mask], eta[mask], along), delta[mask]


def surface_contact(surface: Surface, segment: Segment | None, posture: Posture, pad: Pad,
                    gripper: Gripper, resolution: int,
                    bounds: FaceBounds | None = None) -> ContactResult:
    """One pad's Winkler patch on the surface (its triangles, or the region's quadric
    when it has none); ``bounds`` of the surface's contact mesh, when given, speed up
    finding the triangles under the pad. The quadric's patch is left out (``quadric`` is
    None): :func:`with_quadric` adds it to the grasps that are evaluated. ``segment``
    may be None (a posture on no region) only on a surface with a contact mesh."""
    mesh = surface.contact_mesh
    if mesh is not None:
        patch = _mesh_patch(mesh, pad, gripper, resolution,
                            bounds if bounds is not None and bounds.mesh is mesh else None)
    elif segment is None:
        raise ValueError("segment: a posture on no region needs a surface with a contact "
                         "mesh to press its pads into")
    else:
        patch = quadric_contact_patch(segment.coefficients, pad, gripper.press_depth,
                                      resolution, slide_to_contact=True)
    seen = None
    if patch.in_contact and surface.may_be_unseen:  # the load points cost a grid's worth
        seen = surface.seen_fraction(*patch_load_points(patch))
    area = float(patch.area)
    elliptic = (patch.in_contact and not patch.clipped
                and posture.surface not in (ELLIPTIC_CYLINDER, PLANE_PAIR))
    return ContactResult(
        point=np.asarray(patch.center_of_pressure, dtype=float),
        normal=np.asarray(pad.normal, dtype=float),
        in_contact=bool(patch.in_contact),
        area=area,
        semi_axes=np.asarray(patch.semi_axes, dtype=float) if elliptic else None,
        en=float(patch.eccentricity),
        en_ciocarlie=ciocarlie_en(area),
        clipped=bool(patch.clipped),
        slide_offset=float(patch.slide_offset),
        seen_fraction=seen,
        patch=patch,
    )


def with_quadric(surface: Surface, segment: Segment, posture: Posture,
                 contact: ContactResult, gripper: Gripper, resolution: int) -> ContactResult:
    """``contact`` with the fitted quadric's patch beside it (:func:`quadric_contact`,
    its closed form judged about the quadric's tip).

    Computed only for grasps that reach the quality stage: a third of a pad's cost on a
    low-poly mesh, and nothing reads it on a grasp that collides."""
    pad = contact.patch.pad if contact.patch is not None else None
    if pad is None:
        return contact
    face_points = (surface.element_points(segment.elements) if posture.surface == PLANE_PAIR
                   else None)
    quadric = quadric_contact(segment, posture, pad, gripper, resolution, face_points,
                              at_tip=True)
    return dataclasses.replace(contact, quadric=quadric)
