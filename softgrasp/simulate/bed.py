"""A pad as a bed of many small compliant contacts: a Winkler foundation with Coulomb friction.

Used by the ``mujoco-bed`` engine (:mod:`softgrasp.simulate.bed_check`). Each pad is a
grid of nodes on its face; every node is a small sphere rigidly fixed to the pad body,
touching the object at one point through its own MuJoCo contact (``condim`` 3: normal
force and Coulomb friction ``mu``, no torsional friction anywhere). Each contact is a
linear spring of stiffness ``k A`` (``k`` the Winkler stiffness in N/m^3, ``A`` the pad
area the node stands for), so the pad presses the object as a Winkler bed does, and the
torsion and tangential load it resists come out of the friction of all its nodes. The
plan's eccentricity ``e_n``, contact point and patch are not read.

What each node touches
    The mesh itself, locally: the plane of the mesh under the node (where the line
    through the node along the pad normal enters the object, with the slope of the mesh
    there), as a box fixed to the object whose top face is that plane. One sphere-box
    contact per node, exact for a faceted mesh, and a non-convex surface is followed
    node by node. The convex hull of the mesh under a pad (the one-contact model's
    pieces) would bridge concavities, and a sphere pressed a few millimetres into a hull
    can be pushed out through its nearest wall; a height field gives several contacts per
    sphere. The planes move with the object, which is exact for the small motions before
    a slip onset.

Stiffness in SI units
    MuJoCo's soft contacts are set in the direct format (``solref = (-s, -b)``) with a
    constant impedance ``d`` (``solimp = (d, d, ...)``). At rest its force relation
    ``R f = a_ref`` gives a normal force ``f = s r / ((1 - d) A_ii)`` for a penetration
    ``r``, with ``A_ii`` the diagonal approximation of the inverse inertia (the two
    bodies' ``body_invweight0``), so ``s = K (1 - d) A_ii`` gives a spring of ``K`` N/m
    and the damping alike. With ``d`` well below 1 / (number of contacts) the contacts act
    as independent springs in the dynamics too (near 1 they would share one row's
    response, slowing the bed down by orders of magnitude). Friction rows get a large
    ``impratio`` (stiff sticking) and a damping of ``friction_damping / timestep``.

SI units throughout: m, N, N/m^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..contact import Pad
from ..contact.gap import MeshGap
from ..contact.patch import mesh_contact_patch
from .scene import (
    GraspScene,
    SimSettings,
    _fmt,
    _quat,
    import_mujoco,
    model_xml,
    pad_body_xml,
    pad_rotation,
)

if TYPE_CHECKING:
    import mujoco
    import trimesh

__all__ = ["BedScene", "BedSettings", "PadBed", "bed_option", "bed_parts", "bed_scene",
           "build_bed_model", "pad_bed", "tune_bed_contacts"]

LOCATE_RESOLUTION = 64  # grid intervals of the pass that finds the touch and the window
MIN_PRESSED_NODES = 9  # fewer nodes under the planned press: refine the window's grid


@dataclass(frozen=True)
class BedSettings:
    """Settings of the bed of contacts (SI units).

    Attributes
    ----------
    resolution : int
        Nodes along the longer side of a pad's window (the part of the pad the surface
        comes within ``reach`` press depths of); the shorter side gets as many as keep the
        cells square. 16 by default: one slip test in a few seconds.
    reach : float
        Nodes are laid where the surface lies within ``reach`` press depths of the pad's
        first touch; a test that presses deeper (the grip test starts at 1.5x its force)
        still finds nodes there.
    sphere_fraction : float
        Radius of each node's sphere over the node spacing. Small: a sphere on a tilted
        plane penetrates ``delta cos(theta) + radius (1 - cos(theta))``.
    impedance : float
        MuJoCo's impedance ``d`` of every bed contact (constant); MuJoCo's floor is 1e-4.
    damping_ratio : float
        Of the pad on its bed, from the stiffness of the planned press and the reduced
        mass of pad and object.
    friction_damping : float
        Damping of the friction rows times the time step (MuJoCo's friction is a damped
        velocity constraint; above 1 the step overshoots).
    impratio : float
        MuJoCo's ratio of friction to normal constraint stiffness (elliptic cones).
    noslip_iterations : int
    tolerance : float
        MuJoCo's solver tolerance: stiff friction rows need a tighter one than MuJoCo's
        1e-8, which stops the solver early enough to leave the object jittering at
        ~1e-4 m/s on a fine bed.
    plane_size : float
        Half-size of each node's plane box, m (across and below the plane): larger than
        any press, so a sphere never meets another face of it.
    sim : SimSettings
        Time step, pad mass and damping, test durations and slip speeds; its contact
        fields (``cone``, ``condim``, ``solref``, ``solimp``, ``impratio``,
        ``noslip_iterations``, ``multiccd``) are the one-contact model's and unused here,
        and the slip onset is always sought along the speeds' last rise
        (``onset_monotone``).
    """

    resolution: int = 16
    reach: float = 2.0
    sphere_fraction: float = 0.1
    impedance: float = 1e-4
    damping_ratio: float = 1.0
    friction_damping: float = 0.5
    impratio: float = 1e8
    noslip_iterations: int = 0
    tolerance: float = 1e-10
    plane_size: float = 0.01
    sim: SimSettings = field(default_factory=lambda: SimSettings(onset_monotone=True,
                                                                 onset_speed=1e-4))

    def __post_init__(self):
        if not isinstance(self.sim, SimSettings):
            raise ValueError(f"sim: must be a SimSettings, got {type(self.sim).__name__}")
        if not self.sim.onset_monotone:
            object.__setattr__(self, "sim", replace(self.sim, onset_monotone=True))
        if isinstance(self.resolution, bool) or not isinstance(self.resolution, int) or \
                self.resolution < 2:
            raise ValueError(f"resolution: must be an integer >= 2, got {self.resolution!r}")
        for name in ("reach", "sphere_fraction", "impedance", "damping_ratio",
                     "friction_damping", "impratio", "tolerance", "plane_size"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name}: must be a positive number, got {value!r}")
        if not self.reach >= 1:
            raise ValueError(f"reach: must be at least 1 (press depth), got {self.reach!r}")
        if not 1e-4 <= self.impedance < 1:
            raise ValueError(f"impedance: must lie in [1e-4, 1), got {self.impedance!r}")
        if isinstance(self.noslip_iterations, bool) or not isinstance(
                self.noslip_iterations, int) or self.noslip_iterations < 0:
            raise ValueError(f"noslip_iterations: must be an integer >= 0, got "
                             f"{self.noslip_iterations!r}")


@dataclass(frozen=True, eq=False)
class PadBed:
    """The nodes of one pad's bed and the planes of the mesh under them (SI units).

    Attributes
    ----------
    nodes : (m, 3) ndarray
        Node positions on the pad face when the pad first touches the object, m.
    surface_points : (m, 3) ndarray
        Where each node's line along the pad normal enters the object, m.
    surface_normals : (m, 3) ndarray
        The mesh's outward unit normal there.
    gaps : (m,) ndarray
        Distance from the touching pad face to the surface along the pad normal, m (>= 0).
    cell_area : float
        Pad area each node stands for, m^2.
    spacing : float
        The smaller side of a cell, m.
    face_center : (3,) ndarray
        Centre of the pad face at the first touch, m.
    normal : (3,) ndarray
        The pad's pushing direction (into the object).
    shape : (2,) tuple
        Nodes across and along the window (before those out of reach are dropped).
    """

    nodes: np.ndarray
    surface_points: np.ndarray
    surface_normals: np.ndarray
    gaps: np.ndarray
    cell_area: float
    spacing: float
    face_center: np.ndarray
    normal: np.ndarray
    shape: tuple

    def pressed(self, depth: float) -> np.ndarray:
        """(m,) Winkler press ``max(0, depth - gap)`` of each node, m."""
        return np.clip(depth - self.gaps, 0.0, None)

    def load_per_stiffness(self, depth: float) -> float:
        """``sum A max(0, depth - gap)``, m^3: the normal force per unit Winkler stiffness."""
        return float(self.cell_area * self.pressed(depth).sum())

    def center_of_pressure(self, depth: float) -> np.ndarray:
        """(3,) press-weighted mean of the nodes' surface points, m."""
        weights = self.pressed(depth)
        return weights @ self.surface_points / weights.sum()

    def eccentricity(self, depth: float) -> float:
        """The bed's own Winkler ``e_n`` before any simulation (mean distance from the
        centre of pressure across the pad normal, press-weighted), m."""
        weights = self.pressed(depth)
        offsets = self.surface_points - self.center_of_pressure(depth)
        offsets = offsets - np.outer(offsets @ self.normal, self.normal)
        return float(weights @ np.linalg.norm(offsets, axis=1) / weights.sum())


