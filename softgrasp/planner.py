"""The grasp planner: candidates on quadric regions, filtered, evaluated and ranked.

Pipeline (paper Sec. III): decompose the mesh into quadric regions; take the ellipsoids and
elliptic cylinders; generate 24 postures on each (:mod:`softgrasp.postures`); give every
posture a status; evaluate the grasp quality of those that pass; rank them by
``epsilon``. Everything inside is in SI units (m, N, N·m); :mod:`softgrasp.plan_report`
converts lengths to the input's units for JSON and figures.

Statuses, tested in this order (the first that applies):

``"too_wide"``
    The quadric's width along the closing direction (twice its semi-axis), or the distance
    between the pad faces when they touch the real mesh, exceeds ``gripper.max_opening``.
``"too_sharp"``
    A principal curvature of the quadric at the contact exceeds
    ``1 / gripper.min_contact_radius``.
``"no_contact"``
    A pad, placed on the quadric and moved along its normal, meets no surface of the mesh.
``"collision"``
    A pad, finger or the palm overlaps a face other than the pads' pressed patches
    (:mod:`softgrasp.collision`), tested with FCL on the real mesh in the pressed pose.
``"ok"``
    Evaluated and ranked.

Evaluation (paper Sec. VI-VII). Each pad starts on the quadric at ``position ±
half_width · closing``, slides along its normal until it touches the real mesh and then
presses ``press_depth`` further. Per pad:

* the Winkler patch on the real mesh (:func:`softgrasp.contact.contact_patch`): area,
  centre of pressure (the contact point), eccentricity ``en`` (Eqs. 13-14, integrated);
* the same on the fitted quadric in closed form: the osculating paraboloid at the tip of
  the closing axis gives an ellipse of semi-axes ``sqrt(2 d / k)`` with ``en`` from Eq. 16
  (ellipsoids) or a strip with ``en`` from the corrected Eq. 19 (cylinders); when that
  patch would not fit on the pad, the closed form does not hold and the numerical patch
  on the exact quadric is used instead (``model = "numerical"``);
* ``en_ciocarlie = 8/15 sqrt(area / pi)``: ref. [16]'s area-only value for the same area.

The contact normal is the pad normal (a flat Winkler pad pushes only along it). With the
centre of mass (uniform density over the mesh volume; the area centroid when the mesh is
open) and ``torque_scale`` = the largest distance from it to a mesh vertex (GraspIt!'s
convention), the quality values are

* ``epsilon``: Ferrari-Canny (L1) on the exact soft cones with our ``en``, certified
  bounds (:func:`softgrasp.quality.wrench_ball`);
* ``epsilon_ciocarlie``: the same with ``en_ciocarlie``;
* ``epsilon_point``: hard point contacts (zero for two fingers: torsion about the closing
  axis is free);
* ``epsilon_fc``: the polyhedral Ferrari-Canny value with soft cones linearized by 20
  boundary points (GraspIt!'s count) as in the paper's Fig. 10;
* ``min_grip_force``: the least pad force (N) that holds the object's weight
  (``density · volume · g`` along ``gravity``) with soft contacts and our ``en``. The pad
  normals are exactly opposite, so equilibrium along them forces equal normal forces and
  minimising the larger one is the grip-force problem.

Epsilon is a wrench radius per unit total normal force (forces in N, torques divided by
``torque_scale``), hence dimensionless.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ._validation import positive_finite_float
from .collision import MeshCollider, PointCollider, check_gripper
from .contact import (
    Pad,
    contact_patch,
    eccentricity_ellipse,
    eccentricity_strip,
    quadric_contact_patch,
)
from .gripper import DEFAULT_GRIPPER, Gripper, gripper_boxes
from .mesh import LoadedMesh
from .pointcloud import LoadedCloud, load_surface
from .postures import GRASPABLE_TYPES, Posture, generate_postures
from .quadric import ELLIPTIC_CYLINDER
from .quality import Contact, ferrari_canny, min_effort, wrench_ball
from .segmentation import Segmentation, decompose

__all__ = [
    "STATUSES",
    "Candidate",
    "ContactResult",
    "GraspQuality",
    "ObjectProperties",
    "PlanResult",
    "PlanSettings",
    "QuadricContact",
    "object_properties",
    "plan",
]

STATUSES = ("ok", "too_wide", "too_sharp", "collision", "no_contact")
STANDARD_GRAVITY = 9.80665  # m/s²
WATER_DENSITY = 1000.0  # kg/m³
FC_EDGES = 20  # GraspIt! linearizes the soft cone with 20 edges


@dataclass(frozen=True)
class PlanSettings:
    """Numerical settings of :func:`plan` (SI units).

    Attributes
    ----------
    density : float
        Uniform density of the object, kg/m³ (default water).
    gravity : (3,) ndarray
        Unit direction of gravity in the mesh frame (default ``-z``).
    resolution : int
        Grid intervals per side of each contact patch's integration window.
    epsilon_tol : float
        Relative gap asked of the certified epsilon bounds.
    epsilon_iterations : int
        Budget of hull refinements per epsilon (``wrench_ball``'s ``max_iterations``);
        when it runs out the bounds are still valid, only wider (status
        ``"max_iterations"``).
    seam_tolerance : float or None
        How far another region may reach into a pad without counting as a collision, m
        (default: half the press depth).
    """

    density: float = WATER_DENSITY
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    resolution: int = 48
    epsilon_tol: float = 1e-2
    epsilon_iterations: int = 10
    seam_tolerance: float | None = None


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
    """

    model: str
    area: float
    semi_axes: np.ndarray | None
    half_sides: np.ndarray | None
    en: float


@dataclass(frozen=True)
class ContactResult:
    """One pad's contact on the real mesh, with the quadric's closed form beside it.

    Attributes
    ----------
    point : (3,) ndarray
        Centre of pressure on the mesh, m.
    normal : (3,) ndarray
        Pad normal, pointing into the object.
    in_contact : bool
    area : float
        Patch area on the mesh, m².
    semi_axes : (2,) ndarray or None
        Equivalent-ellipse semi-axes of the mesh patch, shortest first, m; None when the
        patch is clipped by the pad's edge or lies on a cylinder (not an ellipse).
    en : float
        Eccentricity of the mesh patch (Eqs. 13-14), m.
    en_ciocarlie : float
        ``8/15 sqrt(area / pi)``, m.
    clipped : bool
        The patch reaches the pad's edge.
    quadric : QuadricContact
    patch : softgrasp.contact.ContactPatch
        The full mesh patch (grid, interpenetration) for figures.
    seen_fraction : float or None
        Point clouds only: the fraction of the patch's load (its interpenetration
        integral) on surface within reach of an observed point (see
        :class:`_CloudSurface`); None for meshes.
    """

    point: np.ndarray
    normal: np.ndarray
    in_contact: bool
    area: float
    semi_axes: np.ndarray | None
    en: float
    en_ciocarlie: float
    clipped: bool
    quadric: QuadricContact
    patch: object = field(repr=False)
    seen_fraction: float | None = None


@dataclass(frozen=True)
class GraspQuality:
    """Quality values of one grasp; epsilons dimensionless, forces in N.

    ``*_status`` strings come from the quality engine (``"optimal"``,
    ``"not_force_closure"``, ``"max_iterations"``, ``"infeasible"``, ...).
    """

    epsilon: float
    epsilon_bounds: tuple
    epsilon_status: str
    epsilon_ciocarlie: float
    epsilon_ciocarlie_bounds: tuple
    epsilon_ciocarlie_status: str
    epsilon_point: float
    epsilon_point_status: str
    epsilon_fc: float
    min_grip_force: float
    min_grip_force_status: str


@dataclass(frozen=True)
class Candidate:
    """One grasp candidate and its outcome (SI units).

    Attributes
    ----------
    index : int
        Position in :attr:`PlanResult.candidates` (generation order).
    posture : Posture
    status : str
        One of :data:`STATUSES`.
    rank : int or None
        1 for the best ``ok`` candidate; None unless ``ok``.
    position : (3,) ndarray
        Grasp centre: midway between the pressed pad faces (the posture's centre before
        the pads touch the mesh), m.
    approach, closing : (3,) ndarray
    opening : float
        Distance between the pad faces when they touch (the mesh when computed, the quadric
        otherwise), m.
    contacts : tuple of ContactResult
        Finger 1 (``+closing`` side) then finger 2; empty when no patch was computed.
    quality : GraspQuality or None
    collision_parts : tuple of str
        Colliding bodies for ``"collision"``.
    reason : str
        A short explanation of the status.
    boxes : list
        The gripper's bodies in the pressed pose (see :func:`gripper_boxes`); empty when
        the pads were never placed.
    flags : tuple of str
        Warnings that do not change the status: ``"unseen_contact"`` when a pad's patch
        lies mostly (``seen_fraction`` < :data:`MIN_SEEN_FRACTION`) on surface no point of
        the cloud observed, i.e. on the fitted quadric's extrapolation.
    """

    index: int
    posture: Posture
    status: str
    rank: int | None
    position: np.ndarray
    approach: np.ndarray
    closing: np.ndarray
    opening: float
    contacts: tuple
    quality: GraspQuality | None
    collision_parts: tuple
    reason: str
    boxes: list = field(default_factory=list, repr=False)
    flags: tuple = ()

    @property
    def segment_id(self) -> int:
        return self.posture.segment_id

    @property
    def surface(self) -> str:
        return self.posture.surface


@dataclass(frozen=True)
class ObjectProperties:
    """Mass properties used by the quality metrics (SI units).

    Attributes
    ----------
    center_of_mass : (3,) ndarray
        m.
    center_source : str
        ``"volume"`` (uniform density over a closed mesh), ``"surface"`` (area centroid
        of an open mesh) or ``"convex_hull"`` (a point cloud planned on without a mesh:
        uniform density over the points' convex hull).
    volume : float
        m³ (of the convex hull when the mesh is open).
    mass : float
        kg.
    density : float
        kg/m³.
    torque_scale : float
        Largest distance from the centre of mass to a mesh vertex, m.
    """

    center_of_mass: np.ndarray
    center_source: str
    volume: float
    mass: float
    density: float
    torque_scale: float


@dataclass(frozen=True)
class PlanResult:
    """Result of :func:`plan`.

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
        A summary; says clearly when the mesh has no graspable region.
    timings : dict
        Seconds spent per stage.
    """

    segmentation: Segmentation
    gripper: Gripper
    settings: PlanSettings
    object: ObjectProperties
    candidates: list
    ranked: list
    targets: tuple
    message: str
    timings: dict

    @property
    def loaded(self) -> LoadedMesh:
        return self.segmentation.loaded

    def best(self, k: int | None = None) -> list:
        """The ``k`` best ``ok`` candidates (all when ``k`` is None)."""
        return list(self.ranked if k is None else self.ranked[:k])

    def counts(self) -> dict:
        """Number of candidates per status."""
        return {s: sum(c.status == s for c in self.candidates) for s in STATUSES}


def object_properties(mesh, density: float = WATER_DENSITY) -> ObjectProperties:
    """Centre of mass, mass and torque scale of a mesh in metres (see :class:`ObjectProperties`)."""
    density = positive_finite_float("density", density)
    volume = float(mesh.volume) if mesh.is_watertight else float("nan")
    if mesh.is_watertight and volume > 0:
        center, source = np.asarray(mesh.center_mass, dtype=float), "volume"
    else:
        areas = mesh.area_faces
        center = (mesh.triangles_center * areas[:, None]).sum(axis=0) / areas.sum()
        source = "surface"
        volume = float(mesh.convex_hull.volume)
    scale = float(np.max(np.linalg.norm(mesh.vertices - center, axis=1)))
    return ObjectProperties(center, source, volume, density * volume, density, scale)


# --------------------------------------------------------------------------------------
# Pads and patches
# --------------------------------------------------------------------------------------


def initial_pads(posture: Posture, gripper: Gripper) -> tuple:
    """The two pads placed on the quadric: finger 1 at ``+half_width`` along ``closing``."""
    c, w = posture.closing, posture.across
    offset = posture.half_width * c
    return (Pad(posture.position + offset, -c, w, gripper.pad_width, gripper.pad_height),
            Pad(posture.position - offset, c, w, gripper.pad_width, gripper.pad_height))


def quadric_contact(segment, posture: Posture, pad: Pad, gripper: Gripper,
                    resolution: int) -> QuadricContact:
    """The patch on the fitted quadric: closed form where it is exact, else numerical."""
    d = gripper.press_depth
    k_width, k_height = posture.curvatures
    half_w, half_h = 0.5 * gripper.pad_width, 0.5 * gripper.pad_height
    if posture.surface == ELLIPTIC_CYLINDER:
        if k_height > 0:
            across = math.sqrt(2 * d / k_height)
            region_end = 0.5 * float(segment.extent[2]) - abs(posture.height)
            along = min(half_w, region_end) if region_end > 0 else half_w
            if across <= half_h:
                return QuadricContact("strip", 4 * across * along, None,
                                      np.array([across, along]),
                                      float(eccentricity_strip(across, along)))
    elif k_width > 0 and k_height > 0:
        a_w, a_h = math.sqrt(2 * d / k_width), math.sqrt(2 * d / k_height)
        if a_w <= half_w and a_h <= half_h:
            return QuadricContact("ellipse", math.pi * a_w * a_h, np.sort([a_w, a_h]), None,
                                  float(eccentricity_ellipse(a_w, a_h, "exact")))
    patch = quadric_contact_patch(segment.coefficients, pad, d, resolution)
    semi = None if patch.clipped else np.asarray(patch.semi_axes, dtype=float)
    return QuadricContact("numerical", float(patch.area), semi, None,
                          float(patch.eccentricity))


def faces_under_pad(mesh, pad: Pad) -> np.ndarray:
    """Faces whose projection along the pad normal may overlap the pad (a superset).

    Every ray the patch model casts is parallel to the pad normal and starts inside the
    pad's rectangle, so only these faces can be hit; cropping to them changes no gap.
    """
    local = (np.asarray(mesh.vertices) - pad.center) @ np.stack([pad.width_axis,
                                                                 pad.height_axis]).T
    corners = local[mesh.faces]
    low, high = corners.min(axis=1), corners.max(axis=1)
    half = np.array([pad.width, pad.height]) * (0.5 + 1e-9)
    return np.flatnonzero(np.all((high >= -half) & (low <= half), axis=1))


def mesh_contact(mesh, segment, posture, pad, gripper, resolution) -> ContactResult:
    """One pad's Winkler patch on the real mesh, with the quadric's patch beside it."""
    import trimesh

    under = faces_under_pad(mesh, pad)
    # An empty crop keeps one face so the patch model sees a mesh (and reports no contact).
    cropped = trimesh.Trimesh(mesh.vertices, mesh.faces[under if len(under) else [0]],
                              process=False, validate=False)
    if not len(under):
        cropped = trimesh.Trimesh(mesh.vertices + 1e9, mesh.faces[:1], process=False,
                                  validate=False)
    patch = contact_patch(cropped, pad, gripper.press_depth, resolution,
                          slide_to_contact=True)
    quadric = quadric_contact(segment, posture, pad, gripper, resolution)
    area = float(patch.area)
    elliptic = patch.in_contact and not patch.clipped and posture.surface != ELLIPTIC_CYLINDER
    return ContactResult(
        point=np.asarray(patch.center_of_pressure, dtype=float),
        normal=np.asarray(pad.normal, dtype=float),
        in_contact=bool(patch.in_contact),
        area=area,
        semi_axes=np.asarray(patch.semi_axes, dtype=float) if elliptic else None,
        en=float(patch.eccentricity),
        en_ciocarlie=8.0 / 15.0 * math.sqrt(area / math.pi),
        clipped=bool(patch.clipped),
        quadric=quadric,
        patch=patch,
    )


# --------------------------------------------------------------------------------------
# Quality
# --------------------------------------------------------------------------------------


def grasp_quality(contacts, props: ObjectProperties, mu: float, settings: PlanSettings
                  ) -> GraspQuality:
    """The quality values of a two-pad grasp (see the module docstring)."""
    com, scale = props.center_of_mass, props.torque_scale

    def ball(ens, model):
        chosen = [Contact(c.point, c.normal, mu, en, model) for c, en in zip(contacts, ens,
                                                                             strict=True)]
        result = wrench_ball(chosen, com, scale, norm="L1", tol=settings.epsilon_tol,
                             max_iterations=settings.epsilon_iterations)
        return float(result.value), (float(result.lower), float(result.upper)), result.status

    soft = [Contact(c.point, c.normal, mu, c.en, "soft") for c in contacts]
    epsilon = ball([c.en for c in contacts], "soft")
    ciocarlie = ball([c.en_ciocarlie for c in contacts], "soft")
    point = ball([0.0, 0.0], "hard")
    fc = ferrari_canny(soft, com, scale, norm="L1", edges=FC_EDGES)
    weight = props.mass * STANDARD_GRAVITY * np.asarray(settings.gravity, dtype=float)
    effort = min_effort(soft, np.r_[weight, 0.0, 0.0, 0.0], com, objective="max_normal")
    return GraspQuality(
        epsilon=epsilon[0], epsilon_bounds=epsilon[1], epsilon_status=epsilon[2],
        epsilon_ciocarlie=ciocarlie[0], epsilon_ciocarlie_bounds=ciocarlie[1],
        epsilon_ciocarlie_status=ciocarlie[2],
        epsilon_point=point[0], epsilon_point_status=point[2],
        epsilon_fc=float(fc.value),
        min_grip_force=float(effort.value), min_grip_force_status=effort.status,
    )


# --------------------------------------------------------------------------------------
# The planner
# --------------------------------------------------------------------------------------


def plan(
    mesh_or_path,
    units: str | None = None,
    gripper: Gripper | None = None,
    mu: float | None = None,
    depth: float | None = None,
    threshold: float | None = None,
    targets=None,
    settings: PlanSettings | None = None,
    progress: bool = False,
) -> PlanResult:
    """Plan grasps of a parallel soft-pad gripper on a mesh (paper Sec. III-VII).

    Parameters
    ----------
    mesh_or_path : path, built-in object name, trimesh.Trimesh, LoadedMesh or Segmentation
        A Segmentation is used as it is (no new decomposition).
    units : {'m', 'cm', 'mm'}, optional
        Units of the input (default: m for files and meshes, mm for built-in objects).
    gripper : Gripper, optional
        Default :data:`softgrasp.gripper.DEFAULT_GRIPPER` (lengths in metres).
    mu : float, optional
        Friction coefficient; overrides ``gripper.mu``.
    depth : float, optional
        Press depth in the input's units; overrides ``gripper.press_depth``.
    threshold : float, optional
        Decomposition threshold (mean squared distance, input units²); see
        :func:`softgrasp.segmentation.decompose`.
    targets : sequence of int, optional
        Region ids to plan on; default every ellipsoid and elliptic cylinder. Ids of other
        types are ignored (they have no postures).
    settings : PlanSettings, optional
    progress : bool
        Show progress bars (decomposition and evaluation).

    Returns
    -------
    PlanResult
        Candidates (all statuses) and the ranked ``ok`` ones. A mesh without graspable
        regions gives no candidates and a message saying so; that is not an error.
    """
    timings = {}
    start = time.perf_counter()
    if isinstance(mesh_or_path, Segmentation):
        segmentation = mesh_or_path
        loaded = segmentation.loaded
    else:
        loaded = (mesh_or_path if isinstance(mesh_or_path, (LoadedMesh, LoadedCloud))
                  else load_surface(mesh_or_path, units))
        segmentation = decompose(loaded, threshold=threshold, progress=progress)
    timings["decompose"] = time.perf_counter() - start
    gripper = gripper or DEFAULT_GRIPPER
    if not isinstance(gripper, Gripper):
        raise ValueError(f"gripper: must be a softgrasp.gripper.Gripper, got {gripper!r}")
    changes = {}
    if mu is not None:
        changes["mu"] = mu
    if depth is not None:
        changes["press_depth"] = positive_finite_float("depth", depth) * loaded.scale
    if changes:
        gripper = gripper.replace(**changes)
    settings = settings or PlanSettings()
    surface = _planning_surface(segmentation)

    segments = segmentation.segments
    if targets is None:
        chosen = [s for s in segments if s.type in GRASPABLE_TYPES]
    else:
        ids = []
        for t in targets:
            if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or not (
                    0 <= t < len(segments)):
                raise ValueError(f"targets: {t!r} is not a region id (0..{len(segments) - 1})")
            ids.append(int(t))
        chosen = [segments[i] for i in dict.fromkeys(ids)]
    postures = generate_postures(chosen)
    target_ids = tuple(s.id for s in chosen if s.type in GRASPABLE_TYPES)

    t0 = time.perf_counter()
    props = surface.object_properties(settings.density)
    timings["mass_properties"] = time.perf_counter() - t0
    if not postures:
        kinds = sorted({s.type for s in segments})
        message = (f"no graspable region: the decomposition found {len(segments)} regions "
                   f"({', '.join(kinds)}) but no ellipsoid or elliptic cylinder"
                   + (" among the targets" if targets is not None else "")
                   + "; nothing to plan")
        timings["total"] = time.perf_counter() - start
        return PlanResult(segmentation, gripper, settings, props, [], [], target_ids, message,
                          timings)

    evaluator = _Evaluator(surface, segments, gripper, settings, props)
    candidates = evaluator.run(postures, progress)
    timings.update(evaluator.timings)

    ok = sorted((c for c in candidates if c.status == "ok"),
                key=lambda c: (-c.quality.epsilon, -c.quality.epsilon_fc, c.index))
    rank_of = {c.index: r for r, c in enumerate(ok, start=1)}
    candidates = [_with_rank(c, rank_of.get(c.index)) for c in candidates]
    ranked = [candidates[c.index] for c in ok]
    counts = {s: sum(c.status == s for c in candidates) for s in STATUSES}
    message = (f"{len(candidates)} candidates on {len(target_ids)} regions: "
               + ", ".join(f"{n} {s}" for s, n in counts.items() if n))
    if not ranked:
        message += "; no candidate passed"
    unseen = sum("unseen_contact" in c.flags for c in candidates if c.status == "ok")
    if unseen:
        message += f"; {unseen} ok candidates touch mostly unseen surface (flagged)"
    timings["total"] = time.perf_counter() - start
    return PlanResult(segmentation, gripper, settings, props, candidates, ranked, target_ids,
                      message, timings)


def _with_rank(candidate: Candidate, rank) -> Candidate:
    from dataclasses import replace

    return replace(candidate, rank=rank)


class _Evaluator:
    """Evaluates candidates, sharing work between postures that place the pads alike."""

    def __init__(self, surface, segments, gripper, settings, props):
        self.surface, self.segments, self.gripper = surface, segments, gripper
        self.settings, self.props = settings, props
        self.seam = (0.5 * gripper.press_depth if settings.seam_tolerance is None
                     else float(settings.seam_tolerance))
        self._collider = None
        self._target_masks = {}
        self.timings = {"patches": 0.0, "collision": 0.0, "quality": 0.0}

    @property
    def collider(self):
        if self._collider is None:
            t0 = time.perf_counter()
            self._collider = self.surface.collider()
            self.timings["collision"] += time.perf_counter() - t0
        return self._collider

    def run(self, postures, progress):
        groups = {}
        for index, posture in enumerate(postures):
            groups.setdefault(posture.geometry_key, []).append(index)
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(postures), desc="evaluating grasps", unit="grasp",
                       leave=False)
        out = [None] * len(postures)
        for members in groups.values():
            for index, candidate in self._group(postures, members):
                out[index] = candidate
            if bar is not None:
                bar.update(len(members))
        if bar is not None:
            bar.close()
        return out

    def _group(self, postures, members):
        g = self.gripper
        limit = 1.0 / g.min_contact_radius
        first = postures[members[0]]
        segment = self.segments[first.segment_id]
        results, pending = [], []
        for index in members:
            p = postures[index]
            if p.opening > g.max_opening:
                results.append((index, self._early(index, p, "too_wide",
                                f"the quadric is {p.opening:.4g} m wide along the closing "
                                f"direction; the gripper opens {g.max_opening:.4g} m")))
            elif float(np.max(p.curvatures)) > limit:
                results.append((index, self._early(index, p, "too_sharp",
                                f"curvature {float(np.max(p.curvatures)):.4g} 1/m at the "
                                f"contact exceeds 1/min_contact_radius = {limit:.4g} 1/m")))
            else:
                pending.append(index)
        if not pending:
            return results

        # Every pending member puts its pads where the first does (possibly swapped).
        t0 = time.perf_counter()
        pads = initial_pads(first, g)
        contacts = tuple(self.surface.contact(segment, first, pad, g,
                                              self.settings.resolution) for pad in pads)
        self.timings["patches"] += time.perf_counter() - t0
        c = first.closing
        if not all(ct.in_contact for ct in contacts):
            missing = [i + 1 for i, ct in enumerate(contacts) if not ct.in_contact]
            for index in pending:
                results.append((index, self._finish(index, postures[index], first, contacts,
                                None, "no_contact", (),
                                f"pad {' and '.join(map(str, missing))} meets no surface "
                                f"of the mesh")))
            return results
        offsets = [ct.patch.slide_offset for ct in contacts]
        touch = np.array([first.half_width - offsets[0], -first.half_width + offsets[1]])
        opening = float(touch[0] - touch[1])
        faces = touch + np.array([-g.press_depth, g.press_depth])
        if opening > g.max_opening:
            for index in pending:
                results.append((index, self._finish(index, postures[index], first, contacts,
                                faces, "too_wide", (),
                                f"the pads touch the mesh {opening:.4g} m apart; the gripper "
                                f"opens {g.max_opening:.4g} m", opening)))
            return results

        target = self._target_mask(segment)
        reports = {}
        evaluated = None
        for index in pending:
            p = postures[index]
            sign = 1.0 if p.approach @ first.approach > 0 else -1.0
            if sign not in reports:
                t0 = time.perf_counter()
                boxes = gripper_boxes(g, first.position, sign * first.approach, c, faces)
                reports[sign] = (check_gripper(self.collider, boxes, target, self.seam,
                                               surface=segment,
                                               mesh=self.surface.elements), boxes)
                self.timings["collision"] += time.perf_counter() - t0
            report, _ = reports[sign]
            if report.collided:
                parts = report.parts
                if p.closing @ c < 0:  # the fingers swap
                    parts = tuple(_swap_finger(n) for n in parts)
                results.append((index, self._finish(index, p, first, contacts, faces,
                                "collision", parts,
                                f"{', '.join(parts)} overlap{'s' if len(parts) == 1 else ''} "
                                f"{len(report.faces)} {self.surface.element_name} outside "
                                f"the pressed patches",
                                opening)))
                continue
            if evaluated is None:
                t0 = time.perf_counter()
                evaluated = grasp_quality(contacts, self.props, g.mu, self.settings)
                self.timings["quality"] += time.perf_counter() - t0
            results.append((index, self._finish(index, p, first, contacts, faces, "ok", (),
                                                "evaluated", opening, evaluated)))
        return results

    def _target_mask(self, segment):
        if segment.id not in self._target_masks:
            self._target_masks[segment.id] = self.surface.target_mask(segment)
        return self._target_masks[segment.id]

    def _early(self, index, posture, status, reason):
        return Candidate(index, posture, status, None, posture.position.copy(),
                         posture.approach.copy(), posture.closing.copy(), posture.opening,
                         (), None, (), reason)

    def _finish(self, index, posture, first, contacts, faces, status, parts, reason,
                opening=None, quality=None):
        """A candidate from its group's shared pads (swapped when its closing is reversed)."""
        c = first.closing
        flipped = posture.closing @ c < 0
        ordered = tuple(reversed(contacts)) if flipped else contacts
        if faces is None:
            position = posture.position.copy()
            boxes = []
            opening = posture.opening if opening is None else opening
        else:
            position = first.position + 0.5 * float(faces[0] + faces[1]) * c
            own_faces = -faces[::-1] if flipped else faces
            boxes = gripper_boxes(self.gripper, first.position, posture.approach,
                                  posture.closing, own_faces)
        flags = ("unseen_contact",) if any(
            c.seen_fraction is not None and c.seen_fraction < MIN_SEEN_FRACTION
            for c in ordered) else ()
        return Candidate(index, posture, status, None, position, posture.approach.copy(),
                         posture.closing.copy(), float(opening), ordered, quality, parts,
                         reason, boxes, flags)


