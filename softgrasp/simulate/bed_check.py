"""The ``mujoco-bed`` engine: the slip tests with each pad a bed of compliant contacts.

The grasp is the plan's (object, mass, centre of mass, gravity, pad size, placement and
``mu``, the press depth and the forces of the tests), but the contact is not: each pad is
a Winkler bed of :mod:`softgrasp.simulate.bed` pressed into the object's mesh, and the
torsion and tangential load it resists come out of the Coulomb friction of its nodes.
The plan's ``e_n``, contact points and patches are not read by the simulation; they
enter only the predictions the results are compared with (:func:`predictions`).

Stiffness
    A Winkler stiffness is a pressure per unit press (N/m^3). The plan presses every pad
    ``press_depth`` past touching whatever the force, and its ``e_n`` is that press's; the
    gripper defines no stiffness. So each test sets each pad's ``k = F / V``, ``F`` the
    motor force of the test at its predicted limit (the grip test: the force at the
    predicted ``min_grip_force``; torsion and worst: the test's grip force) and ``V =
    sum A max(0, depth - gap)`` the bed's own load per stiffness at the planned depth: at
    that force the bed is pressed the planned depth, as the plan assumes.

Each test's ``details["bed"]`` says what the bed did, read back from MuJoCo after the
squeeze (no load): per pad the stiffness, nodes, press (deepest node), the pressure
field's ``e_n`` (``en_m``: the mean distance from the centre of pressure, weighted by each
node's force along the pad normal; the quantity the plan's Winkler ``e_n`` predicts) and
``friction_en_m`` (the same with each node's contact-normal force, which its friction
scales with: on a curved surface a node's normal is tilted, so ``torsion = F mu
friction_en`` exceeds ``F mu en`` by about ``1 / cos``).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..quality import Contact, min_effort
from .bed import BedScene, BedSettings, PadBed, bed_scene, pad_bed
from .bed_limit import bed_min_effort
from .plan_check import (
    GRIP_FACTORS,
    TESTS,
    SlipTest,
    _geometry,
    _ratio,
    predictions,
    torsion_test,
    worst_test,
)
from .rebuild import PlannedGrasp
from .scene import STANDARD_GRAVITY, SimSettings
from .slip import SlipRig, hold_test, quiet_mujoco, ramp_test

__all__ = ["bed_settings", "bed_state", "lay_beds", "run_bed_tests"]


def bed_settings(settings: BedSettings | SimSettings | None) -> BedSettings:
    """The engine's settings: a :class:`BedSettings`, or one around a :class:`SimSettings`."""
    if settings is None:
        return BedSettings()
    if isinstance(settings, BedSettings):
        return settings
    if isinstance(settings, SimSettings):
        return BedSettings(sim=settings)
    raise ValueError(f"settings: the mujoco-bed engine takes BedSettings or SimSettings, "
                     f"got {type(settings).__name__}")


def lay_beds(grasp: PlannedGrasp, settings: BedSettings | None = None) -> tuple[PadBed, ...]:
    """Each pad's bed on the grasp's object mesh (see :func:`~softgrasp.simulate.bed.pad_bed`).

    Raises
    ------
    ValueError
        When the grasp carries no surface, the surface no mesh (a point cloud pressed
        into its quadrics), or a pad's window holds no node.
    """
    surface = grasp.surface
    mesh = None if surface is None else surface.contact_mesh
    if mesh is None:
        raise ValueError(f"{grasp.source}: the mujoco-bed engine presses the pads into the "
                         "object's mesh, and this grasp has none (a point cloud without a "
                         "reconstructed mesh); use --engine mujoco")
    beds = []
    for i, pad in enumerate(grasp.scene.pads, start=1):
        try:
            beds.append(pad_bed(mesh, pad.face_center, pad.normal, pad.across, pad.width,
                                pad.height, grasp.press_depth, settings))
        except ValueError as exc:
            raise ValueError(f"{grasp.source}, candidate rank {grasp.rank}, pad {i}: "
                             f"{exc}") from None
    return tuple(beds)


