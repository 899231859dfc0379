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

All quantities SI: forces N, torques N·m.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .scene import STANDARD_GRAVITY, GraspScene, SimSettings, build_model, import_mujoco

__all__ = ["HoldResult", "RampResult", "SlipRig", "hold_test", "ramp_test"]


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
    """

    slipped: bool
    load: float
    normal_forces: np.ndarray
    contacts: np.ndarray
    steps: int
    contact_points: np.ndarray = field(default_factory=lambda: np.full((2, 3), np.nan))
    contact_normals: np.ndarray = field(default_factory=lambda: np.full((2, 3), np.nan))


@dataclass(frozen=True)
class HoldResult:
    """Outcome of holding a fixed load: ``held`` is True when the object never slipped."""

    held: bool
    max_speed: float
    normal_forces: np.ndarray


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
        self.model = build_model(scene, self.settings)
        mj = self.mujoco
        self.object_id = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_BODY, "object")
        self.pad_ids = [mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_GEOM, f"pad{i}")
                        for i in (1, 2)]
        self.pad_dofs = [self.model.jnt_dofadr[mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_JOINT,
                                                             f"slide{i}")] for i in (1, 2)]
        self.points = np.array([p.contact_point for p in scene.pads], dtype=float)
        self.normals = np.array([p.normal for p in scene.pads], dtype=float)
        self.edge = np.array([0.5 * min(p.width, p.height) for p in scene.pads])
        self.data: Any = None  # mujoco.MjData, made by reset()

    # --- state ------------------------------------------------------------------------
    def reset(self, grip: float) -> None:
        """Fresh state, gravity off, both motors at ``grip`` N; squeeze for settle_time."""
        mj = self.mujoco
        self.data = mj.MjData(self.model)
        self.model.opt.gravity[:] = 0.0
        self.data.ctrl[:] = grip
        self.run(self.settings.settle_time)

    def run(self, duration: float, load: Callable[[float], Any] | None = None) -> float:
        """Step for ``duration`` s; ``load(fraction)`` is called before each step. Returns
        the largest slip speed seen."""
        steps = max(1, int(round(duration / self.settings.timestep)))
        fastest = 0.0
        for k in range(steps):
            if load is not None:
                load((k + 1) / steps)
            self.mujoco.mj_step(self.model, self.data)
            fastest = max(fastest, self.slip_speed())
        return fastest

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

    def contact_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's first contact point (m) and normal (into the object) on each pad."""
        d = self.data
        points, normals = np.full((2, 3), np.nan), np.full((2, 3), np.nan)
        for i in range(d.ncon):
            contact = d.contact[i]
            for k, pad in enumerate(self.pad_ids):
                if pad in (contact.geom1, contact.geom2) and np.isnan(points[k, 0]):
                    normal = np.array(contact.frame[:3])
                    points[k] = contact.pos
                    normals[k] = normal if normal @ self.normals[k] >= 0 else -normal
        return points, normals

    def normal_forces(self) -> tuple[np.ndarray, np.ndarray]:
        """Total normal force (N) and number of contacts on each pad."""
        mj, m, d = self.mujoco, self.model, self.data
        forces, counts = np.zeros(2), np.zeros(2, dtype=int)
        buffer = np.zeros(6)
        for i in range(d.ncon):
            contact = d.contact[i]
            for k, pad in enumerate(self.pad_ids):
                if pad in (contact.geom1, contact.geom2):
                    mj.mj_contactForce(m, d, i, buffer)
                    forces[k] += buffer[0]
                    counts[k] += 1
        return forces, counts


def hold_test(scene: GraspScene, grip: float, wrench: ArrayLike | None = None, gravity: bool = True,
              settings: SimSettings | None = None) -> HoldResult:
    """Squeeze with ``grip`` N per motor, switch gravity (and ``wrench``) on, and hold.

    Returns whether the object stayed put (slip speed below ``slip_speed`` throughout).
    """
    rig = SlipRig(scene, settings)
    s = rig.settings
    rig.reset(grip)
    wrench = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)

    def switch_on(fraction):
        if gravity:
            rig.set_gravity(fraction)
        rig.apply_wrench(fraction * wrench)

    fastest = rig.run(s.gravity_time, switch_on)
    fastest = max(fastest, rig.run(s.hold_time))
    forces, _ = rig.normal_forces()
    return HoldResult(bool(fastest < s.slip_speed), fastest, forces)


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
    rig.reset(grip_of(start))
    if gravity:
        rig.run(s.gravity_time, rig.set_gravity)
    load(rig, start)
    steps = max(2, int(round(s.ramp_time / s.timestep)))
    values = start + (stop - start) * np.arange(1, steps + 1) / steps
    history = []  # (value, forces, counts, speed) before each step
    slipped_at = None
    geometry = rig.contact_geometry()  # loaded, before the ramp
    for k, value in enumerate(values):
        forces, counts = rig.normal_forces()
        rig.data.ctrl[:] = grip_of(value)
        load(rig, value)
        rig.mujoco.mj_step(rig.model, rig.data)
        speed = rig.slip_speed()
        history.append((value, forces, counts, speed))
        if speed > s.slip_speed:
            slipped_at = k
            break
    if slipped_at is None:
        forces, counts = rig.normal_forces()
        return RampResult(False, float("nan"), forces, counts, len(values), *geometry)
    onset = slipped_at
    while onset > 0 and history[onset - 1][3] >= s.onset_speed:
        onset -= 1
    step = _onset_step(np.array([h[3] for h in history[onset:slipped_at + 1]])) + onset
    # The load at the onset, and the forces read in the last state held before it.
    value = start + (stop - start) * (step + 1.0) / steps
    _, forces, counts, _ = history[int(np.clip(np.floor(step + 1.0), 0, slipped_at))]
    return RampResult(True, float(value), forces, counts, slipped_at + 1, *geometry)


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