def _swap_finger(name: str) -> str:
    return {"pad1": "pad2", "pad2": "pad1", "finger1": "finger2",
            "finger2": "finger1"}.get(name, name)


# --------------------------------------------------------------------------------------
# The surface the pads touch and the gripper must miss: a mesh, or a point cloud
# --------------------------------------------------------------------------------------

MIN_SEEN_FRACTION = 0.5
"""A contact whose patch has less than this fraction of its load on observed surface is
flagged ``"unseen_contact"``."""


def _planning_surface(segmentation: Segmentation):
    if getattr(segmentation.loaded, "element", "face") == "point":
        return _CloudSurface(segmentation.loaded, segmentation.face_labels)
    return _MeshSurface(segmentation.mesh, segmentation.face_labels)


class _MeshSurface:
    """A triangle mesh: FCL collisions, Winkler patches on the mesh; regions are faces."""

    element_name = "faces"

    def __init__(self, mesh, face_labels):
        self.mesh, self.labels = mesh, face_labels

    @property
    def elements(self):
        return self.mesh

    def collider(self):
        return MeshCollider(self.mesh)

    def target_mask(self, segment) -> np.ndarray:
        return self.labels == segment.id

    def contact(self, segment, posture, pad, gripper, resolution) -> ContactResult:
        return mesh_contact(self.mesh, segment, posture, pad, gripper, resolution)

    def object_properties(self, density) -> ObjectProperties:
        return object_properties(self.mesh, density)