def _window(pad: Pad, patch, reach_depth: float) -> tuple[float, float, float, float]:
    """The pad rectangle the surface comes within ``reach_depth`` of, one locating step
    wider on each side, clipped to the pad: ``(x_low, x_high, y_low, y_high)``, m."""
    xs, ys = patch.grid_x, patch.grid_y
    rows, columns = np.nonzero(patch.interpenetration > 0.0)
    step_x, step_y = xs[1] - xs[0], ys[1] - ys[0]
    half_w, half_h = pad.width / 2, pad.height / 2
    return (max(xs[columns.min()] - step_x, -half_w), min(xs[columns.max()] + step_x, half_w),
            max(ys[rows.min()] - step_y, -half_h), min(ys[rows.max()] + step_y, half_h))


def _slopes(gap: MeshGap, xs: np.ndarray, ys: np.ndarray, h: float) -> tuple:
    """d gap / d xi and d gap / d eta at the grid nodes (central differences, one-sided
    where a neighbour misses the object, 0 where both do)."""
    out = []
    for dx, dy in ((h, 0.0), (0.0, h)):
        ahead = gap.on_grid(xs + dx, ys + dy)
        behind = gap.on_grid(xs - dx, ys - dy)
        centre = gap.on_grid(xs, ys)
        both = np.isfinite(ahead) & np.isfinite(behind)
        with np.errstate(invalid="ignore"):
            slope = np.where(both, (ahead - behind) / (2 * h),
                             np.where(np.isfinite(ahead), (ahead - centre) / h,
                                      np.where(np.isfinite(behind), (centre - behind) / h,
                                               0.0)))
        out.append(np.where(np.isfinite(slope), slope, 0.0))
    return tuple(out)


