"""Slip tests of a planned grasp in Drake's hydroelastic contact (``--engine drake``).

:func:`run_drake_tests` runs the tests of :mod:`softgrasp.simulate.plan_check` with the
same meaning and the same predictions (:func:`~softgrasp.simulate.plan_check.predictions`)
on the rig of :mod:`softgrasp.simulate.drake_rig`: compliant box pads pressed into the
object's mesh, whose torsional and tangential resistance is Drake's friction on the
contact surface. The plan's ``e_n`` is never an input.

``grip``
    The grip at the plan's ``min_grip_force`` (which presses the pads to the planned
    depth), the weight ramped from 0 to ``ramp_overshoot`` times itself until the object
    slides; with ``s`` the weight factor the contacts resist then, simulated: the grip
    that holds the weight alone, ``motor / s`` (plus half the weight along the closing
    axis when the plan's value is the larger pad force): the soft cone scales with the
    grip. Plus holds at 0.9x and 1.1x the grip with gravity switched on over
    ``gravity_time`` (held: sliding slower than ``slip_speed`` in the second half of
    ``hold_time``). (The MuJoCo test lowers the grip instead; here that would draw the
    pads back over the curved surface, which Drake's rigid, regularised friction takes
    for sliding that spends the friction: tried on the built-in duck's best grasp, it read
    1.25x its grip force.)
``torsion``
    No gravity, grip ``F`` per pad, a torque about the closing axis ramped to twice
    ``F mu (e_n1 + e_n2)``; simulated: the torque the contacts resist once it turns.
``worst``
    No gravity, grip ``F``, the wrench ``-s u`` along the wrench ball's weakest direction
    ramped to twice ``2 F epsilon``; simulated: the ``s`` the contacts resist once it
    slides.

``F`` presses the pads to the planned depth. "The load the contacts resist" is read when
the object first slides at ``slip_speed``, on the plateau of Drake's regularised friction
(not at the creep before it, which starts below the limit), as the contacts' power
against the object's motion per unit of the load's: ``-(W . V) / (u . V)`` with ``W`` the
contact wrench, ``V`` the object's twist and ``u`` the load per unit. That is the
friction along the way the object slides, whatever the reference point of the torques:
the COM of an object turning about the grasp axis moves, and the contacts' force that
moves it has a moment about the COM that is not torsional friction.

``details`` give Drake's contact where the value was read: each pad's normal force,
area, centre of pressure, ``e_n`` (projected on the pad plane, as Winkler's), the
curved-area factor ``int p dA / P`` (friction acts on the surface, the normal force is
the projection of the pressure), the twist of the pressure about the pad normal, and the
prediction redone on Drake's own contacts (``predicted_on_drake_surface``, the soft cone
with that centre, ``e_n`` and friction; for torsion also minus the pressure's twist),
which separates the contact model's differences from the rest.

SI units (N, N·m, m).
"""

from __future__ import annotations

import math

import numpy as np

from ..quality import Contact, min_effort
from .drake_model import DrakeSettings, import_pydrake, limit_load
from .drake_rig import DrakeRig
from .plan_check import TESTS, SlipTest, predictions
from .rebuild import PlannedGrasp
from .scene import STANDARD_GRAVITY

__all__ = ["run_drake_tests"]

GRIP_FACTORS = (0.9, 1.1)


def _ratio(simulated: float, predicted: float) -> float:
    return simulated / predicted if predicted > 0 and math.isfinite(simulated) else math.nan


def _weight(grasp: PlannedGrasp) -> np.ndarray:
    scene = grasp.scene
    return np.r_[scene.mass * STANDARD_GRAVITY * np.asarray(scene.gravity, dtype=float),
                 np.zeros(3)]