def _scene(grasp: PlannedGrasp, beds: tuple, force: float, settings: BedSettings) -> BedScene:
    """The grasp's scene on its beds, each pad's stiffness pressing it the planned depth
    at ``force`` N (at least a thousandth of a newton: a zero grip is a grip test's end)."""
    depth = grasp.press_depth
    force = max(force, 1e-3)
    loads = [bed.load_per_stiffness(depth) for bed in beds]
    for i, load in enumerate(loads, start=1):
        if not load > 0:
            gaps = np.asarray(beds[i - 1].gaps, dtype=float)
            raise ValueError(f"{grasp.source}, candidate rank {grasp.rank}, pad {i}: no node of "
                             f"its bed ({len(gaps)} nodes) is pressed at the planned depth "
                             f"{depth * 1e3:.3g} mm (the nearest is {gaps.min() * 1e3:.3g} mm "
                             f"away): the pad touches the mesh only between the bed's nodes")
    stiffness = tuple(force / load for load in loads)
    return bed_scene(grasp.scene, beds, stiffness, depth, settings, force)


def bed_state(scene: BedScene, grip: float) -> dict:
    """Squeeze ``scene`` with ``grip`` N per pad (no load) and read its beds back.

    Returns per pad (lists of two): ``force_N`` (along the pad normal), ``contacts``,
    ``press_m`` (the deepest node's penetration), ``en_m`` and ``friction_en_m`` (see the
    module docstring), ``cop_m`` (the centre of pressure); ``sideways_push_N`` and
    ``friction_capacity_N`` (the nodes' normal forces at the start of the squeeze: their
    resultant across the pad normal, and mu times their sum); ``squeezed_out`` (why, when a
    sound run left a pad touching nothing: the beds pushed the object out) and
    ``instability`` (a run that was not sound), each "" otherwise; ``contacts_arrays``
    (every contact's ``pad``, ``point``, ``normal`` and ``normal_force``, for
    :func:`~softgrasp.simulate.bed_limit.bed_min_effort`).
    """
    rig = SlipRig(scene, scene.bed.sim)
    push, capacity = scene.sideways_push(scene.initial_press(grip))
    with quiet_mujoco(rig.mujoco):
        rig.reset(grip)
    c = rig.contact_arrays()
    arrays = {key: c[key] for key in ("pad", "point", "normal", "normal_force")}
    # A pad left touching nothing by a sound run: the object was pushed out.
    _, counts = rig.normal_forces()
    squeezed = bool(rig.instability) and not counts.all() and not rig.diagnose()
    out: dict = {"force_N": [], "contacts": [], "press_m": [], "en_m": [],
                 "friction_en_m": [], "instability": "" if squeezed else rig.instability,
                 "squeezed_out": rig.instability if squeezed else "",
                 "sideways_push_N": push, "friction_capacity_N": capacity, "cop_m": [],
                 "contacts_arrays": arrays}
    for k, pad in enumerate(scene.pads):
        mine = c["pad"] == k
        normal = np.asarray(pad.normal, dtype=float)
        pushed, own = c["pad_force"][mine], c["normal_force"][mine]
        total = float(pushed.sum())
        out["force_N"].append(total)
        out["contacts"].append(int(mine.sum()))
        out["press_m"].append(float(c["penetration"][mine].max()) if mine.any() else 0.0)
        if not total > 0:
            out["en_m"].append(math.nan)
            out["friction_en_m"].append(math.nan)
            out["cop_m"].append([math.nan] * 3)
            continue
        points = c["point"][mine]
        out["cop_m"].append((pushed @ points / total).tolist())
        offsets = points - pushed @ points / total
        radii = np.linalg.norm(offsets - np.outer(offsets @ normal, normal), axis=1)
        out["en_m"].append(float(pushed @ radii / total))
        out["friction_en_m"].append(float(own @ radii / total))
    return out


def _details(scene: BedScene, beds: tuple, state: dict, settings: BedSettings) -> dict:
    return {"stiffness_N_m3": list(scene.stiffness), "nodes": [len(b.gaps) for b in beds],
            "grid": [list(b.shape) for b in beds], "node_spacing_m": [b.spacing for b in beds],
            "node_area_m2": [b.cell_area for b in beds],
            "winkler_en_m": [b.eccentricity(scene.depth) for b in beds],
            "resolution": settings.resolution,
            **{k: v for k, v in state.items() if k != "contacts_arrays"}}


