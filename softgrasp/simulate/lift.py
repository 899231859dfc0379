"""The lift-and-shake execution test: does the object stay in the hand?

A planned grasp is executed in MuJoCo as a robot would: the object rests on a table (a
plane under its lowest point, normal against gravity; held in its planned pose until both
pads touch it, since a mesh's given pose need not be one it would rest in); the gripper's
two pads, Winkler beds of compliant point contacts (:mod:`softgrasp.simulate.bed`; no
``e_n`` and no contact point of the plan is read), start open at the planned pose and
close at a limited speed under a force limit; the hand then lifts against gravity, holds,
and shakes along and about each of its axes. The test succeeds when the object's pose
relative to the hand moved less than a tolerance from the end of the squeeze to the end
of the shake.

The hand
    A free body carrying both pads on their slide joints (coupled ``q1 = q2``, each
    pushed by a motor of the squeeze force), welded softly to a kinematic target whose
    pose follows the trajectory. The pads and hand are gravity-compensated (a robot arm
    carries them); the object is not. During the close each slide's damping is the
    squeeze force over ``closing_speed`` (so the free pads close at that speed and stop
    on the object with the full force); from the step both pads touch it is the pads'
    own damping, so the squeeze settles on the bed's springs within the close. Pad mass and
    damping follow the bed's stiffness (:func:`pad_dynamics`), so a heavy object's stiff
    bed does not throw its pads off at the time step.

Trajectory (all in :class:`LiftSettings`)
    close for ``close_time``; lift by ``lift_height`` with a constant acceleration
    ``lift_acceleration`` then the same deceleration; hold ``hold_time``; then six shakes,
    translations along x, y, z and rotations about x, y, z through the grasp centre, each
    ``x(t) = A sin(2 pi f t) sin^2(pi t / D)`` over ``D = shake_cycles / f`` (zero speed
    at both ends, so no shake starts with a jerk); hold ``hold_time`` again.

Validity
    Each bed node touches the plane of the mesh under it, fixed to the object: exact for
    the small relative motions below the tolerance, which is all a successful trial has.
    A trial stops at the first step its relative motion passes the tolerance (a failure,
    with the phase it happened in), or when the simulation turns unstable (neither
    success nor failure: ``outcome = "unstable"``).

SI units: m, s, N, rad.
"""

from __future__ import annotations

import math
import time
import tomllib
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np

from .bed import (
    BedScene,
    BedSettings,
    _frame_with_z,
    bed_option,
    bed_parts,
    tune_bed_contacts,
)
from .bed_check import _scene, lay_beds
from .rebuild import PlannedGrasp
from .scene import STANDARD_GRAVITY, SimSettings, _fmt, _quat, import_mujoco
from .slip import BAD_VALUES, quiet_mujoco

__all__ = ["LIFT_PHASES", "LiftSettings", "LiftTrial", "lift_settings", "lift_test",
           "run_lift_test"]

SHAKES = ("shake closing", "shake across", "shake approach", "turn closing", "turn across",
          "turn approach")
LIFT_PHASES = ("close", "lift", "hold", *SHAKES, "final hold")