def pad_bed(mesh: trimesh.Trimesh, center: np.ndarray, normal: np.ndarray, across: np.ndarray,
            width: float, height: float, depth: float,
            settings: BedSettings | None = None) -> PadBed:
    """Lay one pad's bed on the mesh (SI units).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object, m, outward normals.
    center : (3,) array_like
        A point of the pad's face (m); the pad slides along ``normal`` to its first touch.
    normal, across : (3,) array_like
        Pushing direction (into the object) and the pad's width direction.
    width, height : float
        Pad sides along ``across`` and ``normal x across``, m.
    depth : float
        The planned press, m.

    Raises
    ------
    ValueError
        When the mesh does not come within ``reach * depth`` of the pad.
    """
    s = settings or BedSettings()
    pad = Pad(center, normal, across, width, height)
    patch = mesh_contact_patch(mesh, pad, s.reach * depth, LOCATE_RESOLUTION)
    if not patch.in_contact:
        raise ValueError(f"the mesh does not come within {s.reach * depth * 1e3:.3g} mm of "
                         f"the pad at {np.round(np.asarray(center) * 1e3, 3).tolist()} mm")
    touch = float(patch.slide_offset)
    x_low, x_high, y_low, y_high = _window(pad, patch, s.reach * depth)
    gap = MeshGap(mesh, pad)
    resolution = s.resolution
    for _ in range(4):  # a patch far smaller than its window (a sharp tip): refine
        longer = max(x_high - x_low, y_high - y_low)
        nx = max(2, round(resolution * (x_high - x_low) / longer))
        ny = max(2, round(resolution * (y_high - y_low) / longer))
        step_x, step_y = (x_high - x_low) / nx, (y_high - y_low) / ny
        xs = x_low + (np.arange(nx) + 0.5) * step_x
        ys = y_low + (np.arange(ny) + 0.5) * step_y
        gaps = gap.on_grid(xs, ys) - touch
        if np.count_nonzero(gaps < depth) >= MIN_PRESSED_NODES:
            break
        resolution *= 2
    spacing = min(step_x, step_y)
    slope_x, slope_y = _slopes(gap, xs, ys, 0.01 * spacing)
    keep = np.isfinite(gaps) & (gaps <= s.reach * depth)
    xi, eta = np.meshgrid(xs, ys)
    u, v, n = pad.width_axis, pad.height_axis, pad.normal
    outward = (slope_x[keep][:, None] * u + slope_y[keep][:, None] * v - n)
    outward /= np.linalg.norm(outward, axis=1, keepdims=True)
    gaps = np.clip(gaps[keep], 0.0, None)  # the touch of the locating pass may lie between nodes
    return PadBed(
        nodes=pad.to_world(xi[keep], eta[keep], touch),
        surface_points=pad.to_world(xi[keep], eta[keep], touch + gaps),
        surface_normals=outward, gaps=gaps, cell_area=float(step_x * step_y),
        spacing=float(spacing), face_center=pad.to_world(0.0, 0.0, touch),
        normal=np.asarray(n, dtype=float), shape=(int(nx), int(ny)))


