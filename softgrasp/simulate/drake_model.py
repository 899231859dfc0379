"""A planned grasp in Drake's hydroelastic contact: compliant box pads on the rigid object mesh.

Nothing here reads the plan's ``e_n``: each pad's torsional and tangential resistance is
what Drake's friction does on the contact surface between the pad and the object.

* **Object**: a free body with the plan's mass, centre of mass and inertia (body frame
  at the centre of mass, world-aligned). Its collision geometry is, per pad, a rigid
  hydroelastic surface mesh: the object's own triangles under the pad's footprint, cut
  exactly at the pad's edges, within the depth the pad can press, and subdivided until
  no edge exceeds ``resolution_hint``. The cut and the subdivision keep the mesh's exact
  shape; the subdivision gives Drake's friction enough quadrature points (one per contact
  polygon: a box face of two triangles would resist torsion at a handful of points).
  Piece ``i`` collides with pad ``i`` only.
* **Pads**: compliant hydroelastic boxes of thickness ``t`` (default ``max(pad_thickness,
  4 depth)``). Drake's pressure field in a box is ``E d / H`` at distance ``d`` from its
  nearest face, ``H`` half its smallest side (``t / 2``), so a press shallower than ``H``
  gives the Winkler bed ``p = k depth`` with ``k = E / H``. ``k`` is the plan's own: the
  stiffness for which the Winkler patch of the pad pressed ``press_depth`` into the mesh
  (:func:`softgrasp.contact.contact_patch`) carries the reference force, ``k = F /
  load_per_stiffness``, per pad. Within ``d`` of a side face, though, the nearest face
  is the side: there the field's gradient is along the pad's plane, and Drake's discrete
  solver keeps or drops such a polygon on the sign of a rounding error (it needs the
  gradient along the contact normal). A box of the pad's size pressed into a larger
  face so carries a band of arbitrary pressure around its edge (measured: 13 % less
  torsion on the built-in box). With ``sharp_edges`` (the default) the box is therefore
  ``t / 2`` wider than the pad on every side and the object's piece ends at the pad's
  edges: the pressure is the Winkler bed on the pad and zero beyond, as in the plan.
* **Gripper**: each pad on a prismatic joint along its normal from its pressed pose,
  the two coupled ``q1 = q2`` (a symmetric gripper on a fixed hand: ``p1 + p2`` is twice
  the motor force, ``p1 - p2`` whatever the load along the closing axis needs), pushed by
  a motor of the given force.
* **Contact**: Coulomb friction ``mu`` (Drake's discrete solvers use one coefficient),
  hydroelastic margin 0, Hunt-Crossley dissipation, the ``lagged`` discrete approximation
  (the convex SAP solver with lagged normal forces; the ``sap`` approximation misbehaves
  on spinning objects), polygon contact surfaces. Gravity acts on the object only, as an
  external force (the pads' weights would cancel through the coupling anyway).

Drake's pressure acts along the surface's normal and its friction on the curved surface,
where Winkler's normal force is the projection on the pad normal: on a curved patch
``int p dA`` exceeds the normal force (:func:`surface_integrals` reports both), and on a
patch cut by the pad's edge the pressure's sideways part need not cancel. Its friction is
regularised: a held contact creeps at up to about the ``stiction_tolerance`` (Drake's
default 1e-4 m/s; 1e-5 here), and a sliding one reaches ``mu`` only at many times that
speed. The slip tests (:mod:`softgrasp.simulate.drake_engine`) therefore read the load
the contacts resist (their wrench on the object, not the load applied) on its plateau,
once the object slides at ``slip_speed``.

SI units throughout (m, N, N·m, Pa). ``pydrake`` is imported only when a rig is built.
"""

from __future__ import annotations

import math
import types
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh

from ..contact import Pad, contact_patch
from ..planner.pads import faces_under_pad, patch_load_points
from .rebuild import PlannedGrasp

__all__ = ["DRAKE_INSTALL", "DrakeSettings", "DrakeUnavailable", "PadModel", "import_pydrake",
           "limit_load", "obj_text", "pad_models", "surface_integrals"]

DRAKE_INSTALL = "pip install 'softgrasp[drake]'"


class DrakeUnavailable(ImportError):
    """pydrake is not installed; the message says how to install it."""