@dataclass(frozen=True)
class LiftSettings:
    """Parameters of the lift-and-shake test (SI units); the defaults are the study's.

    Attributes
    ----------
    grip_multiple : float
        Squeeze force per pad as a multiple of the plan's ``min_grip_force`` (2).
    grip_force : float or None
        A fixed squeeze force per pad, N, instead of the multiple (None: use the multiple).
    opening : float
        How far each pad starts from its first touch, m (5 mm).
    closing_speed : float
        Speed of the closing pads before they touch, m/s (0.05).
    close_time : float
        Closing and settling, s (0.3).
    lift_height, lift_acceleration : float
        Rise of the hand (0.1 m) and its acceleration, then deceleration (5 m/s^2).
    hold_time : float
        Holds after the lift and after the shakes, s (0.2).
    shake_translation, shake_rotation, shake_frequency : float
        Amplitudes of the shakes (0.01 m, 0.15 rad) and their frequency (2 Hz).
    shake_cycles : int
        Cycles of each shake (1).
    max_translation, max_rotation : float
        Tolerance on the object's motion relative to the hand: its centre of mass (5 mm)
        and its orientation (0.0873 rad, 5 degrees).
    table_friction : float
        Friction between object and table (0.5).
    hand_mass : float
        Of the hand that carries the pads, kg (1).
    resolution : int
        Bed nodes along a pad's window (8; the slip tests' default is 16).
    timestep : float
        s (0.001).
    """

    grip_multiple: float = 2.0
    grip_force: float | None = None
    opening: float = 0.005
    closing_speed: float = 0.05
    close_time: float = 0.3
    lift_height: float = 0.1
    lift_acceleration: float = 5.0
    hold_time: float = 0.2
    shake_translation: float = 0.01
    shake_rotation: float = 0.15
    shake_frequency: float = 2.0
    shake_cycles: int = 1
    max_translation: float = 0.005
    max_rotation: float = 0.0873
    table_friction: float = 0.5
    hand_mass: float = 1.0
    resolution: int = 8
    timestep: float = 0.001

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "grip_force" and value is None:
                continue
            if f.name in ("shake_cycles", "resolution"):
                if isinstance(value, bool) or not isinstance(value, int) or value < (
                        2 if f.name == "resolution" else 1):
                    raise ValueError(f"lift.{f.name}: must be an integer >= "
                                     f"{2 if f.name == 'resolution' else 1}, got {value!r}")
                continue
            nonnegative = f.name in ("shake_translation", "shake_rotation", "hold_time",
                                     "table_friction")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                    math.isfinite(value) and (value >= 0 if nonnegative else value > 0)):
                kind = "a number >= 0" if nonnegative else "a positive number"
                raise ValueError(f"lift.{f.name}: must be {kind}, got {value!r}")

    @property
    def bed(self) -> BedSettings:
        """The beds' settings: the slip tests' with this resolution and time step."""
        sim = replace(BedSettings().sim, timestep=self.timestep)
        return BedSettings(resolution=self.resolution, sim=sim)

    @property
    def lift_time(self) -> float:
        """Duration of the lift (accelerate, then decelerate), s."""
        return 2.0 * math.sqrt(self.lift_height / self.lift_acceleration)

    @property
    def shake_time(self) -> float:
        """Duration of each shake, s."""
        return self.shake_cycles / self.shake_frequency

    def phase_ends(self) -> np.ndarray:
        """(len(LIFT_PHASES),) end time of each phase, s."""
        durations = [self.close_time, self.lift_time, self.hold_time,
                     *([self.shake_time] * len(SHAKES)), self.hold_time]
        return np.cumsum(durations)


