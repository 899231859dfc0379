"""Slip tests of a two-pad grasp in MuJoCo: hold against gravity, ramp torsion, ramp a wrench.

Every test first squeezes the object without gravity (the pads settle onto it), then
loads it. Slip is read from velocities: the object's speed relative to each pad,
tangential at the planned contact point plus its spin about the pad normal times the
pad's half size (the sliding speed at the pad's edge). A load that makes that speed
exceed ``SimSettings.slip_speed`` has made the object slip; the slip started at the last
step before that whose speed was below ``onset_speed`` (with ``noslip_iterations`` a
holding grasp moves at ~1e-15 m/s, so the onset is sharp). The load at the onset is the
simulated resistance; a ramp's resolution is ``ramp_overshoot / (ramp_time / timestep)``
of the prediction (0.2 % by default).

A run that blows up is reported as unstable, never as a hold or a slip. MuJoCo zeroes a
control it finds NaN, infinite or above 1e10, and resets the whole state to rest when a
position, velocity or acceleration is; a slip test would then read the resting object
as held. So the rig stops at the first step after which MuJoCo counted such a value, the
object moved faster than ``SimSettings.runaway_speed``, or a pad squeezing with a
positive force touches nothing (it went through the object in one step: too large a
force for the time step). ``instability`` in the results says which and with what force.

All quantities SI: forces N, torques N·m.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .scene import STANDARD_GRAVITY, GraspScene, SimSettings, import_mujoco

__all__ = ["HoldResult", "RampResult", "SlipRig", "hold_test", "ramp_test"]

# MuJoCo's warnings that mean the state it integrates is no longer the scene's: what it
# found NaN, infinite or above mjMAXVAL (1e10), per mjtWarning name.
BAD_VALUES = {"mjWARN_BADCTRL": "motor force of actuator", "mjWARN_BADQPOS": "position of DOF",
              "mjWARN_BADQVEL": "velocity of DOF", "mjWARN_BADQACC": "acceleration of DOF"}


@dataclass(frozen=True)
class RampResult:
    """Outcome of a load ramp.

    Attributes
    ----------
    slipped : bool
        The object slipped before the ramp ended.
    load : float
        The ramp value at the slip onset (NaN when it never slipped): ``sqrt(speed)``,
        linear in time once the object slides under a linear ramp, extrapolated to zero.
    normal_forces : (2,) ndarray
        Pad normal forces read back from MuJoCo's contacts in that last held state (or at
        the end of the ramp), N.
    contacts : (2,) ndarray of int
        Contacts MuJoCo reported per pad then (one each, unless ``multiccd``).
    steps : int
    contact_points, contact_normals : (2, 3) ndarray
        MuJoCo's (first) contact point on each pad (m) and its normal into the object,
        with the load about to be ramped (NaN without contact).
    instability : str
        Why the simulation was stopped as unstable ("" when it was not); ``slipped`` is
        then False and ``load`` NaN: the run says nothing about the grasp.
    """

    slipped: bool
    load: float
    normal_forces: np.ndarray
    contacts: np.ndarray
    steps: int
    contact_points: np.ndarray = field(default_factory=lambda: np.full((2, 3), np.nan))
    contact_normals: np.ndarray = field(default_factory=lambda: np.full((2, 3), np.nan))
    instability: str = ""

    @property
    def outcome(self) -> str:
        """``"slipped"``, ``"no slip"`` or ``"unstable"``."""
        return "unstable" if self.instability else "slipped" if self.slipped else "no slip"


@dataclass(frozen=True)
class HoldResult:
    """Outcome of holding a fixed load: ``held`` is True when the object never slipped.

    An unstable run (``instability`` says why) is not held: ``held`` is False.
    """

    held: bool
    max_speed: float
    normal_forces: np.ndarray
    instability: str = ""

    @property
    def outcome(self) -> str:
        """``"held"``, ``"slipped"`` or ``"unstable"``."""
        return "unstable" if self.instability else "held" if self.held else "slipped"


@contextmanager
def quiet_mujoco(mujoco: Any) -> Iterator[list[str]]:
    """Collect MuJoCo's warnings instead of letting it print them.

    An unstable run makes MuJoCo print (and append to ``MUJOCO_LOG.TXT`` in the working
    directory) one warning per step, a thousand per ramp; the rig reports the
    instability itself. Any other warning is passed on once as a ``RuntimeWarning``.
    """
    previous = mujoco.get_mju_user_warning()
    messages: list[str] = []
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)
        others = [re.sub(r"\s*Time = [-+.\deE]+\.?$", "", m) for m in messages
                  if "unstable" not in m]
        for text in dict.fromkeys(others):
            warnings.warn(f"MuJoCo: {text}", RuntimeWarning, stacklevel=3)


class SlipRig:
    """A compiled scene with helpers to squeeze, load and watch it.

    Parameters
    ----------
    scene : GraspScene
    settings : SimSettings, optional
    """

    def __init__(self, scene: GraspScene, settings: SimSettings | None = None):
        self.mujoco = import_mujoco()
        self.scene = scene
        self.settings = settings or SimSettings()
        self.model = scene.compile(self.settings)
        mj = self.mujoco
        self.object_id = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_BODY, "object")
        # A contact belongs to a pad when one of its geoms is on the pad's body: one box
        # per pad in the one-contact model, a bed of spheres in the distributed one.
        self.pad_bodies = [mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_BODY, f"pad{i}")
                           for i in (1, 2)]
        self.pad_dofs = [self.model.jnt_dofadr[mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_JOINT,
                                                             f"slide{i}")] for i in (1, 2)]
        self.points = np.array([p.contact_point for p in scene.pads], dtype=float)
        self.normals = np.array([p.normal for p in scene.pads], dtype=float)
        self.edge = np.array([0.5 * min(p.width, p.height) for p in scene.pads])
        self.pad_qpos = [self.model.jnt_qposadr[mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_JOINT,
                                                              f"slide{i}")] for i in (1, 2)]
        self.bad_values = np.array([int(getattr(mj.mjtWarning, name)) for name in BAD_VALUES])
        self.data: Any = None  # mujoco.MjData, made by reset()
        self.grip = 0.0
        self.instability = ""  # why the run stopped as unstable; "" while it is sound

    # --- state ------------------------------------------------------------------------
    def reset(self, grip: float) -> None:
        """Fresh state, gravity off, both motors at ``grip`` N; squeeze for settle_time.

        The pads start touching, or pressed ``scene.initial_press(grip)`` into the object
        (a bed of contacts: its rigid nodes would slide along a curved surface while
        pressing in, and friction would lock that in as shear)."""
        mj = self.mujoco
        self.data = mj.MjData(self.model)
        self.instability = ""
        self.model.opt.gravity[:] = 0.0
        press = self.scene.initial_press(grip)
        if press:
            self.data.qpos[self.pad_qpos] = press
            mj.mj_forward(self.model, self.data)
        self.set_grip(grip)
        self.run(self.settings.settle_time)
        if not self.instability:
            self.instability = self.lost_contact("while squeezing")

    def set_grip(self, grip: float) -> None:
        """Both motors at ``grip`` N."""
        self.grip = float(grip)
        self.data.ctrl[:] = grip

    def step(self) -> bool:
        """One ``mj_step``; False once the run is unstable (``instability`` says why)."""
        self.mujoco.mj_step(self.model, self.data)
        if not self.instability:
            self.instability = self.diagnose()
        return not self.instability

    def run(self, duration: float, load: Callable[[float], Any] | None = None) -> float:
        """Step for ``duration`` s; ``load(fraction)`` is called before each step. Returns
        the largest slip speed seen; stops early when the run turns unstable."""
        steps = max(1, int(round(duration / self.settings.timestep)))
        fastest = 0.0
        for k in range(steps):
            if self.instability:
                break
            if load is not None:
                load((k + 1) / steps)
            if self.step():
                fastest = max(fastest, self.slip_speed())
        return fastest

    # --- instability ------------------------------------------------------------------
    def diagnose(self) -> str:
        """Why the state is unsound after a step ("" when it is not)."""
        d = self.data
        counts = d.warning.number[self.bad_values]
        if counts.any():
            k = int(np.flatnonzero(counts)[0])
            what = list(BAD_VALUES.values())[k]
            where = int(d.warning.lastinfo[self.bad_values[k]])
            reset = "" if k == 0 else " and reset the state"
            return (f"MuJoCo found a NaN, infinite or huge (> 1e10) {what} {where}{reset}, "
                    f"with {self.grip:.4g} N per pad")
        angular = float(np.linalg.norm(d.qvel[3:6])) * self.scene.torque_scale
        speed = float(np.linalg.norm(d.qvel[0:3])) + angular
        if not speed <= self.settings.runaway_speed:  # NaN too
            return (f"the object moved at {speed:.3g} m/s (runaway_speed "
                    f"{self.settings.runaway_speed:g} m/s), with {self.grip:.4g} N per pad")
        return ""

    def lost_contact(self, when: str) -> str:
        """Why a pad pushing with a positive force touches nothing ("" when both touch).

        Pads only ever touch the object; one that pushes and touches nothing went through
        it in a step (in a real gripper it could not), and a "hold" read then is void.
        """
        if not self.grip > 0:
            return ""
        _, counts = self.normal_forces()
        if counts.all():
            return ""
        pad = int(np.flatnonzero(counts == 0)[0])
        travel = abs(float(self.data.qpos[self.pad_qpos[pad]]))
        return (f"pad {pad + 1} lost contact with the object {when} with {self.grip:.4g} N "
                f"per pad (it moved {travel:.3g} m: through the object)")

    def set_gravity(self, fraction: float) -> None:
        self.model.opt.gravity[:] = (fraction * STANDARD_GRAVITY
                                     * np.asarray(self.scene.gravity, dtype=float))

    def apply_wrench(self, wrench: ArrayLike) -> None:
        """External wrench on the object: force (N) at its centre of mass and torque (N·m)."""
        self.data.xfrc_applied[self.object_id] = np.asarray(wrench, dtype=float)

    def slip_speed(self) -> float:
        """Largest sliding speed of the object relative to a pad (m/s)."""
        d = self.data
        linear = d.qvel[0:3]
        rotation = d.xmat[self.object_id].reshape(3, 3)
        angular = rotation @ d.qvel[3:6]  # the free joint's angular velocity is local
        levers = self.points - d.xipos[self.object_id]
        pad_velocity = np.array([d.qvel[dof] for dof in self.pad_dofs])[:, None] * self.normals
        relative = linear + np.cross(angular, levers) - pad_velocity
        normal_part = np.sum(relative * self.normals, axis=1)
        tangential = np.linalg.norm(relative - normal_part[:, None] * self.normals, axis=1)
        spin = np.abs(self.normals @ angular) * self.edge
        return float(np.max(tangential + spin))

    def pad_contacts(self) -> list[tuple[int, int, np.ndarray, np.ndarray, float]]:
        """Every contact on a pad: ``(pad index, contact index, point (m), normal into the
        object, normal force (N))`` (the force as in :meth:`normal_forces`)."""
        c = self.contact_arrays()
        forces = c["pad_force"] if self.scene.PAD_NORMAL_FORCES else c["normal_force"]
        return [(int(k), int(i), p, n, float(f)) for k, i, p, n, f in zip(
            c["pad"], c["index"], c["point"], c["normal"], forces, strict=True)]

    def contact_arrays(self) -> dict:
        """The pads' contacts as arrays (a bed has hundreds, read every step).

        Keys: ``pad`` (0 or 1), ``index`` (in ``data.contact``), ``point`` (m), ``normal``
        (unit, into the object), ``normal_force`` (N, along the contact's normal: what
        its friction cone scales with), ``pad_force`` (N, the whole contact force's
        component along the pad normal: what the pad pushes with), ``penetration`` (m).
        """
        mj, m, d = self.mujoco, self.model, self.data
        contacts = d.contact
        ncon = d.ncon
        pads = np.full(ncon, -1)
        if ncon:
            bodies = np.stack([m.geom_bodyid[contacts.geom1], m.geom_bodyid[contacts.geom2]], 1)
            for k, pad in enumerate(self.pad_bodies):
                pads[np.any(bodies == pad, axis=1)] = k
        index = np.flatnonzero(pads >= 0)
        pads = pads[index]
        frames = np.asarray(contacts.frame).reshape(ncon, 3, 3)[index]
        local = np.zeros((len(index), 3))
        if m.opt.cone == mj.mjtCone.mjCONE_ELLIPTIC:
            # Elliptic cones keep the contact-frame force in the rows themselves.
            address = np.asarray(contacts.efc_address)[index]
            dims = np.asarray(contacts.dim)[index]
            for j in range(3):
                rows = np.where((dims > j) & (address >= 0), address + j, -1)
                local[:, j] = np.where(rows >= 0, d.efc_force[np.maximum(rows, 0)], 0.0)
        else:
            buffer = np.zeros(6)
            for row, i in enumerate(index):
                mj.mj_contactForce(m, d, int(i), buffer)
                local[row] = buffer[:3]
        pad_normals = self.normals[pads]
        sign = np.where(np.sum(frames[:, 0] * pad_normals, axis=1) >= 0, 1.0, -1.0)
        world = np.einsum("cji,cj->ci", frames, local)  # the frame's rows are its axes
        return {"pad": pads, "index": index, "point": np.asarray(contacts.pos)[index],
                "normal": sign[:, None] * frames[:, 0], "normal_force": local[:, 0],
                "pad_force": sign * np.sum(world * pad_normals, axis=1),
                "penetration": -np.asarray(contacts.dist)[index]}

    def contact_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Where each pad's contact is (m) and its normal (into the object): the one
        contact's, or the force-weighted mean over a pad's contacts (its centre of
        pressure); NaN without contact."""
        points, normals = np.full((2, 3), np.nan), np.full((2, 3), np.nan)
        contacts = self.pad_contacts()
        for k in range(2):
            mine = [(p, n, f) for pad, _, p, n, f in contacts if pad == k]
            if not mine:
                continue
            weights = np.array([max(f, 0.0) for _, _, f in mine])
            weights = weights / weights.sum() if weights.sum() > 0 else np.full(
                len(mine), 1.0 / len(mine))
            points[k] = weights @ np.array([p for p, _, _ in mine])
            normal = weights @ np.array([n for _, n, _ in mine])
            normals[k] = normal / np.linalg.norm(normal)
        return points, normals

    def normal_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Total normal force (N) and number of contacts on each pad."""
        c = self.contact_arrays()
        forces = c["pad_force"] if self.scene.PAD_NORMAL_FORCES else c["normal_force"]
        return (np.bincount(c["pad"], weights=forces, minlength=2)[:2],
                np.bincount(c["pad"], minlength=2)[:2].astype(int))


def hold_test(scene: GraspScene, grip: float, wrench: ArrayLike | None = None, gravity: bool = True,
              settings: SimSettings | None = None) -> HoldResult:
    """Squeeze with ``grip`` N per motor, switch gravity (and ``wrench``) on, and hold.

    Returns whether the object stayed put (slip speed below ``slip_speed`` throughout);
    an unstable run is not held (``instability`` says why).
    """
    rig = SlipRig(scene, settings)
    s = rig.settings
    wrench = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)

    def switch_on(fraction):
        if gravity:
            rig.set_gravity(fraction)
        rig.apply_wrench(fraction * wrench)

    with quiet_mujoco(rig.mujoco):
        rig.reset(grip)
        fastest = rig.run(s.gravity_time, switch_on)
        fastest = max(fastest, rig.run(s.hold_time))
    held = bool(fastest < s.slip_speed)
    if held and not rig.instability:
        rig.instability = rig.lost_contact("while holding")
    forces, _ = rig.normal_forces()
    return HoldResult(held and not rig.instability, fastest, forces, rig.instability)


def ramp_test(scene: GraspScene, grip: float | Callable[[float], float],
              load: Callable[[SlipRig, float], Any], start: float, stop: float,
              gravity: bool, settings: SimSettings | None = None) -> RampResult:
    """Ramp a scalar load linearly from ``start`` to ``stop`` until the object slips.

    Parameters
    ----------
    grip : float or callable
        Motor force per pad, N; a callable ``grip(value)`` is re-evaluated along the ramp
        (the grip test ramps the grip force itself).
    load : callable
        ``load(rig, value)`` applies the load of ramp value ``value`` (e.g. a wrench).
    start, stop : float
        Ramp values.
    gravity : bool
        Gravity on (switched on over ``gravity_time`` before the ramp) or off.
    """
    rig = SlipRig(scene, settings)
    s = rig.settings
    grip_of = grip if callable(grip) else (lambda value: grip)
    with quiet_mujoco(rig.mujoco):
        rig.reset(grip_of(start))
        if gravity:
            rig.run(s.gravity_time, rig.set_gravity)
        geometry, history = _ramp(rig, grip_of, load, start, stop)
    steps = max(2, int(round(s.ramp_time / s.timestep)))
    slipped_at = len(history) - 1
    if rig.instability or not history or history[-1][3] <= s.slip_speed:
        if not rig.instability:
            rig.instability = rig.lost_contact("at the end of the ramp")
        forces, counts = rig.normal_forces()
        return RampResult(False, float("nan"), forces, counts, len(history), geometry[0],
                          geometry[1], rig.instability)
    onset = slipped_at
    while onset > 0 and history[onset - 1][3] >= s.onset_speed and not (
            s.onset_monotone and history[onset - 1][3] >= history[onset][3]):
        onset -= 1
    step = _onset_step(np.array([h[3] for h in history[onset:slipped_at + 1]])) + onset
    # The load at the onset, and the forces read in the last state held before it.
    value = start + (stop - start) * (step + 1.0) / steps
    _, forces, counts, _ = history[int(np.clip(np.floor(step + 1.0), 0, slipped_at))]
    return RampResult(True, float(value), forces, counts, slipped_at + 1, *geometry)


def _ramp(rig: SlipRig, grip_of: Callable[[float], float],
          load: Callable[[SlipRig, float], Any], start: float,
          stop: float) -> tuple[tuple[np.ndarray, np.ndarray], list]:
    """Ramp until the object slips, the ramp ends or the run turns unstable.

    Returns the contact geometry before the ramp and the history ``(value, forces,
    counts, speed)`` of its steps, with the forces read before each step.
    """
    s = rig.settings
    load(rig, start)
    geometry = rig.contact_geometry()  # loaded, before the ramp
    history: list = []
    if rig.instability:
        return geometry, history
    steps = max(2, int(round(s.ramp_time / s.timestep)))
    values = start + (stop - start) * np.arange(1, steps + 1) / steps
    for value in values:
        forces, counts = rig.normal_forces()
        rig.set_grip(grip_of(value))
        load(rig, value)
        if not rig.step():
            break
        speed = rig.slip_speed()
        history.append((value, forces, counts, speed))
        if speed > s.slip_speed:
            break
    return geometry, history


def _onset_step(speeds: np.ndarray) -> float:
    """When the slip began, in steps after the first of ``speeds`` (fractional, < 0).

    ``speeds[j]`` is measured at the end of step ``j``, when the ramp has reached value
    ``j``; the result ``x`` says the ramp's value at ``x`` (between steps) was the limit.

    Past the limit a linear ramp leaves an unbalanced load growing like ``t - t0``, so the
    sliding speed grows like ``(t - t0)²``: ``sqrt(speed)`` is a line in ``t`` whose zero is
    the onset. Heavy objects take tens of steps to reach ``onset_speed``; without this the
    load would be read that late (0.5 % high on a 0.76 kg bottle at the default ramp).
    Falls back to ``-1`` (the last value before the first step above ``onset_speed``)
    when the fit is not usable.
    """
    if len(speeds) < 3:
        return -1.0
    t = np.arange(len(speeds), dtype=float)
    root = np.sqrt(speeds)
    slope, intercept = np.polyfit(t, root, 1)
    if not slope > 0:
        return -1.0
    return float(np.clip(-intercept / slope, -len(speeds), 0.0))