class _CloudSurface(_MeshSurface):
    """A point cloud (:class:`softgrasp.pointcloud.LoadedCloud`).

    With a reconstructed mesh (``CloudOptions.reconstruct``) collisions and patches are
    the mesh's, and each face belongs to the region of its nearest point. Without one the
    collision test is against the points themselves (:class:`PointCollider`: a point
    inside a gripper body collides, with the same pressed-patch and seam rules as faces)
    and the patch is the Winkler patch on the region's fitted quadric, slid to touch it;
    the mass properties are the convex hull's (uniform density).

    Either way each contact reports ``seen_fraction``: the share of its load
    (interpenetration integral) at patch points within ``max(2 spacing, 3 σ)`` of an
    observed point. On a single view the far side of a region is the quadric's
    extrapolation, and a pad there is flagged rather than trusted.
    """

    def __init__(self, cloud, point_labels):
        from scipy.spatial import cKDTree

        self.cloud = cloud
        self.tree = cKDTree(cloud.points)
        self.seen_radius = max(2.0 * cloud.spacing, 3.0 * cloud.noise)
        self.mesh = cloud.mesh
        if self.mesh is None:
            self.labels = point_labels
            self.element_name = "points"
        else:
            _, nearest = self.tree.query(self.mesh.triangles_center)
            self.labels = point_labels[nearest]

    @property
    def elements(self):
        return self.cloud.points if self.mesh is None else self.mesh

    def collider(self):
        return PointCollider(self.cloud.points) if self.mesh is None else MeshCollider(
            self.mesh)

    def contact(self, segment, posture, pad, gripper, resolution) -> ContactResult:
        from dataclasses import replace

        if self.mesh is not None:
            result = mesh_contact(self.mesh, segment, posture, pad, gripper, resolution)
        else:
            patch = quadric_contact_patch(segment.coefficients, pad, gripper.press_depth,
                                          resolution, slide_to_contact=True)
            area = float(patch.area)
            elliptic = (patch.in_contact and not patch.clipped
                        and posture.surface != ELLIPTIC_CYLINDER)
            result = ContactResult(
                point=np.asarray(patch.center_of_pressure, dtype=float),
                normal=np.asarray(pad.normal, dtype=float),
                in_contact=bool(patch.in_contact), area=area,
                semi_axes=np.asarray(patch.semi_axes, dtype=float) if elliptic else None,
                en=float(patch.eccentricity),
                en_ciocarlie=8.0 / 15.0 * math.sqrt(area / math.pi),
                clipped=bool(patch.clipped),
                quadric=quadric_contact(segment, posture, pad, gripper, resolution),
                patch=patch)
        return replace(result, seen_fraction=self.seen_fraction(result.patch))

    def seen_fraction(self, patch) -> float | None:
        """Share of the patch's load within ``seen_radius`` of an observed point."""
        if not patch.in_contact:
            return None
        xi, eta = np.meshgrid(patch.grid_x, patch.grid_y)
        delta = patch.interpenetration
        mask = delta > 0
        along = patch.slide_offset + patch.depth - delta[mask]
        points = patch.pad.to_world(xi[mask], eta[mask], along)
        distance, _ = self.tree.query(points, distance_upper_bound=self.seen_radius)
        weight = delta[mask]
        return float(weight[np.isfinite(distance)].sum() / weight.sum())

    def object_properties(self, density) -> ObjectProperties:
        from dataclasses import replace

        import trimesh

        if self.mesh is not None:
            return object_properties(self.mesh, density)
        hull = trimesh.convex.convex_hull(self.cloud.points)
        return replace(object_properties(hull, density), center_source="convex_hull")