def lift_settings(data: dict | None = None, source: str = "lift settings") -> LiftSettings:
    """:class:`LiftSettings` from a dict (a TOML table), naming any unknown key."""
    data = dict(data or {})
    known = {f.name for f in fields(LiftSettings)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{source}: unknown lift setting(s) {unknown}; known: {sorted(known)}")
    for key in ("shake_cycles", "resolution"):
        if isinstance(data.get(key), float) and float(data[key]).is_integer():
            data[key] = int(data[key])
    return LiftSettings(**data)


def load_lift_settings(path: str) -> LiftSettings:
    """Settings from a TOML file: its ``[lift]`` table, or its top level."""
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the lift settings: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    return lift_settings(data.get("lift", data), path)


@dataclass(frozen=True)
class LiftTrial:
    """One execution of a grasp.

    Attributes
    ----------
    success : bool
        The object stayed within the tolerance of its pose in the hand to the end.
    outcome : str
        ``"held"``, ``"slipped"`` (the relative motion passed the tolerance),
        ``"squeezed_out"`` (a pad touched nothing once closed) or ``"unstable"``; a study
        records ``"no_squeeze"`` for a grasp it could not squeeze by its rule
        (:mod:`softgrasp.simulate.lift_study`).
    phase : str or None
        The phase the trial failed in (one of :data:`LIFT_PHASES`).
    grip_force : float
        Squeeze force per pad, N.
    min_grip_force : float
        The plan's, N.
    max_translation, max_rotation : float
        Largest motion of the object relative to the hand after the squeeze, m and rad.
    lifted : float
        Rise of the object's centre of mass from the table at the end, m.
    simulated_time, seconds : float
        Simulated and wall time, s.
    details : dict
    instability : str
    """

    success: bool
    outcome: str
    phase: str | None
    grip_force: float
    min_grip_force: float
    max_translation: float
    max_rotation: float
    lifted: float
    simulated_time: float
    seconds: float
    details: dict = field(default_factory=dict)
    instability: str = ""
    test: str = "lift"

    def to_dict(self) -> dict:
        """The JSON entry (a contract: ``test`` is ``"lift"``, ``success`` a boolean)."""
        from .plan_check import _plain

        return {"test": "lift", "success": bool(self.success), "outcome": self.outcome,
                "phase": self.phase, "grip_force": self.grip_force,
                "min_grip_force": self.min_grip_force,
                "max_translation_m": self.max_translation,
                "max_rotation_rad": self.max_rotation, "lifted_m": self.lifted,
                "simulated_time_s": self.simulated_time, "seconds": round(self.seconds, 4),
                "instability": self.instability or None, "details": _plain(self.details)}


def hand_target(t: float, settings: LiftSettings, up: np.ndarray,
                ends: np.ndarray | None = None, axes: np.ndarray | None = None) -> tuple:
    """The hand's target at time ``t``: ``(offset (3,), quaternion (4,), phase index)``
    relative to its start (offset m in the world; the rotation, w x y z, about the grasp
    centre); ``ends`` are :meth:`LiftSettings.phase_ends`, ``axes`` (3, 3) the shakes'
    directions as columns (the hand's frame; the world's axes by default)."""
    s = settings
    axes = np.eye(3) if axes is None else np.asarray(axes, dtype=float)
    ends = s.phase_ends() if ends is None else ends
    phase = min(int(np.searchsorted(ends, t, side="right")), len(ends) - 1)
    offset, rotation = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    if phase == 0:
        return offset, rotation, phase
    if phase == 1:
        tau, half = t - ends[0], 0.5 * s.lift_time
        a = s.lift_acceleration
        rise = 0.5 * a * tau**2 if tau < half else s.lift_height - 0.5 * a * (
            s.lift_time - tau)**2
        return rise * up, rotation, phase
    offset = s.lift_height * up
    shake = phase - 3
    if 0 <= shake < len(SHAKES):
        tau = t - ends[phase - 1]
        wave = math.sin(2 * math.pi * s.shake_frequency * tau) * math.sin(
            math.pi * tau / s.shake_time)**2
        if shake < 3:
            offset = offset + s.shake_translation * wave * axes[:, shake]
        else:
            half = 0.5 * s.shake_rotation * wave
            rotation = np.r_[math.cos(half), math.sin(half) * axes[:, shake - 3]]
    return offset, rotation, phase


def _lift_xml(scene: BedScene, sim: SimSettings, s: LiftSettings, hand: np.ndarray,
              table_point: np.ndarray, up: np.ndarray, hull: np.ndarray) -> str:
    planes, bodies, pairs = bed_parts(scene, sim, origin=hand, pad_attributes='gravcomp="1"')
    com = np.asarray(scene.center_of_mass, dtype=float)
    inertia = np.asarray(scene.inertia, dtype=float)
    full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2],
            inertia[1, 2]]
    table_frame = _frame_with_z(up)
    mu_t = f"{s.table_friction:.12g}"
    pairs.append(f'<pair geom1="hull" geom2="table" condim="3" friction="{mu_t} {mu_t} 0 0 0"'
                 f' solref="0.005 1"/>')
    for i in (1, 2):
        pairs.append(f'<pair geom1="pad{i}" geom2="table" condim="3" solref="0.005 1"/>')
    gravity = _fmt(-STANDARD_GRAVITY * up)
    inertia_hand = 0.005 * s.hand_mass
    return f"""
<mujoco model="{scene.label}_lift">
  <compiler inertiafromgeom="false" autolimits="true"/>
  {bed_option(scene, sim, gravity)}
  <default><geom contype="0" conaffinity="0"/></default>
  <asset><mesh name="hull" vertex="{_fmt(hull - com)}"/></asset>
  <worldbody>
    <geom name="table" type="plane" size="0 0 1" pos="{_fmt(table_point)}"
          quat="{_fmt(_quat(table_frame))}" rgba="0.6 0.6 0.6 1"/>
    <body name="object" pos="{_fmt(com)}">
      <freejoint name="object"/>
      <inertial pos="0 0 0" mass="{scene.mass:.12g}" fullinertia="{_fmt(full)}"/>
      <geom name="hull" type="mesh" mesh="hull" rgba="0.2 0.6 0.9 0.5"/>
      {''.join(planes)}
    </body>
    <body name="rest" pos="{_fmt(com)}"/>
    <body name="hand_target" mocap="true" pos="{_fmt(hand)}"/>
    <body name="hand" pos="{_fmt(hand)}" gravcomp="1">
      <freejoint name="hand"/>
      <inertial pos="0 0 0" mass="{s.hand_mass:.12g}"
                diaginertia="{inertia_hand:.6g} {inertia_hand:.6g} {inertia_hand:.6g}"/>
      {''.join(bodies)}
    </body>
  </worldbody>
  <contact>{''.join(pairs)}</contact>
  <equality>
    <joint joint1="slide1" joint2="slide2" polycoef="0 1 0 0 0" solref="0.002 1"/>
    <weld body1="hand_target" body2="hand" solref="0.005 1"/>
    <weld name="rest" body1="rest" body2="object" solref="0.005 1"/>
  </equality>
  <actuator><motor name="grip1" joint="slide1"/><motor name="grip2" joint="slide2"/></actuator>
</mujoco>"""