class _Ramp:
    """One ramp of the load ``value * unit`` (a wrench on the object, [N, N·m]) from 0 to
    ``stop`` at a fixed grip, until the object slides at ``slip_speed``."""

    def __init__(self, rig: DrakeRig, grip: float, unit: np.ndarray, stop: float):
        s = rig.settings
        self.rig, self.unit = rig, np.asarray(unit, dtype=float)
        rig.reset(grip)
        state = self.before = rig.read()
        self.value, self.steps = 0.0, 0
        steps = max(2, int(round(s.ramp_time / s.time_step)))
        for k in range(1, steps + 1):
            value = stop * k / steps
            rig.set_load(value * self.unit)
            if not rig.step():
                break
            state, self.value, self.steps = rig.read(), value, k
            if state.speed > s.slip_speed:
                break
        self.state = state
        self.instability = rig.instability
        self.slipped = bool(not self.instability and state.speed > s.slip_speed)
        if not self.slipped and not self.instability:
            self.instability = rig.lost_contact("at the end of the ramp")
        self.surfaces: list = rig.surfaces() if not self.instability else [None, None]
        self.travel = rig.travel()

    def resisted(self) -> float:
        """The load the contacts resist along the object's motion, in units of ``unit``:
        ``-(W . V) / (u . V)`` (NaN unless it slipped)."""
        rate = float(self.unit @ self.state.velocity)
        if not self.slipped or not rate > 0:
            return math.nan
        return -float(self.state.wrench @ self.state.velocity) / rate


def _drake_contacts(grasp: PlannedGrasp, surfaces: list):
    """Soft contacts at Drake's own contact surfaces: its centre of pressure, and the
    friction and torsion its surface can give (``mu`` on the curved surface)."""
    mu = grasp.scene.pads[0].mu
    contacts = []
    for pad, found in zip(grasp.scene.pads, surfaces, strict=True):
        if found is None or not found["normal_force"] > 0:
            return None
        area_factor = found["pressure_integral"] / found["normal_force"]
        contacts.append(Contact(found["center_of_pressure"], pad.normal, mu * area_factor,
                                found["torsion_integral"] / found["pressure_integral"],
                                "soft"))
    return contacts


def _surface_details(grasp: PlannedGrasp, ramp: _Ramp, wrench: np.ndarray, objective: str,
                     total: float | None) -> dict:
    """Drake's contact where the value was read and the predictions redone on it: the
    soft cone there (``wrench`` the load per unit, as :func:`min_effort` takes it) and the
    exact limit of Coulomb friction on it (``limit_multiple``: of ``ramp.unit``)."""
    rig, surfaces = ramp.rig, ramp.surfaces
    out: dict = {
        "engine": "drake", "pieces_used": ["mesh", "mesh"],
        "piece": "the object's triangles under each pad, cut at its edges (rigid "
                 "hydroelastic); compliant box pads",
        "pad_stiffness_N_m3": [p.stiffness for p in rig.pads],
        "hydroelastic_modulus_Pa": [p.modulus for p in rig.pads],
        "pad_thickness_m": [p.thickness for p in rig.pads],
        "piece_triangles": [len(p.faces) for p in rig.pads],
        "pad_travel_m": ramp.travel, "ramp_steps": ramp.steps,
        "ramp_value_at_slip": ramp.value if ramp.slipped else math.nan,
        "plan_en_m": [p.en for p in grasp.scene.pads],
        "winkler_en_m": [p.winkler_en for p in rig.pads],
    }
    if any(s is None or not s["normal_force"] > 0 for s in surfaces):
        return out
    planned = np.array([c.position for c in grasp.contacts])
    cops = np.array([s["center_of_pressure"] for s in surfaces])
    out.update({
        "drake_normal_forces_N": [s["normal_force"] for s in surfaces],
        "drake_area_m2": [s["area"] for s in surfaces],
        "drake_center_of_pressure_m": cops,
        "contact_offset_m": np.linalg.norm(cops - planned, axis=1),
        "drake_en_m": [s["en"] for s in surfaces],
        "curved_area_factor": [s["pressure_integral"] / s["normal_force"] for s in surfaces],
        "pressure_twist_Nm": [s["twist"] for s in surfaces],
    })
    scene = grasp.scene
    mu, center, closing = scene.pads[0].mu, scene.center_of_mass, scene.closing
    out["limit_multiple"] = limit_load(surfaces, mu, ramp.unit, center, closing)
    # The same exact limit on the plan's own Winkler patches (pressure along the pad
    # normal, on the projected area), each scaled to Drake's normal force on that pad:
    # against the soft cone, that is the ellipse's error alone.
    winkler = [{"samples": (p.winkler_points, p.winkler_weights * s["normal_force"]
                            / float(np.sum(p.winkler_weights)),
                            np.broadcast_to(p.normal, p.winkler_points.shape))}
               for p, s in zip(rig.pads, surfaces, strict=True)]
    out["winkler_limit_multiple"] = limit_load(winkler, mu, ramp.unit, center, closing)
    contacts = _drake_contacts(grasp, surfaces)
    if contacts is not None:
        mean = objective == "mean_normal"
        effort = min_effort(contacts, wrench, grasp.scene.center_of_mass,
                            objective="sum_normal" if mean else objective)
        value = math.nan
        if effort.status == "optimal":
            value = effort.value / (2.0 if mean else 1.0)
            if total is not None:
                value = total / value
        out["predicted_on_drake_surface"] = value
    return out