def import_pydrake() -> types.ModuleType:
    """``pydrake.all``, or :class:`DrakeUnavailable` saying how to get it."""
    try:
        import pydrake.all as drake
    except ImportError as exc:
        raise DrakeUnavailable(f"the drake engine needs pydrake: {DRAKE_INSTALL} (or pip "
                               f"install drake); import failed: {exc}") from None
    return drake


@dataclass(frozen=True)
class DrakeSettings:
    """Numerical settings of the Drake slip tests (SI units).

    Attributes
    ----------
    time_step : float
        s, of Drake's discrete solver.
    stiction_tolerance : float
        m/s: the sliding speed at which Drake's regularised friction reaches ``mu`` (a
        held contact creeps at a fraction of it).
    resolution_hint : float or None
        m: the longest edge of the object's triangles under a pad (see the module
        docstring); None: an eighth of the square root of the pad's Winkler patch area
        (a few hundred contact polygons per pad).
    sharp_edges : bool
        Cut the object's piece at the pad's edges and widen the compliant box by half its
        thickness on each side (the default; see the module docstring); False: a box of
        the pad's size against the object's surface around it, whose edge band Drake
        handles inconsistently.
    pad_thickness : float or None
        m; None: ``max(gripper pad thickness, 4 press_depth)``. Must exceed twice the
        deepest press, or the box's pressure field stops growing with depth.
    hydroelastic_modulus : float or None
        Pa, the same for both pads; None: ``k H`` per pad, from the plan's Winkler
        stiffness (the normal use; a given modulus presses the pads to another depth).
    dissipation : float
        s/m, Hunt-Crossley dissipation of the pads.
    pad_mass, pad_damping : float
        kg per pad; N·s/m on each pad's joint (to settle the squeeze quickly).
    settle_time, gravity_time, hold_time, ramp_time : float
        s: squeeze without load, switch gravity on linearly, hold, ramp a load.
    ramp_overshoot : float
        A ramp goes to ``ramp_overshoot`` times the prediction (the grip test down to
        ``0.3`` of it from ``1.5``).
    slip_speed : float
        m/s: an object sliding faster has slipped: a hold failed, or a ramp stops and the
        load the contacts resist is read (well above the creep, a hundred times the
        stiction tolerance by default, where Drake's regularised friction has all but
        reached ``mu``: 0.1 % below it on a spinning patch).
    runaway_speed : float
        m/s: faster than this (centre speed plus angular speed times ``torque_scale``),
        the run has blown up.
    crop_margin : float
        The object's triangles kept for a pad reach this fraction of the pad's smaller
        side beyond its footprint.
    patch_resolution : int
        Grid intervals of the Winkler patch that sets each pad's stiffness.
    """

    time_step: float = 1e-3
    stiction_tolerance: float = 1e-5
    resolution_hint: float | None = None
    sharp_edges: bool = True
    pad_thickness: float | None = None
    hydroelastic_modulus: float | None = None
    dissipation: float = 5.0
    pad_mass: float = 0.05
    pad_damping: float = 5.0
    settle_time: float = 0.05
    gravity_time: float = 0.1
    hold_time: float = 0.25
    ramp_time: float = 1.0
    ramp_overshoot: float = 2.0
    slip_speed: float = 1e-3
    runaway_speed: float = 100.0
    crop_margin: float = 0.25
    patch_resolution: int = 96

    def __post_init__(self):
        for name in ("time_step", "stiction_tolerance", "pad_mass", "settle_time",
                     "gravity_time", "hold_time", "ramp_time", "slip_speed",
                     "runaway_speed"):
            _positive(name, getattr(self, name))
        for name in ("pad_thickness", "hydroelastic_modulus", "resolution_hint"):
            if getattr(self, name) is not None:
                _positive(name, getattr(self, name))
        for name in ("dissipation", "pad_damping", "crop_margin"):
            value = getattr(self, name)
            if not (_is_number(value) and value >= 0):
                raise ValueError(f"{name}: must be a number >= 0, got {value!r}")
        if not (_is_number(self.ramp_overshoot) and self.ramp_overshoot > 1):
            raise ValueError(f"ramp_overshoot: must exceed 1, got {self.ramp_overshoot!r}")
        if not self.slip_speed >= 10.0 * self.stiction_tolerance:
            raise ValueError(f"slip_speed: must be at least ten times stiction_tolerance "
                             f"({self.stiction_tolerance!r} m/s), got {self.slip_speed!r}")
        if isinstance(self.patch_resolution, bool) or not isinstance(
                self.patch_resolution, int) or self.patch_resolution < 8:
            raise ValueError(f"patch_resolution: must be an integer >= 8, got "
                             f"{self.patch_resolution!r}")