def _explained(test: SlipTest, grasp: PlannedGrasp, predicted: dict, grip_force: float,
               state: dict) -> dict:
    """The test's limit predicted from the bed's own squeezed field, two ways: its exact
    Coulomb limit (:func:`bed_min_effort`) and the soft cone at its ``e_n``
    (:func:`min_effort` with the plan's cone at the bed's centres of pressure and
    ``friction_en_m``), with the simulated value's ratios to each."""
    scene = grasp.scene
    c = state["contacts_arrays"]
    mu = scene.pads[0].mu
    cone = [Contact(cop, pad.normal, mu, en, "soft") for cop, pad, en in zip(
        state["cop_m"], scene.pads, state["friction_en_m"], strict=True)]
    weight = np.r_[scene.mass * STANDARD_GRAVITY * scene.gravity, 0.0, 0.0, 0.0]
    loads = {"grip": (weight, "max_normal" if predicted["grip_definition"] == "max_normal"
                      else "sum_normal"),
             "torsion": (np.r_[0.0, 0.0, 0.0, scene.closing], "sum_normal"),
             "worst": (-predicted["worst_wrench_unit"], "sum_normal")}
    wrench, objective = loads[test.test]

    def reading(value: float) -> float:  # least force -> the test's quantity
        if not (math.isfinite(value) and value > 0):
            return math.nan
        if test.test == "grip":
            return value if objective == "max_normal" else 0.5 * value
        return 2.0 * grip_force / value

    limit = reading(bed_min_effort(c["pad"], c["point"], c["normal"], c["normal_force"], mu,
                                   wrench, scene.center_of_mass, objective, state["force_N"]))
    soft = math.nan
    if all(math.isfinite(en) for en in state["friction_en_m"]):
        effort = min_effort(cone, wrench, scene.center_of_mass, objective=objective)
        soft = reading(effort.value) if effort.status == "optimal" else math.nan
    return {"predicted_by_bed_limit": limit, "ratio_to_bed_limit": _ratio(test.simulated, limit),
            "predicted_by_soft_cone_at_bed_en": soft,
            "ratio_to_soft_cone_at_bed_en": _ratio(test.simulated, soft)}


def _grip_motor(predicted: dict) -> float:
    """The motor force per pad at the predicted grip (as :func:`grip_test` sets it)."""
    half = 0.5 * abs(predicted["closing_weight"])
    if predicted["grip_definition"] != "max_normal":
        half = 0.0
    return max(predicted["grip"] - half, 0.0)


def _grip(grasp: PlannedGrasp, predicted: dict, sim: SimSettings) -> SlipTest:
    """The grip test on beds: the weight ramped up at the motor force of the predicted
    grip, read as the grip that holds exactly the weight; and the two holds.

    Ramping the grip down instead (the one-contact test) would move the pads back along
    their normals, and the rigid nodes would slide along a curved surface under friction,
    building shear that spends their cones. The soft cone is homogeneous, so a grasp that
    slips at ``g_s`` times its weight under the motor force ``m`` slips under its weight
    at ``m / g_s``: the simulated grip is the pads' forces at the onset over ``g_s``.
    """
    scene, force = grasp.scene, predicted["grip"]
    definition = predicted["grip_definition"]
    half_closing = 0.5 * abs(predicted["closing_weight"]) if definition == "max_normal" else 0.0
    motor = _grip_motor(predicted)
    ramp = ramp_test(scene, motor, lambda rig, value: rig.set_gravity(value), 0.0,
                     sim.ramp_overshoot, gravity=False, settings=sim)
    measure = np.max if definition == "max_normal" else np.mean
    simulated = (float(measure(ramp.normal_forces)) / ramp.load
                 if ramp.slipped and ramp.load > 0 else math.nan)
    holds = {f: hold_test(scene, max(f * force - half_closing, 0.0), settings=sim)
             for f in GRIP_FACTORS}
    runs = {"ramp": ramp.instability, **{f"hold at {f}x": h.instability
                                         for f, h in holds.items()}}
    unstable = [f"{name}: {why}" for name, why in runs.items() if why]
    weight = np.r_[scene.mass * STANDARD_GRAVITY * scene.gravity, 0, 0, 0]
    return SlipTest("grip", force, simulated, _ratio(simulated, force), "N",
                    motor / ramp.load if ramp.slipped and ramp.load > 0 else math.nan,
                    tuple(ramp.normal_forces),
                    held_at_1_1=None if holds[1.1].instability else holds[1.1].held,
                    slipped_at_0_9=None if holds[0.9].instability else not holds[0.9].held,
                    instability="; ".join(unstable),
                    details={"closing_weight_N": predicted["closing_weight"],
                             "min_grip_force_is": definition,
                             "protocol": "weight ramped from 0 to "
                                         f"{sim.ramp_overshoot:g}x at a constant grip",
                             "slip_weight_fraction": ramp.load if ramp.slipped else None,
                             "hold_max_speed_m_s": {str(f): h.max_speed
                                                    for f, h in holds.items()},
                             **_geometry(ramp, grasp, weight, definition, None)})


