"""min_effort "grip" on (nearly) opposed pads: the parallel gripper's squeeze per jaw.

Regression for a planner grasp that came back "infeasible" from both backends: the jaw axis
was tilted 1.8e-6 rad from horizontal, and requiring ``p_1 = p_2`` left the 1.7e-6 N share
of the weight along the axis unbalanced (see ``softgrasp.quality.effort``).

The reference values come from equilibrium and a one-dimensional convex minimization, not
from a conic solver. Two exactly opposed pads on one normal line (``n`` = pad 1's normal,
``s`` = half their distance along it, ``m`` their midpoint, load force ``f`` and moment
``M`` about ``m``) leave almost nothing free: along ``n``, ``p_1 - p_2 = -f . n``; the
tangential forces are fixed, ``t_1 + t_2 = -(f - (f.n) n)`` and ``t_2 - t_1 = n x M / s``;
the torsions satisfy ``tau_2 = tau_1 + M . n``. Only the torsion split and the common part
of the normal forces remain, so ``grip = min over tau_1 of p_2 + (p_1 - p_2)/2`` with
``p_2 = max(f_2(tau_2), f_1(tau_1) - (p_1 - p_2), 0)`` and
``f_i(tau) = sqrt(|t_i|² + tau²/en_i²)/mu_i``: convex in ``tau_1``. With no axial load and
no moment across the axis the split is even and this is the closed form
``sqrt((|F_t|/2)² + (T/(2 en))²)/mu``. Since ``p_1 - p_2`` is fixed, ``max_normal`` is
exactly ``grip + |f . n|/2`` and ``sum_normal`` is ``2 grip``.
"""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from softgrasp.quality import Contact, min_effort, wrench_maps
from tests.test_quality_effort import check_admissible

G = 9.81
BACKENDS = ["clarabel", "cvxpy"]

# The planner's pads: opposed normals along -y, tilted 1.8e-6 rad out of the horizontal.
PLANNER_NORMAL = np.array([6.81443928e-07, -1.0, -1.76968665e-06])
PLANNER_NORMAL /= np.linalg.norm(PLANNER_NORMAL)
PLANNER_WRENCH = np.array([0, 0, -0.98, 0, 0, 0])
PLANNER_CENTER = np.array([0.0039, 0, 0.03356])


def planner_pads(second_normal=None):
    second = -PLANNER_NORMAL if second_normal is None else second_normal
    return [Contact([1.3e-8, 0.0314, 0.028], PLANNER_NORMAL, 0.5, 0.00615),
            Contact([7.4e-8, -0.0314, 0.028], second, 0.5, 0.00615)]


