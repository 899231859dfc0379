"""min_effort: analytic grip forces, infeasibility, backend agreement, bad input."""

import numpy as np
import pytest

from softgrasp.quality import Contact, min_effort

G = 9.81


def squeeze(mu, en, model="soft", half_width=0.03):
    """Two pads squeezing along x, centre of mass at the origin."""
    return [
        Contact([-half_width, 0, 0], [1, 0, 0], mu, en, model),
        Contact([half_width, 0, 0], [-1, 0, 0], mu, en, model),
    ]


def random_grasp(rng, k, model="soft"):
    """Contacts on a 4 cm sphere, the first two roughly opposite, normals tilted inwards."""
    contacts = []
    axis = rng.normal(size=3)
    for index in range(k):
        direction = (axis if index % 2 else -axis) + 0.6 * rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        normal = -direction + 0.4 * rng.normal(size=3)
        contacts.append(Contact(0.04 * direction, normal, rng.uniform(0.3, 1.0),
                                rng.uniform(0.002, 0.02), model))
    return contacts


def check_admissible(contacts, result, wrench, center=(0.0, 0.0, 0.0)):
    """Independent check: equilibrium and cone membership of the returned forces."""
    total = np.zeros(6)
    for contact, (p, t1, t2, tau), frame in zip(contacts, result.forces, result.frames,
                                                strict=True):
        np.testing.assert_allclose(frame, [contact.t1, contact.t2, contact.normal])
        force = p * contact.normal + t1 * contact.t1 + t2 * contact.t2
        total[:3] += force
        total[3:] += np.cross(contact.position - np.asarray(center), force) + tau * contact.normal
        slack = 1e-6 * max(1.0, p)
        if contact.cone_dimension == 4:
            assert np.sqrt(t1**2 + t2**2 + (tau / contact.en) ** 2) <= contact.mu * p + slack
        elif contact.cone_dimension == 3:
            assert np.hypot(t1, t2) <= contact.mu * p + slack and abs(tau) <= slack
    np.testing.assert_allclose(total, -np.asarray(wrench), atol=1e-6)


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
@pytest.mark.parametrize(
    ("mass", "torque", "mu", "en"),
    [(0.2, 0.0, 0.5, 0.01), (0.2, 0.03, 0.5, 0.01), (1.0, 0.1, 0.8, 0.004), (0.05, 0.2, 0.3, 0.02)],
)
def test_grip_force_closed_form(backend, mass, torque, mu, en):
    contacts = squeeze(mu, en)
    wrench = [0, 0, -mass * G, torque, 0, 0]
    result = min_effort(contacts, wrench, [0, 0, 0], objective="grip", backend=backend)
    expected = np.sqrt((mass * G / 2) ** 2 + (torque / (2 * en)) ** 2) / mu
    assert result.status == "optimal"
    assert result.value == pytest.approx(expected, rel=1e-6)
    np.testing.assert_allclose(result.forces[:, 0], expected, rtol=1e-6)
    check_admissible(contacts, result, wrench)


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
def test_hard_contacts_cannot_resist_torque_about_the_grasp_axis(backend):
    contacts = squeeze(0.5, 0.01, model="hard")
    twisted = min_effort(contacts, [0, 0, -2.0, 0.01, 0, 0], [0, 0, 0], "grip", backend)
    assert twisted.status == "infeasible" and np.isnan(twisted.value)
    assert np.all(np.isnan(twisted.forces))
    plain = min_effort(contacts, [0, 0, -2.0, 0, 0, 0], [0, 0, 0], "grip", backend)
    assert plain.status == "optimal" and plain.value == pytest.approx(2.0 / 2 / 0.5, rel=1e-6)


@pytest.mark.parametrize("backend", ["clarabel", "cvxpy"])
def test_frictionless_pads_cannot_hold_weight(backend):
    contacts = squeeze(0.5, 0.01, model="frictionless")
    assert min_effort(contacts, [0, 0, -1.0, 0, 0, 0], [0, 0, 0], "sum_normal",
                      backend).status == "infeasible"
    zero_friction = squeeze(0.0, 0.01)
    assert min_effort(zero_friction, [0, 0, -1.0, 0, 0, 0], [0, 0, 0],
                      backend=backend).status == "infeasible"


def test_backends_agree_on_random_grasps():
    rng = np.random.default_rng(7)
    compared = 0
    for trial in range(8):
        contacts = random_grasp(rng, 2 + trial % 3, model=("soft", "hard")[trial % 2])
        wrench = np.concatenate([0.3 * rng.normal(size=3), 0.003 * rng.normal(size=3)])
        for objective in ("max_normal", "sum_normal", "grip"):
            fast = min_effort(contacts, wrench, [0, 0, 0], objective, "clarabel")
            slow = min_effort(contacts, wrench, [0, 0, 0], objective, "cvxpy")
            assert fast.status == slow.status
            if fast.status == "optimal":
                assert fast.value == pytest.approx(slow.value, rel=1e-6, abs=1e-9)
                check_admissible(contacts, fast, wrench)
                compared += 1
    assert compared >= 9


