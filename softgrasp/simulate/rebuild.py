"""Rebuild a planned grasp for the simulator: from a candidate and its surface, or a plan.

:func:`grasp_from_candidate` takes the plan model itself (a
:class:`~softgrasp.planner.Candidate`, the surface it was planned on, the gripper, the
object's mass properties and the settings); :func:`grasp_from_plan` is the adapter for a
plan JSON, its dict or a :class:`~softgrasp.planner.PlanResult`: it checks that the
document has what the simulation needs (naming any missing field), reads it with
:func:`softgrasp.plan_json.plan_from_dict` and reloads the object from the plan's
``source``.

Two kinds of collision piece (``pieces``): ``"mesh"`` (default) collides each pad with the
convex hull of the object's vertices under it (the first touch of a flat pad is on that
hull), so MuJoCo's contact point is where the rigid mesh first touches the pad (where
that touch is a line or a face, a faceted cylinder, one contact point would land anywhere
on it, and the pad gets a probe instead: ``pieces_used``); ``"probe"`` puts a sphere
tangent to the pad at the planned contact point (the Winkler centre of pressure), which
checks the quality model alone.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import trimesh

from ..gripper import Gripper
from ..plan_json import PlanRecord, plan_from_dict, read_plan_data
from ..planner import Candidate, PlanResult, PlanSettings
from ..quality import Contact
from ..report import SCHEMA_VERSION
from ..surface import ObjectProperties, Surface, SurfaceError, load_surface
from ..units import unit_scale
from .scene import CONTACT_PIECES, GraspScene, PadSpec

__all__ = ["LINE_TOUCH", "TOUCH_TOLERANCE", "PlanFieldError", "PlannedGrasp",
           "grasp_from_candidate", "grasp_from_plan"]

# Vertices within this fraction of the press depth of the first touch touch with it (MuJoCo's
# stiff contacts penetrate about 0.1-0.2 mm); spread over more than this fraction of the
# pad's smaller side, they make a line or face touch.
TOUCH_TOLERANCE = 0.05
LINE_TOUCH = 0.25


class PlanFieldError(ValueError):
    """A plan that lacks what the simulation needs; the message names the field."""


def _field(data, path: str, where: str = "plan"):
    value = data
    for key in path.split("."):
        if not isinstance(value, dict) or key not in value or value[key] is None:
            raise PlanFieldError(f"{where}: missing field {path!r}, which the simulation "
                                 f"needs (is this the JSON of 'softgrasp plan'?)")
        value = value[key]
    return value


def _vector_field(data, path: str, where: str, size: int = 3) -> np.ndarray:
    value = _field(data, path, where)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PlanFieldError(f"{where}: field {path!r} must be {size} numbers, "
                             f"got {value!r}") from None
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise PlanFieldError(f"{where}: field {path!r} must be {size} finite numbers, "
                             f"got {value!r}")
    return array


def _number_field(data, path: str, where: str, positive: bool = True) -> float:
    value = _field(data, path, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value) or (positive and value <= 0):
        kind = "a positive number" if positive else "a number"
        raise PlanFieldError(f"{where}: field {path!r} must be {kind}, got {value!r}")
    return float(value)


def _candidate(data: dict, rank) -> dict:
    if isinstance(rank, bool) or not isinstance(rank, (int, np.integer)):
        raise PlanFieldError(f"candidate: the rank must be an integer >= 1, got {rank!r}")
    candidates = _field(data, "candidates")
    if not isinstance(candidates, list):
        raise PlanFieldError(f"plan: field 'candidates' must be a list, got {candidates!r}")
    ranks = sorted(int(c["rank"]) for c in candidates
                   if isinstance(c, dict) and isinstance(c.get("rank"), int))
    for c in candidates:
        if isinstance(c, dict) and c.get("rank") == rank:
            return c
    available = f"ranks 1..{ranks[-1]}" if ranks else "no ranked (ok) candidate"
    raise PlanFieldError(f"candidate: rank {rank!r} is not in the plan ({available})")


def _inertia(surface: Surface, mass: float, center: np.ndarray) -> np.ndarray:
    """Inertia about ``center`` (kg·m²) of the solid object (its points' convex hull when
    the surface is no closed mesh)."""
    mesh = surface.contact_mesh
    if mesh is None or not mesh.is_watertight:
        mesh = trimesh.convex.convex_hull(surface.points)
    unit = mesh.moment_inertia  # density 1, about mesh.center_mass
    volume = float(mesh.volume)
    offset = np.asarray(center, dtype=float) - np.asarray(mesh.center_mass, dtype=float)
    inertia = unit * (mass / volume)
    return inertia + mass * (offset @ offset * np.eye(3) - np.outer(offset, offset))


def _mesh_piece(vertices: np.ndarray, position, closing, across, approach, width, height,
                outward: float, band: float):
    """Vertices under a pad's footprint within ``band`` of its first touch, and the touch.

    ``outward`` is +1 for the pad on the ``+closing`` side. Returns ``(piece, touch,
    reason)`` with ``touch`` the pad face's coordinate along ``closing``; ``piece`` is
    None, with the ``reason``, when no solid piece of at least four non-coplanar points
    lies under the pad, or when the mesh first touches the pad along a line or a face
    (a faceted cylinder): MuJoCo's one contact point would then land anywhere on it.
    """
    from scipy.spatial import ConvexHull, QhullError

    rel = vertices - position
    inside = (np.abs(rel @ across) <= 0.5 * width) & (np.abs(rel @ approach) <= 0.5 * height)
    along = outward * (rel[inside] @ closing)
    if along.size == 0:
        return None, None, "no mesh vertex under the pad"
    top = float(along.max())
    touching = vertices[inside][along >= top - TOUCH_TOLERANCE * band]
    spread = float(np.max(np.linalg.norm(touching - touching[0], axis=1)))
    if spread > LINE_TOUCH * min(width, height):
        return None, float(position @ closing + outward * top), (
            f"the mesh touches the pad along a line or face {spread * 1e3:.1f} mm long")
    for widen in (1, 2, 4, 8):
        chosen = vertices[inside][along >= top - widen * band]
        if len(chosen) >= 4:
            try:
                hull = ConvexHull(chosen)
            except QhullError:
                continue
            return chosen[hull.vertices], float(position @ closing + outward * top), ""
    return None, float(position @ closing + outward * top), "no solid piece under the pad"


@dataclass(frozen=True)
class PlannedGrasp:
    """What the plan says about one candidate, in SI units (see :func:`grasp_from_candidate`).

    Attributes
    ----------
    scene : GraspScene
        The one-contact scene (pads, object, collision pieces).
    contacts : tuple of Contact
        The plan's soft contacts (point, normal, ``mu``, ``en``): the predictions' input.
    pieces_used : tuple of str
        Per pad, what its one-contact scene touches: ``"mesh"`` or ``"probe"``.
    fallbacks : tuple of str
        One line per pad whose requested pieces could not be used, saying why.
    surface : Surface or None
        The object the candidate was planned on (engines that press the mesh itself
        read its ``contact_mesh``).
    press_depth : float
        The gripper's planned press past touching, m.
    """

    scene: GraspScene
    contacts: tuple
    min_grip_force: float
    epsilon: float
    epsilon_tol: float
    epsilon_iterations: int
    rank: int
    index: int
    source: str
    units: str
    notes: tuple
    pieces_used: tuple = ("probe", "probe")
    fallbacks: tuple = ()
    # The object and gripper as planned, for engines that press pads into the mesh
    # themselves (the bed, Drake); None when the grasp was built by hand.
    surface: Surface | None = field(default=None, repr=False, compare=False)
    press_depth: float = 0.002
    gripper: Gripper | None = field(default=None, repr=False, compare=False)


def grasp_from_candidate(candidate: Candidate, surface: Surface, gripper: Gripper,
                         props: ObjectProperties, settings: PlanSettings,
                         pieces: str = "mesh", source: str | None = None) -> PlannedGrasp:
    """Rebuild an ``ok`` candidate as a :class:`GraspScene` (SI units).

    Parameters
    ----------
    candidate : Candidate
        With both contacts measured and its quality.
    surface : Surface
        The object it was planned on (its points give the collision pieces and, with the
        mass, the inertia).
    gripper : Gripper
    props : ObjectProperties
        Mass and centre of mass as planned.
    settings : PlanSettings
        Gravity and the epsilon tolerance and budget as planned.
    pieces : {"mesh", "probe"}
        Collision pieces (see the module docstring).
    source : str, optional
        The object's name in the report (default: the surface's source).
    """
    if pieces not in CONTACT_PIECES:
        raise ValueError(f"pieces: must be one of {CONTACT_PIECES}, got {pieces!r}")
    if candidate.status != "ok" or candidate.quality is None:
        raise PlanFieldError(f"candidate {candidate.index}: status {candidate.status!r}, "
                             "only 'ok' candidates can be simulated")
    g = gripper
    approach, closing = candidate.approach, candidate.closing
    across = np.cross(approach, closing)
    vertices = np.asarray(surface.points, dtype=float)
    curvatures = np.asarray(candidate.curvatures, dtype=float)
    probe_radius = float(np.clip(1.0 / max(float(np.max(curvatures)), 1e-9), 1e-3, 0.1))
    pads, contacts, notes, pieces_used, fallbacks = [], [], [], [], []
    for i, contact in enumerate(candidate.contacts, start=1):
        if contact.en is None:
            raise PlanFieldError(f"candidate {candidate.index}, contact {i}: no measured e_n")
        en = float(contact.en)
        normal = np.asarray(contact.normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        point = np.asarray(contact.point, dtype=float)
        piece, touch, used = None, float(point @ closing), "probe"
        if pieces == "mesh":
            piece, mesh_touch, reason = _mesh_piece(
                vertices, candidate.position, closing, across, approach, g.pad_width,
                g.pad_height, 1.0 if i == 1 else -1.0, g.press_depth)
            if piece is None:
                notes.append(f"pad {i}: {reason}; a probe sphere at the planned contact "
                             f"point is used instead")
                fallbacks.append(f"pad {i}: mesh pieces fell back to a probe sphere: {reason}")
            else:
                touch, used = mesh_touch, "mesh"
        pieces_used.append(used)
        face = candidate.position + (touch - candidate.position @ closing) * closing
        pads.append(PadSpec(face, normal, across, g.pad_width, g.pad_height,
                            g.pad_thickness, g.mu, en, point, piece, probe_radius))
        contacts.append(Contact(point, normal, g.mu, en, "soft"))
    gravity = np.asarray(settings.gravity, dtype=float)
    name = source if source is not None else surface.source
    scene = GraspScene(props.mass, props.center_of_mass,
                       _inertia(surface, props.mass, props.center_of_mass),
                       gravity / np.linalg.norm(gravity), tuple(pads), props.torque_scale,
                       label=f"{os.path.basename(str(name))}_rank{candidate.rank}")
    q = candidate.quality
    return PlannedGrasp(scene, tuple(contacts), float(q.min_grip_force.value),
                        float(q.epsilon.value), settings.epsilon_tol,
                        settings.epsilon_iterations, int(candidate.rank or 0),
                        int(candidate.index), str(name), surface.units, tuple(notes),
                        tuple(pieces_used), tuple(fallbacks), surface, float(g.press_depth),
                        gripper)


_REQUIRED_PLAN_NUMBERS = ("gripper.pad_width", "gripper.pad_height", "gripper.pad_thickness",
                          "gripper.press_depth", "object.mass", "object.torque_scale")


def _check_document(data, rank) -> None:
    """Every field the simulation reads, present and well formed (PlanFieldError names
    the first that is not)."""
    if not isinstance(data, dict):
        raise PlanFieldError(f"plan: must be a JSON object, got {type(data).__name__}")
    version = data.get("schema_version")
    if version != SCHEMA_VERSION:
        raise PlanFieldError(f"plan: field 'schema_version' is {version!r}; this softgrasp "
                             f"reads plans of schema {SCHEMA_VERSION} (is this the JSON of "
                             "'softgrasp plan', from this version?)")
    try:
        unit_scale(_field(data, "units"))
    except ValueError as exc:
        raise PlanFieldError(f"plan: field 'units': {exc}") from None
    candidate = _candidate(data, rank)
    where = f"candidate rank {rank}"
    if candidate.get("status") != "ok":
        raise PlanFieldError(f"{where}: status {candidate.get('status')!r}, only 'ok' "
                             f"candidates can be simulated")
    for path in _REQUIRED_PLAN_NUMBERS:
        _number_field(data, path, "plan")
    _number_field(data, "gripper.mu", "plan", positive=False)
    _vector_field(data, "object.center_of_mass", "plan")
    _vector_field(data, "evaluation.gravity", "plan")
    for path in ("position", "approach", "closing"):
        _vector_field(candidate, path, where)
    contacts = _field(candidate, "contacts", where)
    if not isinstance(contacts, list) or len(contacts) != 2:
        raise PlanFieldError(f"{where}: field 'contacts' must list the two pads' contacts")
    for i, contact in enumerate(contacts):
        cw = f"{where}, contacts[{i}]"
        _vector_field(contact, "point", cw)
        _vector_field(contact, "normal", cw)
        _number_field(contact, "en", cw, positive=False)
    _number_field(candidate, "quality.min_grip_force", where)
    _number_field(candidate, "quality.epsilon", where, positive=False)


def _reload(record: PlanRecord, mesh) -> Surface:
    """The plan's object: ``mesh`` when given, else reloaded from its ``source``."""
    if mesh is not None:
        return load_surface(mesh, record.units)
    tried = [record.source]
    if record.folder and not os.path.isabs(record.source):
        tried.append(os.path.join(record.folder, record.source))
    error = None
    for path in tried:
        try:
            return load_surface(path, record.units)
        except SurfaceError as exc:
            error = exc
    raise PlanFieldError(f"plan: field 'source' ({record.source!r}) cannot be reloaded to "
                         f"rebuild the object: {error}")