def _is_number(value) -> bool:
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _positive(name: str, value) -> None:
    if not (_is_number(value) and value > 0):
        raise ValueError(f"{name}: must be a positive number, got {value!r}")


@dataclass(frozen=True)
class PadModel:
    """One pad as Drake sees it (SI units, world = the object's mesh frame).

    Attributes
    ----------
    normal, across, height_axis : (3,) ndarray
        Pushing direction (into the object), width and height directions (unit).
    width, height, thickness : float
        The pad's sides, m.
    box_width, box_height : float
        The compliant box's sides across and along the height, m (the pad's, widened
        with ``sharp_edges``).
    face : (3,) ndarray
        Centre of the pad face pressed ``depth`` past the first touch, m (the joint's 0).
    depth : float
        Planned press depth, m.
    stiffness : float
        Winkler stiffness ``k``, N/m³ (Pa of pressure per m of press).
    modulus : float
        Drake's hydroelastic modulus ``E = k H``, Pa.
    field_depth : float
        ``H``, half the box's smallest side: the depth at which the field saturates, m.
    load_per_stiffness : float
        The Winkler patch's ``int delta dA`` at ``depth``, m³.
    winkler_en : float
        That patch's ``e_n``, m: the plan's model recomputed on the same mesh, reported
        beside Drake's (never given to Drake).
    clipped : bool
        The Winkler patch reaches the pad's edge.
    resolution_hint : float
        The longest edge of the piece's triangles, m.
    winkler_points, winkler_weights : ndarray
        The Winkler patch's grid nodes in contact (m, on the surface) and the reference
        force each carries (N, summing to it): the plan's pressure, for
        :func:`limit_load`.
    vertices, faces : ndarray
        The rigid piece of the object this pad touches: (n, 3) vertices (m, relative to
        the centre of mass) and (m, 3) triangles.
    contact_point : (3,) ndarray
        The planned contact point (where sliding speeds are measured), m.
    """

    normal: np.ndarray
    across: np.ndarray
    height_axis: np.ndarray
    width: float
    height: float
    thickness: float
    box_width: float
    box_height: float
    face: np.ndarray
    depth: float
    stiffness: float
    modulus: float
    field_depth: float
    load_per_stiffness: float
    winkler_en: float
    clipped: bool
    resolution_hint: float
    winkler_points: np.ndarray = field(repr=False)
    winkler_weights: np.ndarray = field(repr=False)
    vertices: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    contact_point: np.ndarray = field(repr=False)

    def rotation(self) -> np.ndarray:
        """Columns: the box's thickness axis (out of the object), across, height."""
        out = -self.normal
        return np.column_stack([out, self.across, np.cross(out, self.across)])