STABLE_STEP = 0.5  # omega * timestep of a pad on its bed: the explicit step stays stable


def pad_dynamics(sim: SimSettings, spring: float) -> SimSettings:
    """The pads' mass and slide damping for a bed of ``spring`` N/m (the squeeze over the
    press depth): heavy enough that a pad bouncing on it stays stable at the time step
    (``omega dt <= STABLE_STEP``; a 400 N squeeze on 2 mm needs 0.9 kg at 1 ms), damped at
    half the critical ratio so the squeeze settles within the close. The pads ride with the
    hand, so their mass only loads the object along the closing line in a shake (a few
    newtons against the squeeze)."""
    mass = max(sim.pad_mass, spring * (sim.timestep / STABLE_STEP) ** 2)
    damping = max(sim.pad_damping, math.sqrt(spring * mass))
    return replace(sim, pad_mass=mass, pad_damping=damping)


def _squeeze_force(grasp: PlannedGrasp, settings: LiftSettings,
                   grip_force: float | None) -> float:
    force = grip_force if grip_force is not None else settings.grip_force
    if force is None:
        if not (math.isfinite(grasp.min_grip_force) and grasp.min_grip_force > 0):
            raise ValueError(f"grip_force: the plan's min_grip_force is "
                             f"{grasp.min_grip_force!r} N (by its model no squeeze holds the "
                             f"weight), so no multiple of it is a squeeze; give a fixed "
                             f"grip_force (--grip-force)")
        force = settings.grip_multiple * grasp.min_grip_force
    if not (math.isfinite(force) and force > 0):
        raise ValueError(f"grip_force: the squeeze must be a positive force, got {force!r} N "
                         f"(min_grip_force {grasp.min_grip_force!r} N)")
    return float(force)