def _check_contacts_on_surface(record: PlanRecord, surface: Surface, extent: float) -> None:
    """Every ranked candidate's contact points on the reloaded surface (within twice the
    press depth and 0.1 % of the object's size): a plan edited by hand, or planned on
    another mesh, must not be simulated as if it held."""
    points = [(c.rank, i, np.asarray(ct.point, dtype=float))
              for c in record.candidates if c.rank is not None
              for i, ct in enumerate(c.contacts) if ct.point is not None]
    if not points:
        return
    query = np.array([p for _, _, p in points])
    mesh = surface.contact_mesh
    if mesh is not None:
        _, distance, _ = trimesh.proximity.closest_point_naive(mesh, query)
    else:
        from scipy.spatial import cKDTree

        distance = cKDTree(np.asarray(surface.points)).query(query)[0]
    tolerance = 2.0 * record.gripper.press_depth + 1e-3 * extent
    far = int(np.argmax(distance))
    if distance[far] > tolerance:
        rank, pad, _ = points[far]
        k = 1.0 / surface.scale
        raise PlanFieldError(
            f"plan: candidate rank {rank}, contacts[{pad}].point is {distance[far] * k:.4g} "
            f"{record.units} from the reloaded surface (at most {tolerance * k:.3g} "
            f"{record.units} expected): the plan does not belong to this mesh")