def _crop(mesh: trimesh.Trimesh, rotation: np.ndarray, origin: np.ndarray,
          low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The faces whose bounding box in the frame ``rotation`` (rows) at ``origin``
    overlaps the box ``[low, high]``, as their own vertices and faces."""
    local = (np.asarray(mesh.vertices) - origin) @ rotation.T
    corners = local[np.asarray(mesh.faces)]
    keep = np.all((corners.max(axis=1) >= low) & (corners.min(axis=1) <= high), axis=1)
    used, inverse = np.unique(np.asarray(mesh.faces)[keep], return_inverse=True)
    return np.asarray(mesh.vertices)[used], inverse.reshape(-1, 3)


def _piece(mesh: trimesh.Trimesh, pad: Pad, touch: np.ndarray, reach: float,
           settings: DrakeSettings, hint: float) -> tuple[np.ndarray, np.ndarray]:
    """The object's surface a pad can press: under its footprint (cut exactly at the
    pad's edges with ``sharp_edges``, else widened by ``crop_margin``) and within
    ``reach`` (m) of its first touch, subdivided to edges of at most ``hint`` (m)."""
    rotation = np.stack([pad.width_axis, pad.height_axis, pad.normal])
    half = np.array([0.5 * pad.width, 0.5 * pad.height])
    margin = 0.0 if settings.sharp_edges else settings.crop_margin * min(pad.width,
                                                                          pad.height)
    low = np.r_[-half - margin, -reach]
    high = np.r_[half + margin, reach]
    vertices, faces = _crop(mesh, rotation, touch, low, high)
    planes = [(-rotation[2], touch + reach * rotation[2])]
    if settings.sharp_edges:
        for axis, size in zip(rotation[:2], half, strict=True):
            planes += [(-axis, touch + size * axis), (axis, touch - size * axis)]
    for normal, origin in planes:
        if len(faces):
            vertices, faces = trimesh.intersections.slice_faces_plane(
                vertices, faces, normal, origin)[:2]
    if not len(faces):
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=int)
    vertices, faces = trimesh.remesh.subdivide_to_size(vertices, faces, hint, max_iter=20)
    return np.asarray(vertices, dtype=float), np.asarray(faces, dtype=int)


def _winkler_patch(mesh: trimesh.Trimesh, spec, depth: float, resolution: int):
    """The plan's Winkler patch of one pad: the pad brought along its normal from outside
    the object until it touches, then pressed ``depth`` (as the planner did; the scene's
    face is that touch, or for a probe the plane through the centre of pressure)."""
    normal = np.asarray(spec.normal, dtype=float)
    face = np.asarray(spec.face_center, dtype=float)
    back = float(np.max((face - np.asarray(mesh.vertices)) @ normal)) + depth
    pad = Pad(face - back * normal, normal, np.asarray(spec.across, dtype=float), spec.width,
              spec.height)
    under = faces_under_pad(mesh, pad)
    if not len(under):
        return pad, None
    local = trimesh.Trimesh(mesh.vertices, np.asarray(mesh.faces)[under], process=False,
                            validate=False)
    return pad, contact_patch(local, pad, depth, resolution, slide_to_contact=True)


def _trapezoid_weights(patch) -> np.ndarray:
    """(len(grid_y), len(grid_x)) trapezoidal-rule areas of a patch's grid nodes, m²."""
    def along(grid):
        grid = np.asarray(grid, dtype=float)
        if len(grid) < 2:
            return np.ones(len(grid))
        steps = np.diff(grid)
        return 0.5 * (np.r_[steps, 0.0] + np.r_[0.0, steps])

    return along(patch.grid_y)[:, None] * along(patch.grid_x)[None, :]


def pad_models(grasp: PlannedGrasp, force: float, settings: DrakeSettings) -> tuple:
    """Both pads of a planned grasp, stiff enough that ``force`` (N) presses each to the
    planned depth on the Winkler bed of its patch (see the module docstring)."""
    surface, gripper = grasp.surface, grasp.gripper
    if surface is None or gripper is None:
        raise ValueError("the drake engine needs the planned object and gripper: build the "
                         "grasp with grasp_from_plan or grasp_from_candidate")
    mesh = surface.contact_mesh
    if mesh is None:
        raise ValueError(f"the drake engine presses pads into a triangle mesh; "
                         f"{surface.source!r} has none (a point cloud without a mesh)")
    depth = float(gripper.press_depth)
    com = np.asarray(grasp.scene.center_of_mass, dtype=float)
    pads = []
    for i, spec in enumerate(grasp.scene.pads, start=1):
        pad, patch = _winkler_patch(mesh, spec, depth, settings.patch_resolution)
        if patch is None or not patch.in_contact or not patch.load_per_stiffness > 0:
            raise ValueError(f"pad {i}: its Winkler patch on the mesh is empty; the pad "
                             f"does not reach the object")
        thickness = (settings.pad_thickness if settings.pad_thickness is not None
                     else max(float(spec.thickness), 4.0 * depth))
        if not thickness > 2.0 * depth:
            raise ValueError(f"pad_thickness: must exceed twice the press depth "
                             f"({2 * depth!r} m), got {thickness!r} m")
        # The box is widened by half its thickness on each side when the edges are sharp:
        # see the module docstring.
        overhang = 0.5 * thickness if settings.sharp_edges else 0.0
        size = np.array([spec.width, spec.height]) + 2.0 * overhang
        field_depth = 0.5 * min(thickness, *size)
        stiffness = force / patch.load_per_stiffness
        modulus = (settings.hydroelastic_modulus if settings.hydroelastic_modulus is not None
                   else stiffness * field_depth)
        hint = (settings.resolution_hint if settings.resolution_hint is not None
                else 0.125 * math.sqrt(patch.area))
        touch = pad.center + patch.slide_offset * pad.normal
        vertices, faces = _piece(mesh, pad, touch, field_depth, settings, hint)
        points, delta = patch_load_points(patch)
        delta = delta * _trapezoid_weights(patch)[patch.mask]  # the patch's own quadrature
        pads.append(PadModel(pad.normal, pad.width_axis, pad.height_axis, float(spec.width),
                             float(spec.height), float(thickness), float(size[0]),
                             float(size[1]), touch + depth * pad.normal, depth,
                             float(stiffness), float(modulus), float(field_depth),
                             float(patch.load_per_stiffness), float(patch.eccentricity),
                             bool(patch.clipped), float(hint), points,
                             force * delta / float(np.sum(delta)), vertices - com, faces,
                             np.asarray(spec.contact_point, dtype=float)))
    return tuple(pads)


def obj_text(vertices: np.ndarray, faces: np.ndarray) -> str:
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------
# Contact surfaces
# --------------------------------------------------------------------------------------

# Centroids of the 16 sub-triangles of a triangle cut in four twice: a quadrature of
# |r| p that stays accurate next to the centre of pressure, where |r| has its kink.
def _sub_centroids(levels: int = 2) -> np.ndarray:
    triangles = [np.eye(3)]
    for _ in range(levels):
        finer = []
        for t in triangles:
            m = 0.5 * (t[[0, 1, 2]] + t[[1, 2, 0]])  # midpoints of edges 01, 12, 20
            finer += [np.array([t[0], m[0], m[2]]), np.array([m[0], t[1], m[1]]),
                      np.array([m[2], m[1], t[2]]), m]
        triangles = finer
    return np.array([t.mean(axis=0) for t in triangles])


_BARY = _sub_centroids()


def surface_integrals(surface: Any, normal: np.ndarray) -> dict:
    """Pressure integrals of one Drake contact surface, against a pad of ``normal``.

    Projected on the pad plane (the Winkler convention): ``normal_force`` (N),
    ``center_of_pressure`` (m), ``en`` (m: the mean distance from it about the pad
    normal), ``area`` (m²). On the curved surface, where Drake's friction acts:
    ``pressure_integral`` ``int p dA`` (N; sliding friction reaches ``mu`` times it) and
    ``torsion_integral`` (N·m; the torsional friction, divided by ``mu``, of the surface
    spinning about the pad normal through the centre of pressure: at each point the
    friction opposes the part of the spin's velocity tangent to the surface) and
    ``twist`` (N·m: the moment of the pressure on the object about the pad normal
    through the centre of pressure; Winkler's, along the pad normal, has none).
    ``samples`` is ``(points, weights, normals)`` for :func:`limit_load`.
    """
    mesh, pressure = surface.poly_mesh_W(), surface.poly_e_MN()
    vertices = np.array([mesh.vertex(v) for v in range(mesh.num_vertices())])
    values = np.array([pressure.EvaluateAtVertex(v) for v in range(mesh.num_vertices())])
    data = mesh.face_data()
    triangles, face_normals, at = [], [], 0
    compliant_m = surface.HasGradE_M()
    for f in range(mesh.num_faces()):
        count = data[at]
        ids = data[at + 1:at + 1 + count]
        at += 1 + count
        # Drake's discrete solvers drop a polygon whose compliant field does not grow
        # along the contact normal (they see no stiffness there): so do these integrals.
        toward = np.asarray(mesh.face_normal(f), dtype=float)
        gradient = (surface.EvaluateGradE_M_W(f) if compliant_m
                    else -surface.EvaluateGradE_N_W(f))
        if not float(np.asarray(gradient) @ toward) >= 1e-14:
            continue
        for j in range(1, count - 1):
            triangles.append((ids[0], ids[j], ids[j + 1]))
            face_normals.append(np.asarray(mesh.face_normal(f), dtype=float))
    if not triangles:
        return {"normal_force": 0.0, "center_of_pressure": np.full(3, np.nan),
                "en": math.nan, "area": 0.0, "pressure_integral": 0.0,
                "torsion_integral": 0.0, "twist": 0.0,
                "samples": (np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)))}
    tri = np.array(triangles, dtype=int)
    m = np.array(face_normals)
    m *= 1.0 if float(np.sum(m @ normal)) >= 0 else -1.0  # into the object, as the pad pushes
    corners = vertices[tri]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                         corners[:, 2] - corners[:, 0]), axis=1)
    points = np.einsum("qk,tkd->tqd", _BARY, corners)
    p = np.maximum(np.einsum("qk,tk->tq", _BARY, values[tri]), 0.0)  # margin 0: p >= 0
    curved = p * (area / len(_BARY))[:, None]
    cosine = np.abs(m @ normal)
    projected = curved * cosine[:, None]
    force = float(projected.sum())
    cop = np.einsum("tq,tqd->d", projected, points) / force if force > 0 else points[0, 0]
    offset = points - cop
    planar = offset - np.einsum("tqd,d->tq", offset, normal)[..., None] * normal
    spin = np.cross(normal, offset)
    tangent = spin - np.einsum("tqd,td->tq", spin, m)[..., None] * m[:, None, :]
    length = np.linalg.norm(tangent, axis=2, keepdims=True)
    tangent = np.divide(tangent, length, out=np.zeros_like(tangent), where=length > 0)
    lever = np.einsum("d,tqd->tq", normal, np.cross(offset, tangent))
    moment = np.einsum("d,tqd->tq", normal, np.cross(offset, m[:, None, :]))
    return {"normal_force": force, "center_of_pressure": cop,
            "en": float((projected * np.linalg.norm(planar, axis=2)).sum() / force)
            if force > 0 else math.nan,
            "area": float((area * cosine).sum()),
            "pressure_integral": float(curved.sum()),
            "torsion_integral": float((curved * lever).sum()),
            "twist": float((curved * moment).sum()),
            # One point per triangle for limit_load: its pressure-weighted centre, p dA on
            # the curved surface, and the surface normal into the object.
            "samples": (np.einsum("tq,tqd->td", curved, points)
                        / np.maximum(curved.sum(axis=1), 1e-300)[:, None],
                        curved.sum(axis=1), m)}


