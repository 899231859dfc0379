"""point_contact_epsilon: hard point contacts' Ferrari-Canny epsilon in their wrenches' span.

The references are independent of the module's SVD and rank logic: the two-finger span is
the complement of the one wrench no pair of point forces makes (a pure torque about the
line through the contacts), written in closed form here; full 6-D spans are checked against
:func:`softgrasp.quality.ferrari_canny` on grasps where its world-axis tangent frame gives
the same cone edges, and against a 6-D qhull of edge wrenches built here from the
documented rule.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from softgrasp.quality import Contact, ferrari_canny, point_contact_epsilon
from softgrasp.quality.point_pair import POINT_STATUSES, PointEpsilon

SCALE = 0.05  # torque_scale, m
MU = 0.5
PINCH = np.array([[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0]])  # finger 1 at +x, finger 2 at -x
INWARD = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
CENTER = np.array([0.003, 0.002, 0.001])


def tilted(angle: float, azimuth: float = 0.0) -> np.ndarray:
    """Finger 2's inward normal turned by ``angle`` off the +x line, about x by ``azimuth``."""
    return np.array([np.cos(angle), np.sin(angle) * np.cos(azimuth),
                     np.sin(angle) * np.sin(azimuth)])


def reference_wrenches(points, normals, mu, center, edges):
    """Edge wrenches (n * edges, 6) built from the module docstring's rule, for grasps where
    one of its first two tangent references (toward the other contacts' centroid, else
    toward the centre) applies at every contact."""
    points, normals = np.asarray(points, float), np.asarray(normals, float)
    normals = normals / np.linalg.norm(normals, axis=1)[:, None]
    out = []
    for i, (p, n) in enumerate(zip(points, normals, strict=True)):
        for toward in (np.delete(points, i, axis=0).mean(axis=0), center):
            t1 = (toward - p) - ((toward - p) @ n) * n
            if np.linalg.norm(t1) > 1e-6:
                break
        else:
            raise AssertionError("no reference of the first two applies")
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        for j in range(edges):
            theta = 2 * np.pi * j / edges
            f = n + mu * (np.cos(theta) * t1 + np.sin(theta) * t2)
            out.append(np.r_[f, np.cross(p - center, f) / SCALE])
    return np.array(out)


def hull_epsilon(points: np.ndarray) -> float:
    """Smallest facet offset of the hull of the origin and ``points`` (full-dimensional)."""
    hull = ConvexHull(np.vstack([np.zeros((1, points.shape[1])), points]))
    return max(0.0, float(np.min(-hull.equations[:, -1])))


def two_finger_reference(points, normals, mu, center, edges) -> float:
    """The 5-D epsilon of two contacts: coordinates in the orthogonal complement of the
    wrench ``z = (-(u x r1) / L, u)`` (``u`` along the contacts' line), which is orthogonal
    to every wrench of a force at either contact."""
    wrenches = reference_wrenches(points, normals, mu, center, edges)
    u = (points[0] - points[1]) / np.linalg.norm(points[0] - points[1])
    z = np.r_[-np.cross(u, points[0] - center) / SCALE, u]
    assert np.abs(wrenches @ z).max() < 1e-12 * np.linalg.norm(z)
    basis = np.linalg.svd(z[None, :])[2][1:]  # the 5 rows orthogonal to z
    return hull_epsilon(wrenches @ basis.T)


def ring(angles_deg, heights, radius=0.03):
    """Contacts on a vertical cylinder pushing toward its axis (normals in the xy-plane)."""
    a = np.radians(angles_deg)
    points = np.stack([radius * np.cos(a), radius * np.sin(a), np.asarray(heights, float)], 1)
    return points, -np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], 1)


# -- two fingers -------------------------------------------------------------------------


def test_an_antipodal_pinch_with_friction_spans_five_dimensions():
    result = point_contact_epsilon(PINCH, INWARD, MU, CENTER, SCALE)
    assert isinstance(result, PointEpsilon) and result.status in POINT_STATUSES
    assert result.status == "optimal" and result.dimension == 5
    assert result.value > 0 and result.shrink == 0.0 and result.facets > 0