class _Run:
    """A compiled lift scene and the state of one trial."""

    def __init__(self, grasp: PlannedGrasp, settings: LiftSettings, force: float):
        self.mujoco = mj = import_mujoco()
        self.settings = s = settings
        self.force = force
        bed = s.bed
        self.sim = pad_dynamics(bed.sim, force / grasp.press_depth)
        beds = lay_beds(grasp, bed)
        self.scene = scene = _scene(grasp, beds, force, bed)
        self.up = -np.asarray(scene.gravity, dtype=float)
        mesh = grasp.surface.contact_mesh  # type: ignore[union-attr]  # lay_beds checked it
        hull = np.asarray(mesh.convex_hull.vertices, dtype=float)
        heights = hull @ self.up
        com = np.asarray(scene.center_of_mass, dtype=float)
        table_point = com + (heights.min() - com @ self.up) * self.up
        self.hand = 0.5 * (beds[0].face_center + beds[1].face_center)
        pad = grasp.scene.pads[0]
        closing = np.asarray(pad.normal, dtype=float)
        closing = closing / np.linalg.norm(closing)
        across = np.asarray(pad.across, dtype=float)
        across = across - (across @ closing) * closing
        across = across / np.linalg.norm(across)
        self.axes = np.column_stack([closing, across, np.cross(closing, across)])
        self.model = mj.MjModel.from_xml_string(_lift_xml(scene, self.sim, s, self.hand,
                                                          table_point, self.up, hull))
        tune_bed_contacts(self.model, scene, self.sim)
        m = self.model
        self.object_id = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "object")
        self.rest = mj.mj_name2id(m, mj.mjtObj.mjOBJ_EQUALITY, "rest")
        self.hand_id = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, "hand")
        self.pad_ids = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, f"pad{i}") for i in (1, 2)]
        joints = [mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, f"slide{i}") for i in (1, 2)]
        self.dofs = [int(m.jnt_dofadr[j]) for j in joints]
        self.qpos = [int(m.jnt_qposadr[j]) for j in joints]
        self.bad_values = np.array([int(getattr(mj.mjtWarning, n)) for n in BAD_VALUES])
        self.data = mj.MjData(m)
        self.data.qpos[self.qpos] = -s.opening
        m.dof_damping[self.dofs] = force / s.closing_speed
        self.data.ctrl[:] = force
        mj.mj_forward(m, self.data)
        self.start_com = np.array(self.data.xpos[self.object_id])
        self.nodes = [len(b.gaps) for b in beds]
        self.ends = s.phase_ends()
        self.touched: float | None = None
        self.worst = [0.0, 0.0]

    def execute(self) -> tuple[str, str | None, str]:
        """Run the trajectory; ``(outcome, failed phase or None, instability or "")``."""
        s, mj, m, d = self.settings, self.mujoco, self.model, self.data
        reference = None
        for k in range(int(math.ceil(self.ends[-1] / s.timestep))):
            offset, quaternion, phase = hand_target((k + 1) * s.timestep, s, self.up,
                                                    self.ends, self.axes)
            d.mocap_pos[0] = self.hand + offset
            d.mocap_quat[0] = quaternion
            if self.touched is None and self.pad_contacts().all():
                # Both pads on the object: the squeeze settles on the bed springs before
                # the reference pose is taken.
                self.release()
                self.touched = float(d.time)
            if phase >= 1 and reference is None:
                self.release()
                if not self.pad_contacts().all():
                    return "squeezed_out", LIFT_PHASES[0], ""
                reference = self.relative_pose()
            mj.mj_step(m, d)
            why = self.unsound()
            if why:
                return "unstable", LIFT_PHASES[phase], why
            if reference is not None and self.moved_past(reference):
                return "slipped", LIFT_PHASES[phase], ""
        return "held", None, ""

    def release(self) -> None:
        """End the close's speed limit (the pads' own damping) and let the object go from
        its rest pose."""
        self.model.dof_damping[self.dofs] = self.sim.pad_damping
        self.data.eq_active[self.rest] = 0

    def moved_past(self, reference: tuple) -> bool:
        """Whether the object moved in the hand past the tolerance since ``reference``
        (:meth:`relative_pose`); the largest motions so far are kept in ``worst``."""
        position, rotation = self.relative_pose()
        moved = float(np.linalg.norm(position - reference[0]))
        cosine = 0.5 * (float(np.sum(reference[1] * rotation)) - 1.0)
        turned = math.acos(min(1.0, max(-1.0, cosine)))
        self.worst = [max(self.worst[0], moved), max(self.worst[1], turned)]
        return moved > self.settings.max_translation or turned > self.settings.max_rotation

    def relative_pose(self) -> tuple[np.ndarray, np.ndarray]:
        d = self.data
        hand = d.xmat[self.hand_id].reshape(3, 3)
        return (hand.T @ (d.xpos[self.object_id] - d.xpos[self.hand_id]),
                hand.T @ d.xmat[self.object_id].reshape(3, 3))

    def pad_contacts(self) -> np.ndarray:
        """(2,) contacts touching each pad's bed now."""
        d, m = self.data, self.model
        n = d.ncon
        if not n:
            return np.zeros(2, dtype=int)
        bodies = m.geom_bodyid[np.asarray(d.contact.geom1)[:n]]
        return np.array([int(np.count_nonzero(bodies == p)) for p in self.pad_ids])

    def unsound(self) -> str:
        d = self.data
        counts = d.warning.number[self.bad_values]
        if counts.any():
            what = list(BAD_VALUES.values())[int(np.flatnonzero(counts)[0])]
            return f"MuJoCo found a NaN, infinite or huge {what}"
        speed = float(np.linalg.norm(d.qvel[0:3]))
        if not speed <= self.sim.runaway_speed:
            return f"the object moved at {speed:.3g} m/s"
        return ""