def _squeezed_out(name: str, predicted: dict, grip_force: float, state: dict) -> SlipTest:
    """A test whose object the beds pushed out during the squeeze: it slipped at no load.

    A pad whose edge presses a slope steeper than ``atan(mu)`` pushes the object sideways
    harder than friction holds (a real pad does too; the plan's Winkler pad pushes along
    its own normal only)."""
    target = {"grip": predicted["grip"], "torsion": predicted["torsion"],
              "worst": predicted["worst"]}[name]
    unit = {"grip": "N", "torsion": "N*m", "worst": "N"}[name]
    return SlipTest(name, target, 0.0, 0.0, unit, grip_force, tuple(state["force_N"]),
                    held_at_1_1=False if name == "grip" else None,
                    slipped_at_0_9=True if name == "grip" else None,
                    details={"squeezed_out": state["squeezed_out"],
                             "sideways_push_N": state["sideways_push_N"],
                             "friction_capacity_N": state["friction_capacity_N"]})


def _torsion(grasp: PlannedGrasp, predicted: dict, grip_force: float, state: dict,
             sim: SimSettings) -> SlipTest:
    """The torsion test, its ramp scaled by the bed's own limit ``F mu sum(friction_en)``
    (not the plan's ``e_n``), compared with the plan's prediction."""
    mu = grasp.scene.pads[0].mu
    own = grip_force * mu * float(np.nansum(state["friction_en_m"]))
    ramp_to = own if own > 0 else predicted["torsion"]
    test = torsion_test(grasp, {**predicted, "torsion": ramp_to}, grip_force, sim)
    planned = predicted["torsion"]
    details = {**test.details, "en_m": [float(c.en) for c in grasp.contacts],
               "predicted_by_bed_friction_en": own,
               "ratio_to_bed_friction_en": _ratio(test.simulated, own)}
    return replace(test, predicted=planned, ratio=_ratio(test.simulated, planned),
                   details=details)


def run_bed_tests(grasp: PlannedGrasp, tests: tuple[str, ...], grip_force: float | None,
                  settings: BedSettings | SimSettings | None = None) -> list[SlipTest]:
    """Run the named slip tests (``"grip"``, ``"torsion"``, ``"worst"``) with bed pads.

    Parameters
    ----------
    grasp : PlannedGrasp
        With its ``surface`` (the mesh the beds press into) and ``press_depth``.
    tests : tuple of str
    grip_force : float or None
        Motor force per pad for torsion and worst, N (None: twice ``min_grip_force``).
    settings : BedSettings or SimSettings, optional

    Returns
    -------
    list of SlipTest
        As the one-contact engine's (:func:`~softgrasp.simulate.plan_check.run_tests`),
        each ``details`` with ``bed`` (see the module docstring).
    """
    s = bed_settings(settings)
    if grip_force is None:
        grip_force = 2.0 * grasp.min_grip_force
    elif not (isinstance(grip_force, (int, float)) and math.isfinite(grip_force)
              and grip_force > 0):
        raise ValueError(f"grip_force: must be a positive number of newtons, got "
                         f"{grip_force!r}")
    grip_force = float(grip_force)
    beds = lay_beds(grasp, s)
    grasp = replace(grasp, pieces_used=("mesh", "mesh"), fallbacks=())
    predicted = predictions(grasp, grip_force)
    out = []
    for name in tests:
        force = _grip_motor(predicted) if name == "grip" else grip_force
        scene = _scene(grasp, beds, force, s)
        state = bed_state(scene, max(force, 1e-3))
        on_bed = replace(grasp, scene=scene)
        if name not in TESTS:
            raise ValueError(f"test: must be one of {TESTS}, got {name!r}")
        if state["squeezed_out"]:
            test = _squeezed_out(name, predicted, force, state)
        elif name == "grip":
            test = _grip(on_bed, predicted, s.sim)
        elif name == "torsion":
            test = _torsion(on_bed, predicted, grip_force, state, s.sim)
        else:
            test = worst_test(on_bed, predicted, grip_force, s.sim)
        test.details["bed"] = _details(scene, beds, state, s)
        if not state["squeezed_out"]:
            test.details.update(_explained(test, on_bed, predicted, grip_force, state))
        out.append(test)
    return out
