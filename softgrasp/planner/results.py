"""What the planner returns: candidates, their contacts and quality, and the plan (SI units).

These dataclasses are the plan model: each field declares its quantity kind once
(:func:`softgrasp.units.quantity`), and :mod:`softgrasp.records` turns them into the plan
JSON, table rows and back. A field marked ``serialize=False`` lives in memory only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contact import ContactPatch
from ..gripper import Gripper
from ..postures import Posture
from ..quality import EffortResult, EpsilonResult, PolyhedralResult
from ..segmentation import Segmentation
from ..surface import ObjectProperties, Surface
from ..units import quantity
from .settings import PlanSettings

__all__ = ["STATUSES", "Candidate", "ContactResult", "GraspQuality", "PlanResult",
           "QuadricContact"]

STATUSES = ("ok", "too_wide", "too_sharp", "collision", "no_contact")


@dataclass(frozen=True)
class QuadricContact:
    """The contact patch on the fitted quadric (SI units).

    Attributes
    ----------
    model : str
        ``"ellipse"`` (paraboloid closed form, Eq. 16), ``"strip"`` (cylinder, corrected
        Eq. 19) or ``"numerical"`` (Winkler patch on the exact quadric, when the closed-form
        patch does not fit on the pad).
    area : float
        m².
    semi_axes : (2,) ndarray or None
        Ellipse semi-axes, shortest first, m (None for a strip or a clipped patch).
    half_sides : (2,) ndarray or None
        A strip's half-width across the generatrix and half-length along it, m.
    en : float
        m.
    en_ciocarlie : float
        ``8/15 sqrt(area / pi)``: ref. [16]'s area-only value for the same area, m.
    point : (3,) ndarray or None
        Centre of pressure of this patch, m: the pressure-weighted mean of the quadric's
        points in contact, as :class:`softgrasp.contact.ContactPatch` defines it: for
        an ellipse the quadric's tip on the closing axis moved ``d/3`` along the pad
        normal (press depth ``d``); for a strip the same line across the generatrix,
        ``d/5`` in, at the middle of the strip's length; for a numerical patch its
        integrated centre; on a flat face the clipped outline's centroid. The contact
        point of ``contact_model = "quadric"`` (:class:`softgrasp.planner.PlanSettings`);
        None when not known (a plan read from a document written before it was
        recorded).
    """

    model: str = quantity("1")
    area: float = quantity("area")
    semi_axes: np.ndarray | None = quantity("length", shape=2)
    half_sides: np.ndarray | None = quantity("length", shape=2)
    en: float = quantity("length")
    en_ciocarlie: float = quantity("length")
    point: np.ndarray | None = quantity("length", default=None, shape=3)


@dataclass(frozen=True)
class ContactResult:
    """One pad's contact on the surface, with the quadric's closed form beside it.

    A contact whose patch was never computed (the candidate failed before the pads were
    placed) has only ``point`` (where the pad would touch the quadric) and ``normal``;
    every measured field is None.

    Attributes
    ----------
    point : (3,) ndarray
        Centre of pressure, m.
    normal : (3,) ndarray
        Pad normal, pointing into the object.
    in_contact : bool or None
    area : float or None
        Patch area, m².
    semi_axes : (2,) ndarray or None
        Equivalent-ellipse semi-axes of the patch, shortest first, m; None when the patch
        is clipped by the pad's edge or lies on a cylinder (not an ellipse).
    en : float or None
        Eccentricity of the patch (Eqs. 13-14), m.
    en_ciocarlie : float or None
        ``8/15 sqrt(area / pi)``, m.
    clipped : bool or None
        The patch reaches the pad's edge.
    slide_offset : float or None
        How far the pad slid along its normal from the quadric to touch the surface, m.
    seen_fraction : float or None
        Point clouds only: the fraction of the patch's load (its interpenetration
        integral) on surface within reach of an observed point; None for meshes.
    quadric : QuadricContact or None
        The same pad's patch on the region's fitted quadric; computed for candidates that
        reach the quality stage (status ``"ok"``), None on the others.
    patch : softgrasp.contact.ContactPatch or None
        The full patch (grid, interpenetration), for figures.
    """

    point: np.ndarray = quantity("length", shape=3)
    normal: np.ndarray = quantity("direction", shape=3)
    in_contact: bool | None = quantity("1", default=None)
    area: float | None = quantity("area", default=None)
    semi_axes: np.ndarray | None = quantity("length", default=None, shape=2)
    en: float | None = quantity("length", default=None)
    en_ciocarlie: float | None = quantity("length", default=None)
    clipped: bool | None = quantity("1", default=None)
    slide_offset: float | None = quantity("length", default=None)
    seen_fraction: float | None = quantity("1", default=None)
    quadric: QuadricContact | None = quantity("1", default=None)
    patch: ContactPatch | None = quantity("1", default=None, serialize=False)

    @property
    def measured(self) -> bool:
        """Whether the patch was computed."""
        return self.patch is not None or self.in_contact is not None


@dataclass(frozen=True)
class GraspQuality:
    """Quality values of one grasp, composed of the results :mod:`softgrasp.quality`
    returns; epsilons dimensionless, forces in N.

    Attributes
    ----------
    epsilon : EpsilonResult
        Ferrari-Canny (L1) on the exact soft cones with the measured ``en``, certified
        bounds.
    epsilon_ciocarlie : EpsilonResult
        The same with ``en_ciocarlie``.
    epsilon_point : EpsilonResult
        Hard point contacts (zero for two fingers: torsion about the closing axis is free).
    epsilon_fc : PolyhedralResult
        The polyhedral value with soft cones linearized by 20 boundary points (GraspIt!).
    min_grip_force : EffortResult
        The least pad force (N) that holds the object's weight.
    """

    epsilon: EpsilonResult = quantity("1", measure=True)
    epsilon_ciocarlie: EpsilonResult = quantity("1", measure=True)
    epsilon_point: EpsilonResult = quantity("1", measure=True)
    epsilon_fc: PolyhedralResult = quantity("1", measure=True)
    min_grip_force: EffortResult = quantity("N", measure=True)


@dataclass(frozen=True)
class Candidate:
    """One grasp candidate and its outcome (SI units).

    Attributes
    ----------
    index : int
        Position in :attr:`PlanResult.candidates` (generation order).
    rank : int or None
        1 for the best ``ok`` candidate; None unless ``ok``.
    segment_id : int
        The region the posture was generated on (a plane pair's face under finger 1).
    surface : str
        The region's type (``"ellipsoid"``, ``"elliptic_cylinder"``), or ``"plane_pair"``
        for two opposite flat faces.
    status : str
        One of :data:`STATUSES`.
    reason : str
        A short explanation of the status.
    position : (3,) ndarray
        Grasp centre: midway between the pressed pad faces (the posture's centre before
        the pads touch the surface), m.
    approach, closing : (3,) ndarray
    height : float
        Offset of the posture along a cylinder's generatrix from the region's middle, m.
    opening : float
        Distance between the pad faces when they touch (the surface when computed, the
        quadric otherwise), m.
    curvatures : (2,) ndarray
        The quadric's principal curvatures at the contact along the pad's width and
        height, 1/m.
    collision_parts : tuple of str
        Colliding bodies for ``"collision"``.
    contacts : tuple of two ContactResult
        Finger 1 (``+closing`` side) then finger 2.
    quality : GraspQuality or None
        None unless ``ok``.
    flags : tuple of str
        Warnings that do not change the status: ``"unseen_contact"`` when a pad's patch
        lies mostly on surface no point of the cloud observed.
    partner_id : int or None
        A plane pair's face under finger 2; None on quadric regions.
    posture : Posture or None
        The posture the candidate came from (in memory only).
    boxes : list
        The gripper's bodies in the pressed pose (see
        :func:`softgrasp.gripper.gripper_boxes`); empty when the pads were never placed.
    """

    index: int = quantity("1")
    rank: int | None = quantity("1")
    segment_id: int = quantity("1")
    surface: str = quantity("1")
    status: str = quantity("1")
    reason: str = quantity("1")
    position: np.ndarray = quantity("length", shape=3)
    approach: np.ndarray = quantity("direction", shape=3)
    closing: np.ndarray = quantity("direction", shape=3)
    height: float = quantity("length")
    opening: float = quantity("length")
    curvatures: np.ndarray = quantity("curvature", shape=2)
    collision_parts: tuple = quantity("1", default=())
    contacts: tuple[ContactResult, ...] = quantity("1", default=())
    quality: GraspQuality | None = quantity("1", default=None, nulls=True)
    flags: tuple = quantity("1", default=())
    partner_id: int | None = quantity("1", default=None)
    posture: Posture | None = quantity("1", default=None, serialize=False)
    boxes: list = quantity("1", default_factory=list, serialize=False)

    @property
    def across(self) -> np.ndarray:
        """``approach x closing``: the pads' width direction."""
        return np.cross(self.approach, self.closing)