@dataclass(frozen=True)
class BedScene(GraspScene):
    """A :class:`GraspScene` whose pads are beds of contacts (see the module docstring).

    Attributes (besides those of :class:`GraspScene`)
    ----------
    beds : tuple of PadBed
        Per pad.
    stiffness : tuple of float
        Winkler stiffness of each pad's bed, N/m^3 (pressure per unit press).
    depth : float
        The planned press, m (sets the damping's reference stiffness).
    bed : BedSettings
    grip : float
        The test's nominal grip, N (0: none). MuJoCo puts a contact midway through its
        penetration, so a 2 mm press would put every contact 1 mm inside the object; on
        a thin part (a mug's 7 mm handle) that shortens by a third the arm of the couple
        that resists a moment about an axis across the pads (and on a tilted plane moves
        it sideways). So each node's sphere and plane are both moved by what puts the
        contact on the node's surface point at this grip (:meth:`contact_shifts`): the
        same penetration, the contact where the plan's Winkler pad presses.
    """

    beds: tuple = ()
    stiffness: tuple = ()
    depth: float = 0.002
    bed: BedSettings = field(default_factory=BedSettings)
    grip: float = 0.0

    PAD_NORMAL_FORCES: ClassVar[bool] = True

    def compile(self, settings: SimSettings | None = None) -> mujoco.MjModel:
        """The scene as a ``mujoco.MjModel`` (:func:`build_bed_model`)."""
        return build_bed_model(self, settings)

    def penetrations(self, press: float) -> list[np.ndarray]:
        """Per pad, (m,) penetration of each node's sphere into its plane when the pad is
        pressed ``press`` m past touching (static): ``(press - gap) cos + r (1 - cos)``,
        m, 0 where it does not touch."""
        out = []
        for bed in self.beds:
            cosine = np.clip(-(np.asarray(bed.surface_normals) @ bed.normal), 1e-6, 1.0)
            radius = self.bed.sphere_fraction * bed.spacing
            out.append(np.clip((press - bed.gaps) * cosine + radius * (1.0 - cosine), 0.0,
                               None))
        return out

    def contact_shifts(self) -> list[np.ndarray]:
        """Per pad, (m, 3) the move of each node's sphere and plane that puts its MuJoCo
        contact (midway through the penetration) on its surface point under the nominal
        ``grip``, m; zero for a node that does not touch then."""
        press = self.initial_press(self.grip)
        out = []
        for bed, depth in zip(self.beds, self.penetrations(press), strict=True):
            radius = self.bed.sphere_fraction * bed.spacing
            normals = np.asarray(bed.surface_normals)
            centres = np.asarray(bed.nodes) + (press - radius) * bed.normal
            midpoints = centres - (radius - 0.5 * depth)[:, None] * normals
            shift = np.asarray(bed.surface_points) - midpoints
            out.append(np.where((depth > 0)[:, None], shift, 0.0))
        return out

    def node_forces(self, press: float) -> list[np.ndarray]:
        """Per pad, (m,) normal force of each node pressed ``press`` m past touching, N
        (static, no friction), along its plane's normal."""
        return [stiffness * bed.cell_area * depth for depth, bed, stiffness in zip(
            self.penetrations(press), self.beds, self.stiffness, strict=True)]

    def pad_forces(self, press: float) -> np.ndarray:
        """(2,) force along the pad normal of each bed pressed ``press`` m past touching, N."""
        return np.array([float(f @ -(np.asarray(bed.surface_normals) @ bed.normal))
                         for f, bed in zip(self.node_forces(press), self.beds, strict=True)])

    def sideways_push(self, press: float) -> tuple[list[float], list[float]]:
        """Per pad, its nodes' normal forces pressed ``press`` m: their resultant across the
        pad normal (N), and ``mu`` times their sum, the most its friction holds (N)."""
        pushes, capacities = [], []
        for f, bed, pad in zip(self.node_forces(press), self.beds, self.pads, strict=True):
            total = -(f @ np.asarray(bed.surface_normals))
            pushes.append(float(np.linalg.norm(total - (total @ bed.normal) * bed.normal)))
            capacities.append(pad.mu * float(f.sum()))
        return pushes, capacities

    def initial_press(self, grip: float) -> float:
        """The press at which the softer bed pushes ``grip`` N, m (bisection): the pads
        start there, so that the squeeze hardly moves them along the surface."""
        if not grip > 0:
            return 0.0
        low, high = 0.0, self.depth
        while float(np.min(self.pad_forces(high))) < grip and high < 1e3 * self.depth:
            high *= 2.0
        for _ in range(60):
            middle = 0.5 * (low + high)
            if float(np.min(self.pad_forces(middle))) < grip:
                low = middle
            else:
                high = middle
        return 0.5 * (low + high)