def rotated(vector, axis, angle):
    """Rodrigues rotation of ``vector`` about ``axis`` by ``angle`` (rad)."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return (vector * np.cos(angle) + np.cross(axis, vector) * np.sin(angle)
            + axis * (axis @ vector) * (1 - np.cos(angle)))


def opposed_reference(contacts, wrench, center):
    """Grip of two exactly opposed pads on one normal line (module docstring)."""
    first, second = contacts
    normal = first.normal
    force, torque = np.asarray(wrench[:3], float), np.asarray(wrench[3:], float)
    midpoint = (first.position + second.position) / 2
    moment = torque + np.cross(np.asarray(center) - midpoint, force)
    half = (second.position - first.position) @ normal / 2
    in_plane = force - (force @ normal) * normal
    difference = np.cross(normal, moment - (moment @ normal) * normal) / half
    tangential = (-in_plane - difference) / 2, (-in_plane + difference) / 2
    split = -(force @ normal)  # p_1 - p_2

    def needed(contact, t, tau):
        return np.sqrt(t @ t + (tau / contact.en) ** 2) / contact.mu

    def mean(tau_1):
        tau_2 = tau_1 + moment @ normal
        lighter = max(needed(second, tangential[1], tau_2),
                      needed(first, tangential[0], tau_1) - split, -split, 0.0)
        return lighter + split / 2

    reach = 2 * abs(moment @ normal) + first.en * first.mu * (abs(split) + 1) + 1e-3
    best = minimize_scalar(mean, bounds=(-reach, reach), method="bounded",
                           options={"xatol": 1e-12})
    return best.fun


def efforts(contacts, wrench, center, backend):
    return {objective: min_effort(contacts, wrench, center, objective, backend)
            for objective in ("grip", "max_normal", "sum_normal")}


@pytest.mark.parametrize("backend", BACKENDS)
def test_planner_pads_tilted_a_micro_radian(backend):
    contacts = planner_pads()
    results = efforts(contacts, PLANNER_WRENCH, PLANNER_CENTER, backend)
    assert {r.status for r in results.values()} == {"optimal"}
    grip = results["grip"]
    axial = PLANNER_WRENCH[:3] @ PLANNER_NORMAL
    assert grip.value == pytest.approx(opposed_reference(contacts, PLANNER_WRENCH,
                                                         PLANNER_CENTER), rel=1e-6)
    # The even-split closed form (a 1.7e-6 N axial load changes it only to second order).
    midpoint = (contacts[0].position + contacts[1].position) / 2
    twist = PLANNER_NORMAL @ np.cross(PLANNER_CENTER - midpoint, PLANNER_WRENCH[:3])
    assert twist == pytest.approx(-0.0039 * 0.98, rel=1e-4)  # the weight 3.9 mm off the axis
    assert grip.value == pytest.approx(np.hypot(0.98 / 2, twist / (2 * 0.00615)) / 0.5,
                                       rel=1e-6)
    assert results["max_normal"].value == pytest.approx(grip.value + abs(axial) / 2, abs=1e-8)
    assert results["sum_normal"].value == pytest.approx(2 * grip.value, rel=1e-9)
    # Equal normal forces cannot balance this load (least squares over every other force),
    # so the returned forces must differ by exactly the axial load.
    maps = wrench_maps(contacts, PLANNER_CENTER)
    equal = np.column_stack([maps[0][:, 0] + maps[1][:, 0], maps[0][:, 1:], maps[1][:, 1:]])
    best, *_ = np.linalg.lstsq(equal, -PLANNER_WRENCH, rcond=None)
    assert np.linalg.norm(equal @ best + PLANNER_WRENCH) > 0.9 * abs(axial)
    assert grip.forces[0, 0] - grip.forces[1, 0] == pytest.approx(-axial, abs=1e-8)
    check_admissible(contacts, grip, PLANNER_WRENCH, PLANNER_CENTER)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("tilt", [0.0, 1e-9, 1e-6, 1e-3, 0.1, 0.5])
@pytest.mark.parametrize("twist", [0.0, 0.02])
def test_exactly_opposed_pads_on_a_tilted_axis(backend, tilt, twist):
    """Weight ``mg`` and a twist about a jaw axis tilted ``tilt`` rad from horizontal."""
    mass, mu, en = 0.3, 0.6, 0.008
    axis = np.array([np.cos(tilt), 0.0, np.sin(tilt)])
    contacts = [Contact(-0.03 * axis, axis, mu, en), Contact(0.03 * axis, -axis, mu, en)]
    wrench = np.r_[0, 0, -mass * G, twist * axis]
    results = efforts(contacts, wrench, [0, 0, 0], backend)
    assert {r.status for r in results.values()} == {"optimal"}
    grip = results["grip"]
    axial = mass * G * np.sin(tilt)
    assert grip.value == pytest.approx(opposed_reference(contacts, wrench, [0, 0, 0]),
                                       rel=1e-6)
    if twist == 0.0:  # both pads carry mg cos/2 tangentially; the lower one also the axial load
        assert grip.value == pytest.approx(mass * G * np.cos(tilt) / (2 * mu) + axial / 2,
                                           rel=1e-6)
    if tilt <= 1e-6:  # the closed form
        assert grip.value == pytest.approx(np.hypot(mass * G / 2, twist / (2 * en)) / mu,
                                           rel=1e-6)
    assert results["max_normal"].value == pytest.approx(grip.value + axial / 2, rel=1e-6)
    assert results["sum_normal"].value == pytest.approx(2 * grip.value, rel=1e-6)
    assert grip.forces[0, 0] - grip.forces[1, 0] == pytest.approx(axial, abs=1e-7)
    check_admissible(contacts, grip, wrench)


@pytest.mark.parametrize("backend", BACKENDS)
def test_random_opposed_pads_match_the_reference(backend):
    """Own mu and en per pad, loads with axial, across-axis and twisting parts."""
    rng = np.random.default_rng(17)
    compared = 0
    for _ in range(10):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        first = rng.normal(size=3) * 0.01
        second = first + rng.uniform(0.02, 0.08) * normal
        contacts = [Contact(first, normal, rng.uniform(0.4, 1.0), rng.uniform(0.003, 0.02)),
                    Contact(second, -normal, rng.uniform(0.4, 1.0), rng.uniform(0.003, 0.02))]
        wrench = np.r_[rng.normal(size=3), 0.005 * rng.normal(size=3)]
        center = (first + second) / 2 + 0.005 * rng.normal(size=3)
        result = min_effort(contacts, wrench, center, "grip", backend)
        assert result.status == "optimal"
        assert result.value == pytest.approx(opposed_reference(contacts, wrench, center),
                                             rel=1e-6)
        check_admissible(contacts, result, wrench, center)
        compared += 1
    assert compared == 10


@pytest.mark.parametrize("rotation_axis", [[1, 0, 0], [0, 0, 1], [1, 1, 1]])
def test_nearly_opposed_pads_change_grip_continuously(rotation_axis):
    reference = min_effort(planner_pads(), PLANNER_WRENCH, PLANNER_CENTER, "grip").value
    for offset in (1e-6, 1e-5, 1e-4, 1e-3):
        contacts = planner_pads(rotated(-PLANNER_NORMAL, rotation_axis, offset))
        fast, slow = (min_effort(contacts, PLANNER_WRENCH, PLANNER_CENTER, "grip", backend)
                      for backend in BACKENDS)
        assert fast.status == slow.status == "optimal"
        assert fast.value == pytest.approx(slow.value, rel=1e-6)
        # First order in the offset: a tilted pad's normal force takes a share of the weight.
        assert abs(fast.value / reference - 1) <= 2 * offset
        assert fast.value <= min_effort(contacts, PLANNER_WRENCH, PLANNER_CENTER).value + 1e-12
        check_admissible(contacts, fast, PLANNER_WRENCH, PLANNER_CENTER)


@pytest.mark.parametrize("backend", BACKENDS)
def test_grip_equals_max_normal_for_opposed_pads_without_axial_load(backend):
    """Random opposed pads (own mu, en, offset sideways), random loads, axial part removed."""
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(12):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        first = rng.normal(size=3) * 0.01
        second = first + rng.uniform(0.02, 0.08) * normal + 0.003 * rng.normal(size=3)
        contacts = [Contact(first, normal, rng.uniform(0.4, 1.0), rng.uniform(0.003, 0.02)),
                    Contact(second, -normal, rng.uniform(0.4, 1.0), rng.uniform(0.003, 0.02))]
        wrench = np.r_[rng.normal(size=3), 0.005 * rng.normal(size=3)]
        center = (first + second) / 2 + 0.005 * rng.normal(size=3)
        axial = wrench[:3] @ normal
        symmetric = wrench - np.r_[axial * normal, 0, 0, 0]
        loaded = efforts(contacts, wrench, center, backend)
        unloaded = efforts(contacts, symmetric, center, backend)
        if unloaded["grip"].status != "optimal":
            continue
        assert unloaded["grip"].value == pytest.approx(unloaded["max_normal"].value, rel=1e-6)
        np.testing.assert_allclose(unloaded["grip"].forces[:, 0], unloaded["grip"].value,
                                   rtol=1e-6)
        assert {r.status for r in loaded.values()} == {"optimal"}
        assert loaded["max_normal"].value == pytest.approx(
            loaded["grip"].value + abs(axial) / 2, rel=1e-6)
        assert loaded["sum_normal"].value == pytest.approx(2 * loaded["grip"].value, rel=1e-6)
        compared += 1
    assert compared >= 8


def test_near_opposed_random_grasps_agree_across_backends():
    """Every objective on soft and hard pads whose normals are 0..1e-2 rad from opposed."""
    rng = np.random.default_rng(5)
    statuses = {"optimal": 0, "infeasible": 0}
    for trial in range(18):
        model = ("soft", "hard", "hard")[trial % 3]
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        offset = (0.0, 1e-9, 1e-6, 1e-4, 1e-3, 1e-2)[trial % 6]
        half = rng.uniform(0.01, 0.06)
        mu, en = rng.uniform(0.3, 1.0), rng.uniform(0.001, 0.02)
        contacts = [Contact(-half * axis, axis, mu, en, model),
                    Contact(half * axis, rotated(-axis, rng.normal(size=3), offset), mu, en,
                            model)]
        torque = 0.01 * rng.normal(size=3)
        if trial % 4 != 3:  # hard pads on the axis cannot resist a twist about it
            torque -= (torque @ axis) * axis
        wrench = np.r_[rng.normal(size=3), torque]
        values = {}
        for objective in ("max_normal", "sum_normal", "grip"):
            fast, slow = (min_effort(contacts, wrench, [0, 0, 0], objective, backend)
                          for backend in BACKENDS)
            assert fast.status == slow.status, (trial, objective)
            statuses[fast.status] += 1
            if fast.status == "optimal":
                assert fast.value == pytest.approx(slow.value, rel=1e-6)
                check_admissible(contacts, fast, wrench)
                check_admissible(contacts, slow, wrench)
                values[objective] = fast.value
        if values:
            assert values["grip"] == pytest.approx(values["sum_normal"] / 2, rel=1e-7)
            assert values["grip"] <= values["max_normal"] * (1 + 1e-7)
    assert statuses["optimal"] >= 30 and statuses["infeasible"] >= 3