def limit_load(surfaces: list, mu: float, load: np.ndarray, center: np.ndarray,
               closing: np.ndarray) -> float:
    """The largest multiple of ``load`` that Coulomb friction on the contact surfaces
    holds: the exact limit of the distributed contact, where the soft cone is its ellipse.

    The object may slide in the pads' plane and spin about the closing axis (moving
    along that axis or tilting is resisted by the pads' normal forces). For a sliding
    twist ``V`` the friction dissipates ``D(V) = mu sum p dA |v_t|`` (``v_t`` the velocity
    tangent to the surface), and the contacts hold ``s load`` against the pressure's own
    wrench ``P`` if ``s load . V + P . V <= D(V)`` for every ``V``: so ``s = min D(V) - P . V``
    over ``load . V = 1`` (a second-order cone program).

    Parameters
    ----------
    surfaces : list of dict
        :func:`surface_integrals` of each pad.
    mu : float
    load : (6,) array_like
        ``[f, tau]`` on the object, N and N·m about ``center``.
    center : (3,) array_like
        m.
    closing : (3,) array_like
        Unit closing axis.

    Returns
    -------
    float
        The limit multiple (NaN when the problem could not be solved; inf when friction
        is not involved: the load has no part in the sliding directions).
    """
    import cvxpy as cp

    c = np.asarray(closing, dtype=float)
    a = np.cross(c, [1.0, 0.0, 0.0] if abs(c[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(c, a)
    points = np.vstack([s["samples"][0] for s in surfaces])
    weights = np.concatenate([s["samples"][1] for s in surfaces])
    normals = np.vstack([s["samples"][2] for s in surfaces])
    lever = points - np.asarray(center, dtype=float)
    # Velocity of each point for y = (v_a, v_b, omega), then its part along the surface.
    basis = np.stack([np.broadcast_to(a, points.shape), np.broadcast_to(b, points.shape),
                      np.cross(c, lever)], axis=2)
    tangent = basis - normals[:, :, None] * np.einsum("nd,ndk->nk", normals, basis)[:, None]
    pressure = weights[:, None] * normals
    preload = np.r_[np.sum(pressure, axis=0), np.sum(np.cross(lever, pressure), axis=0)]
    to_twist = np.array([np.r_[a, 0, 0, 0], np.r_[b, 0, 0, 0], np.r_[0, 0, 0, c]])
    along = to_twist @ np.asarray(load, dtype=float)
    if not float(np.linalg.norm(along)) > 1e-12 * max(float(np.linalg.norm(load)), 1e-300):
        return math.inf
    y = cp.Variable(3)
    speeds = cp.norm(cp.reshape(tangent.reshape(-1, 3) @ y, (len(points), 3), order="C"),
                     axis=1)
    problem = cp.Problem(cp.Minimize(mu * weights @ speeds - (to_twist @ preload) @ y),
                         [along @ y == 1.0])
    try:
        problem.solve(solver=cp.CLARABEL)
    except cp.SolverError:
        return math.nan
    return float(problem.value) if problem.status == cp.OPTIMAL else math.nan
