"""The slip tests of one planned grasp and their predictions (the ``mujoco`` engine's tests).

:func:`run_tests` takes a rebuilt grasp (:mod:`softgrasp.simulate.rebuild`) and runs

``grip``
    Hold the weight. Predicted: the plan's ``min_grip_force``, the larger pad force
    (``max_normal``; or the mean of the two, the actuator's force per jaw, if the plan
    computed that: both are recomputed and the matching one is used, ``details
    ["min_grip_force_is"]``). Simulated: that force, read back from MuJoCo's contacts, at
    which the object starts to slip while the grip force ramps down. Also two holds at
    0.9x and 1.1x the prediction (``slipped_at_0.9``, ``held_at_1.1``).
``torsion``
    No gravity, a known grip force ``F`` per pad, a torque about the closing axis ramped
    until the object turns. Predicted: ``F mu (en_1 + en_2)`` (``2 F mu en`` for equal
    pads), N·m.
``worst``
    No gravity, the same ``F``, a wrench ramped along the weakest direction ``u`` of the
    wrench ball (:func:`softgrasp.quality.wrench_ball`, recomputed from the plan's contacts;
    forces in N, torques divided by ``torque_scale``). The object is loaded with
    ``-s u``, so the pads must supply ``+s u``; with a total normal force ``2F`` they can
    up to ``s = 2 F epsilon``. Predicted and simulated are that magnitude ``s`` (N).

Each result carries ``predicted``, ``simulated`` and ``ratio = simulated / predicted``,
and an ``outcome``: ``"slipped"``, ``"no slip"`` (held to the end of the ramp) or
``"unstable"`` (the simulation blew up, :mod:`softgrasp.simulate.slip` says how; then
nothing is simulated, and nothing held).

The tests run on whatever scene the grasp carries: the one-contact scene of
:mod:`softgrasp.simulate.scene` (each pad's soft contact with ``mu`` and ``en`` from the
plan: MuJoCo takes ``en`` as an input and nothing here checks it), or a bed of contacts
(:mod:`softgrasp.simulate.bed_check`, where ``e_n`` emerges). A plan and an engine are
put together by :func:`softgrasp.simulate.engines.simulate_plan`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from ..quality import Contact, min_effort, wrench_ball
from .rebuild import PlanFieldError, PlannedGrasp, grasp_from_plan
from .scene import STANDARD_GRAVITY, SimSettings
from .slip import hold_test, ramp_test

__all__ = ["TESTS", "PlanFieldError", "SlipTest", "grasp_from_plan", "predictions",
           "run_tests"]

TESTS = ("grip", "torsion", "worst")
GRIP_FACTORS = (0.9, 1.1)


@dataclass(frozen=True)
class SlipTest:
    """One slip test: the prediction, MuJoCo's value and their ratio.

    Attributes
    ----------
    test : str
        ``"grip"``, ``"torsion"`` or ``"worst"``.
    predicted, simulated : float
        N (grip: the larger pad force; worst: the wrench magnitude ``s``) or N·m (torsion);
        ``simulated`` is NaN when the object did not slip within the ramp.
    ratio : float
        ``simulated / predicted``.
    unit : str
    grip_force : float
        Motor force per pad during the load (N); for ``grip`` the value at the slip.
    normal_forces : (2,) tuple
        Pad normal forces MuJoCo reported in the last held state, N.
    held_at_1_1, slipped_at_0_9 : bool or None
        ``grip`` only: the two holds at 1.1x and 0.9x the prediction (None when that hold
        was unstable).
    details : dict
        Test-specific values (the direction, a cross-check of the prediction, ...).
    instability : str
        Why a run of the test was unstable ("" when none was).
    """

    test: str
    predicted: float
    simulated: float
    ratio: float
    unit: str
    grip_force: float
    normal_forces: tuple
    held_at_1_1: bool | None = None
    slipped_at_0_9: bool | None = None
    details: dict = field(default_factory=dict)
    instability: str = ""

    @property
    def outcome(self) -> str:
        """``"slipped"``, ``"no slip"`` or ``"unstable"``."""
        if self.instability:
            return "unstable"
        return "slipped" if math.isfinite(self.simulated) else "no slip"

    def to_dict(self) -> dict:
        out = {"test": self.test, "outcome": self.outcome, "predicted": _num(self.predicted),
               "simulated": _num(self.simulated), "ratio": _num(self.ratio),
               "unit": self.unit, "grip_force": _num(self.grip_force),
               "normal_forces": [_num(v) for v in self.normal_forces],
               "instability": self.instability or None}
        if self.test == "grip":
            out["held_at_1.1"] = self.held_at_1_1
            out["slipped_at_0.9"] = self.slipped_at_0_9
        out["details"] = _plain(self.details)
        return out


def _num(value):
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _num(value)
    return value


# --------------------------------------------------------------------------------------
# Predictions and tests
# --------------------------------------------------------------------------------------


def predictions(grasp: PlannedGrasp, grip_force: float) -> dict:
    """Predicted resistances for the three tests (SI units) and their cross-checks."""
    scene = grasp.scene
    c = scene.closing
    weight = scene.mass * STANDARD_GRAVITY * scene.gravity
    ens = [p.en for p in scene.pads]
    mu = scene.pads[0].mu
    ball = wrench_ball(grasp.contacts, scene.center_of_mass, scene.torque_scale, norm="L1",
                       tol=grasp.epsilon_tol, max_iterations=grasp.epsilon_iterations)
    direction = np.asarray(ball.direction, dtype=float)
    physical = np.r_[direction[:3], direction[3:] * scene.torque_scale]
    effort = min_effort(grasp.contacts, -physical, scene.center_of_mass,
                        objective="sum_normal")
    gravity_load = np.r_[weight, 0.0, 0.0, 0.0]
    largest = min_effort(grasp.contacts, gravity_load, scene.center_of_mass, "max_normal")
    total = min_effort(grasp.contacts, gravity_load, scene.center_of_mass, "sum_normal")
    return {
        "grip": grasp.min_grip_force,
        "grip_definition": _grip_definition(grasp.min_grip_force, largest, total),
        "closing_weight": float(weight @ c),
        "torsion": grip_force * mu * float(sum(ens)),
        "worst": 2.0 * grip_force * float(ball.value),
        "worst_epsilon": float(ball.value),
        "worst_epsilon_status": ball.status,
        "worst_direction": direction,
        "worst_wrench_unit": physical,
        # The same limit from the least total normal force that resists -u (one SOCP).
        "worst_socp": (2.0 * grip_force / effort.value if effort.status == "optimal"
                       else float("nan")),
    }


def _grip_definition(value: float, largest, total) -> str:
    """Which force the plan's ``min_grip_force`` is: the larger pad force or the mean.

    The two differ only when the weight has a component along the closing axis (the
    pads' normal forces then differ by it); the plan is recomputed both ways and the one
    that matches names the meaning (``"max_normal"`` when they agree).
    """
    candidates = {"max_normal": largest.value if largest.status == "optimal" else np.nan,
                  "mean_normal": 0.5 * total.value if total.status == "optimal" else np.nan}
    errors = {k: abs(v - value) / value for k, v in candidates.items() if np.isfinite(v)}
    if not errors:
        return "max_normal"
    return min(errors, key=lambda k: (errors[k] > 1e-3, k != "max_normal", errors[k]))


def _ratio(simulated: float, predicted: float) -> float:
    return simulated / predicted if predicted > 0 and math.isfinite(simulated) else math.nan


def _geometry(ramp, grasp: PlannedGrasp, wrench, objective: str, total: float | None):
    """Where MuJoCo's contacts are, and the prediction redone at those contacts.

    The prediction at MuJoCo's contacts separates two causes of a disagreement: the
    contact location (a rigid mesh touches a flat pad at a vertex of its hull, not at the
    Winkler centre of pressure) and the contact mechanics. ``wrench`` is the unit load
    (the object's external wrench per unit ramp value); with ``total`` the prediction is
    ``total / (least total normal force resisting it)``, else the least larger pad force.
    """
    points, normals = ramp.contact_points, ramp.contact_normals
    out = {"contacts_per_pad": ramp.contacts, "pieces_used": list(grasp.pieces_used),
           "mujoco_contact_points_m": points,
           "contact_offset_m": np.linalg.norm(points - np.array(
               [c.position for c in grasp.contacts]), axis=1),
           "normal_angle_deg": np.degrees(np.arccos(np.clip(np.abs(np.sum(
               normals * np.array([c.normal for c in grasp.contacts]), axis=1)), 0, 1)))}
    if np.all(np.isfinite(points)) and np.all(np.isfinite(normals)):
        moved = [Contact(p, n, c.mu, c.en, "soft") for p, n, c in zip(points, normals,
                                                                         grasp.contacts,
                                                                         strict=True)]
        mean = objective == "mean_normal"
        effort = min_effort(moved, wrench, grasp.scene.center_of_mass,
                            objective="sum_normal" if mean else objective)
        value = float("nan")
        if effort.status == "optimal":
            value = effort.value / (2.0 if mean else 1.0)
            if total is not None:
                value = total / value
        out["predicted_at_mujoco_contacts"] = value
    return out


def grip_test(grasp: PlannedGrasp, predicted: dict, settings: SimSettings) -> SlipTest:
    scene, force = grasp.scene, predicted["grip"]
    definition = predicted["grip_definition"]
    # At rest p1 + p2 = 2 motor and p1 - p2 = the weight along the closing axis.
    half_closing = 0.5 * abs(predicted["closing_weight"]) if definition == "max_normal" else 0.0

    def motor(pad_force):
        return max(pad_force - half_closing, 0.0)

    ramp = ramp_test(scene, motor, lambda rig, value: None, 1.5 * force, 0.3 * force,
                     gravity=True, settings=settings)
    measure = np.max if definition == "max_normal" else np.mean
    simulated = float(measure(ramp.normal_forces)) if ramp.slipped else math.nan
    holds = {f: hold_test(scene, motor(f * force), settings=settings) for f in GRIP_FACTORS}
    runs = {"ramp": ramp.instability, **{f"hold at {f}x": h.instability
                                         for f, h in holds.items()}}
    unstable = [f"{name}: {why}" for name, why in runs.items() if why]
    return SlipTest("grip", force, simulated, _ratio(simulated, force), "N",
                    motor(ramp.load) if ramp.slipped else math.nan,
                    tuple(ramp.normal_forces),
                    held_at_1_1=None if holds[1.1].instability else holds[1.1].held,
                    slipped_at_0_9=None if holds[0.9].instability else not holds[0.9].held,
                    instability="; ".join(unstable),
                    details={"closing_weight_N": predicted["closing_weight"],
                             "min_grip_force_is": definition,
                             "hold_max_speed_m_s": {str(f): h.max_speed
                                                    for f, h in holds.items()},
                             **_geometry(ramp, grasp, np.r_[scene.mass * STANDARD_GRAVITY
                                                            * scene.gravity, 0, 0, 0],
                                         definition, None)})


def torsion_test(grasp: PlannedGrasp, predicted: dict, grip_force: float,
                 settings: SimSettings) -> SlipTest:
    scene = grasp.scene
    c = scene.closing
    target = predicted["torsion"]
    ramp = ramp_test(scene, grip_force,
                     lambda rig, value: rig.apply_wrench(np.r_[0.0, 0.0, 0.0, value * c]),
                     0.0, settings.ramp_overshoot * target, gravity=False, settings=settings)
    simulated = ramp.load if ramp.slipped else math.nan
    return SlipTest("torsion", target, simulated, _ratio(simulated, target), "N*m",
                    grip_force, tuple(ramp.normal_forces), instability=ramp.instability,
                    details={"en_m": [p.en for p in scene.pads], "mu": scene.pads[0].mu,
                             **_geometry(ramp, grasp, np.r_[0.0, 0.0, 0.0, c], "sum_normal",
                                         2.0 * grip_force)})


def worst_test(grasp: PlannedGrasp, predicted: dict, grip_force: float,
               settings: SimSettings) -> SlipTest:
    scene = grasp.scene
    unit = predicted["worst_wrench_unit"]
    target = predicted["worst"]
    ramp = ramp_test(scene, grip_force, lambda rig, value: rig.apply_wrench(-value * unit),
                     0.0, settings.ramp_overshoot * target, gravity=False, settings=settings)
    simulated = ramp.load if ramp.slipped else math.nan
    return SlipTest("worst", target, simulated, _ratio(simulated, target), "N", grip_force,
                    tuple(ramp.normal_forces), instability=ramp.instability,
                    details={"direction": predicted["worst_direction"],
                             "epsilon": predicted["worst_epsilon"],
                             "epsilon_status": predicted["worst_epsilon_status"],
                             "plan_epsilon": grasp.epsilon,
                             "predicted_by_min_effort": predicted["worst_socp"],
                             **_geometry(ramp, grasp, -unit, "sum_normal",
                                         2.0 * grip_force)})


def _tests(test) -> tuple:
    names = TESTS if test in ("all", None) else (test,) if isinstance(test, str) else tuple(test)
    for name in names:
        if name not in TESTS:
            raise ValueError(f"test: must be one of {TESTS + ('all',)}, got {name!r}")
    return names


def run_tests(grasp: PlannedGrasp, test: str | Iterable[str] = "all",
              grip_force: float | None = None, settings: SimSettings | None = None) -> list:
    """Run the named tests on a rebuilt grasp; see :func:`simulate_plan`."""
    names = _tests(test)
    settings = settings or SimSettings()
    if grip_force is None:
        grip_force = 2.0 * grasp.min_grip_force
    elif not (isinstance(grip_force, (int, float)) and math.isfinite(grip_force)
              and grip_force > 0):
        raise ValueError(f"grip_force: must be a positive number of newtons, got "
                         f"{grip_force!r}")
    predicted = predictions(grasp, float(grip_force))
    out = []
    for name in names:
        if name == "grip":
            out.append(grip_test(grasp, predicted, settings))
        elif name == "torsion":
            out.append(torsion_test(grasp, predicted, float(grip_force), settings))
        else:
            out.append(worst_test(grasp, predicted, float(grip_force), settings))
    return out