def bed_scene(scene: GraspScene, beds: tuple, stiffness: tuple, depth: float,
              settings: BedSettings | None = None, grip: float = 0.0) -> BedScene:
    """``scene`` with its pads on ``beds`` (one per pad) of Winkler ``stiffness`` (N/m^3),
    set for a nominal ``grip`` (N, see :class:`BedScene`).

    The pads keep their sides, normals and friction; their faces move to the beds' first
    touch, slip is measured at each bed's own centre of pressure at ``depth``, and their
    ``en`` is NaN: nothing of the bed reads it.
    """
    if len(beds) != len(scene.pads) or len(stiffness) != len(scene.pads):
        raise ValueError(f"bed_scene: one bed and one stiffness per pad, got {len(beds)} "
                         f"and {len(stiffness)} for {len(scene.pads)} pads")
    pads = tuple(replace(p, face_center=b.face_center, contact_point=b.center_of_pressure(depth),
                         en=float("nan"), piece=None) for p, b in zip(scene.pads, beds,
                                                                      strict=True))
    return BedScene(scene.mass, scene.center_of_mass, scene.inertia, scene.gravity, pads,
                    scene.torque_scale, label=scene.label, beds=tuple(beds),
                    stiffness=tuple(float(k) for k in stiffness), depth=float(depth),
                    bed=settings or BedSettings(), grip=float(grip))


def _frame_with_z(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit ``direction``."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def bed_parts(scene: BedScene, s: SimSettings, origin: np.ndarray | None = None,
              pad_attributes: str = "") -> tuple[list, list, list]:
    """The MJCF pieces of a bed scene: the object's plane boxes, the two pad bodies (placed
    relative to ``origin``, m, the frame of the body they hang from; the world's by
    default) with their node spheres, and one explicit pair per node (placeholder contact
    parameters, set by :func:`tune_bed_contacts` after compiling)."""
    b = scene.bed
    com = np.asarray(scene.center_of_mass, dtype=float)
    base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
    planes, bodies, pairs = [], [], []
    size = b.plane_size
    imp = f"{b.impedance:.12g}"
    shifts = scene.contact_shifts()
    for i, (pad, bed, out) in enumerate(zip(scene.pads, scene.beds, shifts, strict=True),
                                        start=1):
        n = np.asarray(pad.normal, dtype=float)
        rotation = pad_rotation(pad)
        centre = np.asarray(bed.face_center, dtype=float) - 0.5 * pad.thickness * n
        radius = b.sphere_fraction * bed.spacing
        spheres = (np.asarray(bed.nodes) - radius * n + out - centre) @ rotation
        boxes = np.asarray(bed.surface_points) - size * np.asarray(bed.surface_normals) + out - com
        geoms = []
        for j in range(len(bed.gaps)):
            geoms.append(f'<geom name="b{i}_{j}" type="sphere" size="{radius:.12g}" '
                         f'pos="{_fmt(spheres[j])}"/>')
            planes.append(f'<geom name="s{i}_{j}" type="box" size="{size:.12g} {size:.12g} '
                          f'{size:.12g}" pos="{_fmt(boxes[j])}" '
                          f'quat="{_fmt(_quat(_frame_with_z(bed.surface_normals[j])))}"/>')
            pairs.append(f'<pair geom1="b{i}_{j}" geom2="s{i}_{j}" condim="3" '
                         f'friction="{pad.mu:.12g} {pad.mu:.12g} 0 0 0" solref="-1 -1" '
                         f'solreffriction="-1 -1" solimp="{imp} {imp} 0.001 0.5 2"/>')
        bodies.append(pad_body_xml(i, pad, centre - base, rotation, s, "".join(geoms),
                                   pad_attributes))
    return planes, bodies, pairs