@pytest.mark.parametrize("edges", [3, 4, 8, 13])
@pytest.mark.parametrize("angle_fraction", [0.0, 0.5, 0.85])
def test_two_fingers_agree_with_the_closed_form_complement(edges, angle_fraction):
    normals = np.array([INWARD[0], tilted(angle_fraction * np.arctan(MU), 0.7)])
    result = point_contact_epsilon(PINCH, normals, MU, CENTER, SCALE, edges)
    expected = two_finger_reference(PINCH, normals, MU, CENTER, edges)
    assert result.dimension == 5
    assert result.value == pytest.approx(expected, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("azimuth", np.linspace(0.0, 2 * np.pi, 5, endpoint=False))
def test_a_normal_tilted_beyond_the_friction_angle_is_not_force_closure(azimuth):
    limit = np.arctan(MU)
    inside = point_contact_epsilon(PINCH, [INWARD[0], tilted(0.9 * np.cos(np.pi / 8) * limit,
                                                             azimuth)], MU, CENTER, SCALE)
    assert inside.status == "optimal" and inside.value > 0
    for factor in (1.001, 1.2, 2.0):
        result = point_contact_epsilon(PINCH, [INWARD[0], tilted(factor * limit, azimuth)],
                                       MU, CENTER, SCALE)
        assert result.status == "not_force_closure" and result.value == 0.0
        assert result.dimension == 5


def test_epsilon_grows_with_friction():
    values = [point_contact_epsilon(PINCH, INWARD, mu, CENTER, SCALE).value
              for mu in (0.05, 0.1, 0.3, 0.5, 1.0, 2.0)]
    assert all(v > 0 for v in values)
    assert all(b > a for a, b in zip(values, values[1:], strict=False))


@pytest.mark.parametrize("seed", range(4))
def test_the_value_is_invariant_under_a_rigid_motion(seed):
    rng = np.random.default_rng(seed)
    rotation = Rotation.random(random_state=seed).as_matrix()
    offset = rng.uniform(-2.0, 2.0, 3)
    points = np.vstack([PINCH, rng.normal(scale=0.02, size=(seed % 3, 3))])
    normals = np.vstack([[INWARD[0], tilted(0.3, seed)],
                         rng.normal(size=(seed % 3, 3))])
    center = rng.normal(scale=0.01, size=3)
    before = point_contact_epsilon(points, normals, MU, center, SCALE)
    after = point_contact_epsilon(points @ rotation.T + offset, normals @ rotation.T, MU,
                                  center @ rotation.T + offset, SCALE)
    assert after.dimension == before.dimension and after.status == before.status
    assert after.value == pytest.approx(before.value, rel=1e-9, abs=1e-15)


def test_an_exact_pinch_through_the_centre_is_invariant_too():
    """Contacts, normals and centre on one line: every tangent reference is degenerate."""
    center = np.array([0.005, 0.0, 0.0])
    before = point_contact_epsilon(PINCH, INWARD, MU, center, SCALE)
    assert before.status == "optimal" and before.dimension == 5
    for seed in range(3):
        rotation = Rotation.random(random_state=seed).as_matrix()
        after = point_contact_epsilon(PINCH @ rotation.T + 1.0, INWARD @ rotation.T, MU,
                                      center @ rotation.T + 1.0, SCALE)
        assert after.value == pytest.approx(before.value, rel=1e-9)


def test_the_normals_length_does_not_matter():
    a = point_contact_epsilon(PINCH, INWARD, MU, CENTER, SCALE)
    b = point_contact_epsilon(PINCH, INWARD * np.array([[3.0], [0.2]]), MU, CENTER, SCALE)
    assert b.value == pytest.approx(a.value, rel=1e-12)


# -- other spans -------------------------------------------------------------------------


def test_a_frictionless_antipodal_pinch_is_one_dimensional():
    result = point_contact_epsilon(PINCH, INWARD, 0.0, CENTER, SCALE)
    # Unit normal force each way along the line, with the torque it makes about the centre.
    torque = np.cross(PINCH[0] - CENTER, INWARD[0]) / SCALE
    assert result.dimension == 1 and result.status == "optimal" and result.facets == 2
    assert result.value == pytest.approx(np.sqrt(1.0 + torque @ torque), rel=1e-12)
    one_sided = point_contact_epsilon(PINCH, [INWARD[0], -INWARD[1]], 0.0, CENTER, SCALE)
    assert one_sided.dimension == 1 and one_sided.status == "not_force_closure"
    assert one_sided.value == 0.0
    skewed = point_contact_epsilon(PINCH, [INWARD[0], tilted(0.2)], 0.0, CENTER, SCALE)
    assert skewed.dimension == 2 and skewed.status == "not_force_closure"


def test_one_contact_is_never_force_closure():
    result = point_contact_epsilon(PINCH[:1], INWARD[:1], MU, CENTER, SCALE)
    assert result.dimension == 3 and result.status == "not_force_closure"
    assert result.value == 0.0


@pytest.mark.parametrize(("mu", "angles", "heights"), [
    (0.4, (10, 130, 250), (0.002, 0.001, -0.003)),
    (0.8, (10, 130, 250), (0.01, 0.004, -0.012)),
    (0.4, (10, 100, 190, 280), (0.01, 0.004, -0.012, 0.003)),
])
@pytest.mark.parametrize("edges", [4, 8, 12])
def test_full_spans_agree_with_ferrari_canny_on_the_same_edges(mu, angles, heights, edges):
    """Normals in the xy-plane with no zero component: ferrari_canny's t1 is the z axis, and
    point_pair's (toward the other contacts, tangentially) is +-z, the same edges for an
    even count."""
    points, normals = ring(angles, heights)
    center = np.array([0.001, -0.002, 0.0005])
    ours = point_contact_epsilon(points, normals, mu, center, SCALE, edges)
    theirs = ferrari_canny([Contact(p, n, mu, 0.0, "hard") for p, n in zip(points, normals,
                                                                           strict=True)],
                           center, SCALE, norm="L1", edges=edges)
    assert ours.dimension == 6 and ours.status == theirs.status == "optimal"
    assert ours.value == pytest.approx(theirs.value, rel=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_full_spans_agree_with_a_brute_force_hull(seed):
    rng = np.random.default_rng(100 + seed)
    count = 3 + seed % 3
    directions = rng.normal(size=(count, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    directions[-1] = -directions[:-1].sum(axis=0)  # spread round the centre
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    points = 0.03 * directions
    normals = -directions + 0.15 * rng.normal(size=(count, 3))  # roughly inward
    center = rng.normal(scale=0.003, size=3)
    edges = int(rng.integers(3, 10))
    ours = point_contact_epsilon(points, normals, 0.8, center, SCALE, edges)
    expected = hull_epsilon(reference_wrenches(points, normals, 0.8, center, edges))
    assert ours.dimension == 6 and ours.status == "optimal" and expected > 0.01
    assert ours.value == pytest.approx(expected, rel=1e-9)


# -- bad input ---------------------------------------------------------------------------


@pytest.mark.parametrize(("changes", "name"), [
    ({"points": np.zeros(3)}, "points"),
    ({"points": np.zeros((2, 2))}, "points"),
    ({"points": np.zeros((0, 3))}, "points"),
    ({"points": [[0.0, 0.0, np.nan], [1.0, 0.0, 0.0]]}, "points"),
    ({"points": [["a", 0, 0], [1, 0, 0]]}, "points"),
    ({"normals": INWARD[:1]}, "normals"),
    ({"normals": np.zeros((2, 4))}, "normals"),
    ({"normals": [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}, "normals"),
    ({"normals": [[-1.0, 0.0, 0.0], [np.inf, 0.0, 0.0]]}, "normals"),
    ({"mu": -0.1}, "mu"),
    ({"mu": np.nan}, "mu"),
    ({"mu": None}, "mu"),
    ({"center_of_mass": [0.0, 0.0]}, "center_of_mass"),
    ({"center_of_mass": [0.0, np.nan, 0.0]}, "center_of_mass"),
    ({"torque_scale": 0.0}, "torque_scale"),
    ({"torque_scale": -1.0}, "torque_scale"),
    ({"torque_scale": np.inf}, "torque_scale"),
    ({"edges": 2}, "edges"),
    ({"edges": 8.0}, "edges"),
    ({"edges": True}, "edges"),
])
def test_bad_input_names_the_argument(changes, name):
    arguments = {"points": PINCH, "normals": INWARD, "mu": MU, "center_of_mass": CENTER,
                 "torque_scale": SCALE, "edges": 8, **changes}
    with pytest.raises(ValueError, match=f"^{name}"):
        point_contact_epsilon(**arguments)