@dataclass(frozen=True)
class PlanResult:
    """Result of :func:`softgrasp.planner.plan`.

    Attributes
    ----------
    segmentation : Segmentation
    gripper : Gripper
        With ``mu`` and ``press_depth`` as used.
    settings : PlanSettings
    object : ObjectProperties
    candidates : list of Candidate
        Every candidate in generation order.
    ranked : list of Candidate
        The ``ok`` candidates, best (largest ``epsilon``) first.
    targets : tuple of int
        Ids of the regions candidates were generated on.
    message : str
        A summary; says clearly when the surface has no graspable region.
    timings : dict
        Seconds spent per stage.
    support : (4,) ndarray or None
        The support plane ``(nx, ny, nz, d)`` the gripper had to stay above (metres), as
        resolved from ``settings.support``; None without one.
    warnings : tuple of str
        What looks wrong with the input (an object too small or too large for its units
        and the gripper).
    """

    segmentation: Segmentation
    gripper: Gripper
    settings: PlanSettings
    object: ObjectProperties
    candidates: list
    ranked: list
    targets: tuple
    message: str
    timings: dict = field(default_factory=dict)
    support: np.ndarray | None = None
    warnings: tuple = ()

    @property
    def surface(self) -> Surface:
        return self.segmentation.surface

    def best(self, k: int | None = None) -> list:
        """The ``k`` best ``ok`` candidates (all when ``k`` is None)."""
        return list(self.ranked if k is None else self.ranked[:k])

    def counts(self) -> dict:
        """Number of candidates per status."""
        return {s: sum(c.status == s for c in self.candidates) for s in STATUSES}