def _check_same_object(record: PlanRecord, surface: Surface) -> None:
    if abs(surface.scale - unit_scale(record.units)) > 1e-12 * surface.scale:
        raise PlanFieldError(f"plan: field 'units' ({record.units!r}) differs from the "
                             f"mesh's ({surface.units!r})")
    extent = float(np.ptp(np.asarray(surface.points), axis=0).max())
    obj = record.object
    _check_contacts_on_surface(record, surface, extent)
    if obj.center_source == "given":  # the user's centre says nothing about the file
        return
    bodies = "all" if obj.bodies_used == obj.bodies else "main"
    center = surface.mass_properties(obj.density, bodies).center_of_mass
    if np.linalg.norm(center - record.object.center_of_mass) > 1e-6 * extent:
        raise PlanFieldError(f"plan: field 'source' ({record.source!r}) reloads to a "
                             f"mesh whose centre of mass is not the plan's "
                             f"object.center_of_mass; the file has changed")


def grasp_from_plan(
    plan: str | os.PathLike | dict | PlanResult, rank: int, pieces: str = "mesh",
    mesh: Surface | trimesh.Trimesh | str | os.PathLike | None = None,
) -> PlannedGrasp:
    """Rebuild candidate ``rank`` of a plan as a :class:`GraspScene` (SI units).

    Parameters
    ----------
    plan : path, dict or PlanResult
    rank : int
        The candidate's rank (1 = best).
    pieces : {"mesh", "probe"}
        Collision pieces (see the module docstring).
    mesh : Surface, trimesh.Trimesh or path, optional
        The object, when it should not be reloaded from the plan's ``source``.

    Raises
    ------
    PlanFieldError
        A missing or malformed field (named), a rank not in the plan, an object that
        cannot be reloaded or does not match the plan.
    """
    if pieces not in CONTACT_PIECES:
        raise ValueError(f"pieces: must be one of {CONTACT_PIECES}, got {pieces!r}")
    if isinstance(plan, PlanResult):
        found = [c for c in plan.ranked if c.rank == rank]
        if not found:
            raise PlanFieldError(f"candidate: rank {rank!r} is not in the plan (ranks "
                                 f"1..{len(plan.ranked)})")
        surface = plan.surface if mesh is None else load_surface(mesh, plan.surface.units)
        return grasp_from_candidate(found[0], surface, plan.gripper, plan.object,
                                    plan.settings, pieces)
    try:
        data, folder = read_plan_data(plan)
    except ValueError as exc:
        raise PlanFieldError(str(exc)) from None
    _check_document(data, rank)
    record = plan_from_dict(data, folder)
    surface = _reload(record, mesh)
    _check_same_object(record, surface)
    return grasp_from_candidate(record.candidate(rank), surface, record.gripper,
                                record.object, record.settings, pieces, record.source)