def bed_option(scene: BedScene, s: SimSettings, gravity: str = "0 0 0") -> str:
    """The ``<option>`` element of a bed scene (elliptic cones, the bed's solver settings)."""
    b = scene.bed
    return (f'<option timestep="{s.timestep:.12g}" cone="elliptic" '
            f'impratio="{b.impratio:.12g}" noslip_iterations="{int(b.noslip_iterations)}" '
            f'tolerance="{b.tolerance:.12g}" gravity="{gravity}"/>')


def _bed_xml(scene: BedScene, s: SimSettings) -> str:
    """The MJCF of a bed scene, with placeholder contact parameters (set after compiling)."""
    planes, bodies, pairs = bed_parts(scene, s)
    return model_xml(scene, f"{scene.label}_bed", bed_option(scene, s), planes, bodies, pairs)


def tune_bed_contacts(model: mujoco.MjModel, scene: BedScene, s: SimSettings) -> None:
    """Set every node pair's spring and damper (the first pairs of ``model``, in the order
    of :func:`bed_parts`) to the Winkler bed's, in MuJoCo's direct format (see the module
    docstring)."""
    mujoco = import_mujoco()
    d = scene.bed.impedance
    obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "object")
    start = 0
    for i, (bed, stiffness) in enumerate(zip(scene.beds, scene.stiffness, strict=True),
                                         start=1):
        pad = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"pad{i}")
        # The diagonal MuJoCo's impedance scales every contact row of this body pair by.
        scale = (1.0 - d) * float(model.body_invweight0[obj, 0] + model.body_invweight0[pad, 0])
        spring = stiffness * bed.cell_area  # N/m per node
        pressed = np.count_nonzero(bed.gaps < scene.depth)
        reference = stiffness * bed.cell_area * max(pressed, 1)  # N/m of the planned press
        reduced = s.pad_mass * scene.mass / (s.pad_mass + scene.mass)
        damper = 2.0 * scene.bed.damping_ratio * math.sqrt(reduced / reference) * spring
        rows = slice(start, start + len(bed.gaps))
        model.pair_solref[rows] = [-spring * scale, -damper * scale]
        model.pair_solreffriction[rows] = [-1.0, -scene.bed.friction_damping / s.timestep * d]
        start += len(bed.gaps)


def build_bed_model(scene: BedScene, settings: SimSettings | None = None) -> mujoco.MjModel:
    """Compile a :class:`BedScene` into a ``mujoco.MjModel`` with physical contact springs.

    Bodies, joints, motors and names as in :func:`~softgrasp.simulate.scene.build_model`
    (``object``, ``pad1``, ``pad2``, ``slide1``, ``slide2``, ``grip1``, ``grip2``); pad
    ``i``'s node ``j`` is the sphere ``b{i}_{j}`` on the pad and the plane box ``s{i}_{j}``
    on the object, one explicit pair each. Of ``settings`` the time step, pad mass and
    damping apply; the contact parameters are the bed's (``scene.bed``).
    """
    mujoco = import_mujoco()
    s = settings or SimSettings()
    if any(len(bed.gaps) == 0 for bed in scene.beds):
        raise ValueError(f"scene {scene.label!r}: a pad's bed has no node within reach")
    try:
        model = mujoco.MjModel.from_xml_string(_bed_xml(scene, s))
    except ValueError as exc:
        raise ValueError(f"scene {scene.label!r}: MuJoCo could not compile it: {exc}") from None
    tune_bed_contacts(model, scene, s)
    return model