def _motor_of(predicted: dict):
    # At rest p1 + p2 = 2 motor and p1 - p2 = the weight along the closing axis.
    half = (0.5 * abs(predicted["closing_weight"])
            if predicted["grip_definition"] == "max_normal" else 0.0)
    return lambda pad_force: max(pad_force - half, 0.0)


def _hold(rig: DrakeRig, motor: float) -> tuple[bool | None, float, float, str]:
    """Squeeze with ``motor`` N, switch gravity on and hold. Returns ``(held, fastest
    until half the hold, fastest in its second half, instability)``; ``held`` (None when
    the run was unstable) judges the second half: as the weight comes on, Drake's
    regularised friction lets a patch loaded near its torsional limit creep at up to
    about 1 mm/s for a few tens of milliseconds before it settles (or slides away)."""
    s = rig.settings
    weight = _weight(rig.grasp)
    rig.reset(motor)
    early = rig.run(s.gravity_time, lambda fraction: rig.set_load(fraction * weight))
    early = max(early, rig.run(0.5 * s.hold_time))
    late = rig.run(0.5 * s.hold_time)
    if not rig.instability and late < s.slip_speed:
        rig.instability = rig.lost_contact("while holding")
    if rig.instability:
        return None, early, late, rig.instability
    return bool(late < s.slip_speed), early, late, ""


def grip_test(grasp: PlannedGrasp, predicted: dict, settings: DrakeSettings) -> SlipTest:
    force, definition = predicted["grip"], predicted["grip_definition"]
    motor = _motor_of(predicted)
    rig = DrakeRig(grasp, force, settings)
    weight = _weight(grasp)
    ramp = _Ramp(rig, motor(force), weight, settings.ramp_overshoot)
    factor = ramp.resisted()
    half = force - motor(force)  # half the weight along the closing axis, or 0
    simulated = motor(force) / factor + half if factor > 0 else math.nan
    details = {"closing_weight_N": predicted["closing_weight"],
               "min_grip_force_is": definition, "weight_factor_resisted": factor,
               **_surface_details(grasp, ramp, weight, definition, None)}
    for key, name in (("limit_multiple", "predicted_by_limit_surface"),
                      ("winkler_limit_multiple", "predicted_by_winkler_limit")):
        limit = details.get(key, math.nan)
        details[name] = motor(force) / limit + half if limit > 0 else math.nan
    holds = {f: _hold(rig, motor(f * force)) for f in GRIP_FACTORS}
    details["hold_max_speed_m_s"] = {str(f): h[2] for f, h in holds.items()}
    details["settling_max_speed_m_s"] = {str(f): h[1] for f, h in holds.items()}
    runs = {"ramp": ramp.instability, **{f"hold at {f}x": h[3] for f, h in holds.items()}}
    unstable = [f"{name}: {why}" for name, why in runs.items() if why]
    slipped_low = holds[0.9][0]
    return SlipTest("grip", force, simulated, _ratio(simulated, force), "N", motor(force),
                    tuple(ramp.state.normal_forces), held_at_1_1=holds[1.1][0],
                    slipped_at_0_9=None if slipped_low is None else not slipped_low,
                    details=details, instability="; ".join(unstable))


def _load_test(name: str, grasp: PlannedGrasp, rig: DrakeRig, unit: np.ndarray,
               target: float, grip_force: float, extra: dict) -> tuple[SlipTest, _Ramp]:
    """Ramp the load ``value * unit`` (a wrench on the object) from 0 at grip ``F``."""
    ramp = _Ramp(rig, grip_force, unit, rig.settings.ramp_overshoot * target)
    simulated = ramp.resisted()
    details = {**extra, **_surface_details(grasp, ramp, unit, "sum_normal",
                                           float(np.sum(ramp.state.normal_forces)))}
    details["predicted_by_limit_surface"] = details.get("limit_multiple", math.nan)
    details["predicted_by_winkler_limit"] = details.get("winkler_limit_multiple", math.nan)
    return SlipTest(name, target, simulated, _ratio(simulated, target),
                    "N*m" if name == "torsion" else "N", grip_force,
                    tuple(ramp.state.normal_forces), details=details,
                    instability=ramp.instability), ramp