def test_objectives_are_ordered():
    contacts = [Contact([-0.03, 0.0, 0.01], [1, 0, 0], 0.6, 0.01),
                Contact([0.03, 0.0, 0.01], [-1, 0, 0], 0.4, 0.005)]
    wrench = [0.3, -0.2, -1.5, 0.01, 0.0, 0.005]  # 0.3 N along the jaw axis: unequal pads
    values = {o: min_effort(contacts, wrench, [0, 0, 0], o).value for o in
              ("max_normal", "sum_normal", "grip")}
    assert values["max_normal"] <= values["sum_normal"] + 1e-9
    assert values["sum_normal"] <= 2 * values["max_normal"] + 1e-9
    # grip is the mean normal force; equilibrium along x fixes p_1 - p_2 = -0.3 N.
    assert values["grip"] == pytest.approx(values["sum_normal"] / 2, rel=1e-7)
    assert values["max_normal"] == pytest.approx(values["grip"] + 0.3 / 2, rel=1e-6)


def test_grip_is_the_mean_normal_force_for_any_number_of_jaws():
    rng = np.random.default_rng(3)
    optimal = {2: 0, 3: 0, 4: 0}
    for trial in range(30):
        k = 2 + trial % 3
        contacts = random_grasp(rng, k)
        wrench = np.concatenate([0.3 * rng.normal(size=3), 0.003 * rng.normal(size=3)])
        grip = min_effort(contacts, wrench, [0, 0, 0], "grip")
        total = min_effort(contacts, wrench, [0, 0, 0], "sum_normal")
        assert grip.status == total.status
        if grip.status == "optimal":
            assert grip.value == pytest.approx(total.value / k, rel=1e-7)
            assert grip.value == pytest.approx(grip.forces[:, 0].mean(), rel=1e-7)
            optimal[k] += 1
    assert min(optimal.values()) >= 2


def test_torque_reference_point_matters():
    contacts = squeeze(0.5, 0.01)
    about_origin = min_effort(contacts, [0, 0, -1.0, 0, 0, 0], [0, 0, 0], "grip")
    # The same weight acting 2 cm off the grasp axis adds a moment about x.
    offset = min_effort(contacts, [0, 0, -1.0, 0, 0, 0], [0, -0.02, 0], "grip")
    torque = 1.0 * 0.02
    expected = np.sqrt(0.5**2 + (torque / (2 * 0.01)) ** 2) / 0.5
    assert about_origin.value == pytest.approx(1.0, rel=1e-6)
    assert offset.value == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"normal": [0, 0, 0]}, "normal"),
        ({"normal": [np.nan, 0, 1]}, "normal"),
        ({"normal": [1, 0]}, "normal"),
        ({"position": [0, np.inf, 0]}, "position"),
        ({"mu": -0.1}, "mu"),
        ({"en": -0.001}, "en"),
        ({"en": np.nan}, "en"),
        ({"model": "sticky"}, "model"),
    ],
)
def test_bad_contact_names_the_argument(kwargs, name):
    arguments = {"position": [0, 0, 0], "normal": [0, 0, 1], "mu": 0.5, "en": 0.01}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=name):
        Contact(**arguments)


def test_bad_calls_name_the_argument():
    contacts = squeeze(0.5, 0.01)
    with pytest.raises(ValueError, match="contacts"):
        min_effort([], [0] * 6, [0, 0, 0])
    with pytest.raises(ValueError, match="contacts"):
        min_effort([contacts[0], "pad"], [0] * 6, [0, 0, 0])
    with pytest.raises(ValueError, match="wrench"):
        min_effort(contacts, [0, 0, -1], [0, 0, 0])
    with pytest.raises(ValueError, match="center"):
        min_effort(contacts, [0] * 6, [0, 0])
    with pytest.raises(ValueError, match="objective"):
        min_effort(contacts, [0] * 6, [0, 0, 0], objective="min_normal")
    with pytest.raises(ValueError, match="backend"):
        min_effort(contacts, [0] * 6, [0, 0, 0], backend="mosek")


def test_contact_frame_is_right_handed_and_normalized():
    contact = Contact([0, 0, 0], [0, 3, 4], 0.5, 0.01)
    np.testing.assert_allclose(contact.normal, [0, 0.6, 0.8])
    np.testing.assert_allclose(np.cross(contact.t1, contact.t2), contact.normal, atol=1e-15)
    assert abs(contact.t1 @ contact.normal) < 1e-15
    assert Contact([0, 0, 0], [0, 0, 1], 0.5, 0.0).cone_dimension == 3