def lift_test(grasp: PlannedGrasp, settings: LiftSettings | None = None,
              grip_force: float | None = None) -> LiftTrial:
    """Execute ``grasp``: close, lift, hold, shake (see the module docstring).

    Parameters
    ----------
    grasp : PlannedGrasp
        With its surface (the mesh the beds press into and the table is laid under).
    settings : LiftSettings, optional
    grip_force : float, optional
        Squeeze force per pad, N (default: ``settings.grip_force``, else
        ``settings.grip_multiple`` times the plan's ``min_grip_force``).

    Returns
    -------
    LiftTrial
    """
    s = settings or LiftSettings()
    start = time.perf_counter()
    force = _squeeze_force(grasp, s, grip_force)
    run = _Run(grasp, s, force)
    with quiet_mujoco(run.mujoco):
        outcome, failed, why = run.execute()
    d = run.data
    lifted = float((np.asarray(d.xpos[run.object_id]) - run.start_com) @ run.up)
    details = {"nodes": run.nodes, "touched_s": run.touched,
               "stiffness_N_m3": list(run.scene.stiffness), "hand_start_m": run.hand.tolist(),
               "phase_ends_s": run.ends.tolist(),
               "pad_contacts_end": run.pad_contacts().tolist()}
    return LiftTrial(outcome == "held", outcome, failed, force, float(grasp.min_grip_force),
                     run.worst[0], run.worst[1], lifted, float(d.time),
                     time.perf_counter() - start, details, why)


def run_lift_test(grasp: PlannedGrasp, tests: tuple, grip_force: float | None,
                  settings: Any = None) -> list:
    """The engine-runner form of :func:`lift_test` (``tests`` must be ``("lift",)``;
    ``settings`` a :class:`LiftSettings` or None)."""
    if tuple(tests) != ("lift",):
        raise ValueError(f"test: the lift test runs alone, got {tests!r}")
    if settings is not None and not isinstance(settings, LiftSettings):
        raise ValueError(f"settings: the lift test takes LiftSettings, got "
                         f"{type(settings).__name__}")
    return [lift_test(grasp, settings, grip_force)]