def torsion_test(grasp: PlannedGrasp, predicted: dict, grip_force: float,
                 rig: DrakeRig) -> SlipTest:
    c = grasp.scene.closing
    found = _load_test("torsion", grasp, rig, np.r_[0.0, 0.0, 0.0, c], predicted["torsion"],
                       grip_force, {"mu": grasp.scene.pads[0].mu})
    test, ramp = found
    d, surfaces = test.details, ramp.surfaces
    if "pressure_twist_Nm" in d:
        # Both pads' torsional friction at their own forces (the coupling keeps them
        # equal), against the pressure's own twist about the closing axis, which the load
        # must also overcome.
        twist = sum(float(c @ p.normal) * t for p, t in zip(rig.pads, d["pressure_twist_Nm"],
                                                              strict=True))
        d["pressure_twist_about_closing_Nm"] = twist
        d["predicted_on_drake_surface"] = (grasp.scene.pads[0].mu * sum(
            s["torsion_integral"] for s in surfaces) - twist)
    return test


def worst_test(grasp: PlannedGrasp, predicted: dict, grip_force: float,
               rig: DrakeRig) -> SlipTest:
    unit = -np.asarray(predicted["worst_wrench_unit"], dtype=float)
    return _load_test("worst", grasp, rig, unit, predicted["worst"], grip_force,
                      {"direction": predicted["worst_direction"],
                       "epsilon": predicted["worst_epsilon"],
                       "epsilon_status": predicted["worst_epsilon_status"],
                       "plan_epsilon": grasp.epsilon,
                       "predicted_by_min_effort": predicted["worst_socp"]})[0]


def run_drake_tests(grasp: PlannedGrasp, tests: tuple[str, ...], grip_force: float,
                    settings: DrakeSettings | None = None) -> list[SlipTest]:
    """Run the named slip tests of a planned grasp in Drake's hydroelastic contact.

    Parameters
    ----------
    grasp : PlannedGrasp
        From :func:`softgrasp.simulate.grasp_from_plan` or ``grasp_from_candidate`` (it
        carries the object's mesh and the gripper; the collision pieces it chose for
        MuJoCo are not used).
    tests : tuple of str
        Among ``"grip"``, ``"torsion"``, ``"worst"``, run in the order given.
    grip_force : float
        Motor force per pad for ``torsion`` and ``worst``, N (None: twice the plan's
        ``min_grip_force``).
    settings : DrakeSettings, optional

    Returns
    -------
    list of SlipTest
        As the MuJoCo tests' (same predictions); ``details["engine"]`` is ``"drake"``.

    Raises
    ------
    DrakeUnavailable
        pydrake is not installed (an ImportError saying ``pip install 'softgrasp[drake]'``).
    ValueError
        An unknown test, a grip force that is not a positive number, a grasp without its
        mesh.
    """
    names = (tests,) if isinstance(tests, str) else tuple(tests)
    for name in names:
        if name not in TESTS:
            raise ValueError(f"test: must be one of {TESTS}, got {name!r}")
    if grip_force is None:
        grip_force = 2.0 * grasp.min_grip_force
    if isinstance(grip_force, bool) or not isinstance(grip_force, (int, float)) or not (
            math.isfinite(grip_force) and grip_force > 0):
        raise ValueError(f"grip_force: must be a positive number of newtons, got "
                         f"{grip_force!r}")
    settings = settings or DrakeSettings()
    import_pydrake()
    predicted = predictions(grasp, float(grip_force))
    loaded = None
    out = []
    for name in names:
        if name == "grip":
            out.append(grip_test(grasp, predicted, settings))
            continue
        if loaded is None:  # torsion and worst share one rig (the same stiffness)
            loaded = DrakeRig(grasp, float(grip_force), settings)
        test = torsion_test if name == "torsion" else worst_test
        out.append(test(grasp, predicted, float(grip_force), loaded))
    return out
