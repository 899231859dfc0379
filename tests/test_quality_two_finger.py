"""The two-finger closed-form certificate: facet enumeration, bounds, fallbacks, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull, QhullError

from softgrasp.quality import Contact, unit_wrench_sets, wrench_ball
from softgrasp.quality.epsilon import WrenchSpace
from softgrasp.quality.two_finger import (
    FaceNormals,
    SphereHull,
    TwoContactGeometry,
    fibonacci_sphere,
    two_finger_bounds,
)

SCALE = 0.04


def random_pair(rng, through_centre=False):
    """Two soft pads roughly opposite on a 4 cm object; normals tilted off the centre."""
    p = rng.normal(size=3)
    p /= np.linalg.norm(p)
    q = -p + 0.3 * rng.normal(size=3)
    q /= np.linalg.norm(q)
    tilt = 0.0 if through_centre else 0.3
    return [Contact(0.04 * p, -p + tilt * rng.normal(size=3), rng.uniform(0.2, 1.0),
                    rng.uniform(0.002, 0.02)),
            Contact(0.04 * q, -q + tilt * rng.normal(size=3), rng.uniform(0.2, 1.0),
                    rng.uniform(0.002, 0.02))]


def squeeze(mu=0.5, en=0.01):
    return [Contact([-0.04, 0, 0], [1, 0, 0], mu, en), Contact([0.04, 0, 0], [-1, 0, 0], mu, en)]


def unit_vectors(rng, count):
    vectors = rng.normal(size=(count, 3))
    return vectors / np.linalg.norm(vectors, axis=1, keepdims=True)


def qhull_offset(c, B, points_1, points_2):
    """Signed inradius of conv(P_1, P_2) straight from a 6-D qhull (the reference)."""
    points = np.concatenate([c[0] + points_1 @ B[0].T, c[1] + points_2 @ B[1].T])
    try:
        hull = ConvexHull(points)
    except QhullError:  # a near-duplicate ridge merged too widely: allow it, as qhull advises
        hull = ConvexHull(points, qhull_options="Qx Q12")
    return float((-hull.equations[:, 6]).min())


def sampled_minimum(contacts, center, count=20_000, seed=0):
    c, B = unit_wrench_sets(contacts, center, SCALE)
    U = np.random.default_rng(seed).normal(size=(count, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    return WrenchSpace(c, B, "L1").support(U).min()


SYMMETRIC_SETS = [
    fibonacci_sphere(12),
    np.concatenate([np.eye(3), -np.eye(3)]),  # octahedron: facet normals hit w·y = 0 exactly
    np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1.0]]) / 3**0.5,
]


def test_two_contact_wrench_maps_have_rank_five():
    # The structure the closed form rests on: u0 with B_1ᵀu0 = B_2ᵀu0 = 0 always exists.
    rng = np.random.default_rng(3)
    for contacts in [squeeze()] + [random_pair(rng, k % 2 == 0) for k in range(10)]:
        c, B = unit_wrench_sets(contacts, rng.normal(size=3) * 0.01, SCALE)
        singular = np.linalg.svd(np.concatenate([B[0], B[1]], axis=1), compute_uv=False)
        assert singular[5] <= 1e-12 * singular[0] < singular[4]
        assert TwoContactGeometry.applicable(c, B)


@pytest.mark.parametrize("seed", range(4))
def test_closed_form_inradius_equals_qhull(seed):
    """Every facet is enumerated: the smallest closed-form offset is qhull's inradius."""
    rng = np.random.default_rng(seed)
    checked = 0
    for trial in range(12):
        contacts = random_pair(rng, through_centre=trial % 3 == 0)
        c, B = unit_wrench_sets(contacts, rng.normal(size=3) * 0.005, SCALE)
        geometry = TwoContactGeometry(c, B)
        points_1 = unit_vectors(rng, int(rng.integers(16, 40)))
        points_2 = unit_vectors(rng, int(rng.integers(16, 40)))
        found = FaceNormals(geometry, SphereHull(points_1), SphereHull(points_2))
        reference = qhull_offset(c, B, points_1, points_2)
        # Signed: also right when the origin is outside (negative offsets).
        assert found.offsets.min() == pytest.approx(reference, rel=1e-9, abs=1e-12)
        checked += reference > 0
    assert checked >= 4  # several draws with the origin inside, not only outside


def test_closed_form_inradius_on_symmetric_degenerate_sets():
    rng = np.random.default_rng(7)
    for contacts in (squeeze(), squeeze(0.8, 0.02), random_pair(rng)):
        c, B = unit_wrench_sets(contacts, np.zeros(3), SCALE)
        geometry = TwoContactGeometry(c, B)
        for points_1 in SYMMETRIC_SETS:
            for points_2 in SYMMETRIC_SETS + [unit_vectors(rng, 10)]:
                found = FaceNormals(geometry, SphereHull(points_1), SphereHull(points_2))
                reference = qhull_offset(c, B, points_1, points_2)
                assert found.offsets.min() == pytest.approx(reference, rel=1e-9, abs=1e-12)


def minkowski_offset(c, B, points_1, points_2):
    """Signed inradius of conv(0, P_1) + conv(0, P_2) from a 6-D qhull (the reference)."""
    first = np.concatenate([np.zeros((1, 6)), c[0] + points_1 @ B[0].T])
    second = np.concatenate([np.zeros((1, 6)), c[1] + points_2 @ B[1].T])
    points = (first[:, None] + second[None]).reshape(-1, 6)
    return float((-ConvexHull(points).equations[:, 6]).min())


@pytest.mark.parametrize("seed", range(3))
def test_closed_form_linf_inradius_equals_qhull(seed):
    """Linf: with the origin interior (L1 offsets positive) the list is complete too."""
    rng = np.random.default_rng(50 + seed)
    checked = 0
    for trial in range(10):
        contacts = squeeze() if trial == 0 else random_pair(rng, through_centre=trial % 3 == 0)
        c, B = unit_wrench_sets(contacts, rng.normal(size=3) * 0.003, SCALE)
        geometry = TwoContactGeometry(c, B)
        points_1 = unit_vectors(rng, int(rng.integers(10, 16)))
        points_2 = SYMMETRIC_SETS[1] if trial % 4 == 0 else unit_vectors(rng, 10)
        hull_1, hull_2 = SphereHull(points_1), SphereHull(points_2)
        reference = minkowski_offset(c, B, points_1, points_2)
        if FaceNormals(geometry, hull_1, hull_2, "L1").offsets.min() > 0:
            found = FaceNormals(geometry, hull_1, hull_2, "Linf")
            assert found.offsets.min() == pytest.approx(reference, rel=1e-9)
            checked += 1
        else:  # origin on the boundary of the Minkowski sum: its inradius is 0
            assert reference <= 1e-12
    assert checked >= 3


@pytest.mark.parametrize("seed", [100, 101, 104])
def test_random_soft_pairs_linf_certificate(seed):
    rng = np.random.default_rng(seed)
    contacts = random_pair(rng, through_centre=seed % 2 == 0)
    fast = wrench_ball(contacts, [0, 0, 0], SCALE, norm="Linf", tol=1e-2)
    assert fast.method == "facet_pairs" and fast.status == "optimal"
    assert 0 < fast.lower <= fast.upper <= fast.lower * (1 + 1e-2)
    c, B = unit_wrench_sets(contacts, np.zeros(3), SCALE)
    U = np.random.default_rng(0).normal(size=(20_000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    sampled = WrenchSpace(c, B, "Linf").support(U).min()
    assert fast.lower <= sampled and fast.upper <= sampled * (1 + 1e-9)
    # The L1 space is inside the Linf one.
    assert fast.lower >= wrench_ball(contacts, [0, 0, 0], SCALE).upper / (1 + 1e-2) ** 2


def test_selected_normals_reproduce_their_offsets():
    rng = np.random.default_rng(11)
    contacts = random_pair(rng)
    c, B = unit_wrench_sets(contacts, np.zeros(3), SCALE)
    geometry = TwoContactGeometry(c, B)
    points_1, points_2 = unit_vectors(rng, 20), unit_vectors(rng, 25)
    found = FaceNormals(geometry, SphereHull(points_1), SphereHull(points_2))
    finite = np.flatnonzero(np.isfinite(found.offsets))
    pick = rng.choice(finite, size=50, replace=False)
    y, t, _, _ = found.select(pick)
    U = geometry.direction(y, t)
    stacked = np.concatenate([B[0], B[1]], axis=1)
    raw = y @ geometry.T.T + t[:, None] * geometry.u0
    np.testing.assert_allclose(raw @ stacked, y, atol=1e-12)  # B_iᵀu = y_i
    first = U @ c[0] + ((U @ B[0]) @ points_1.T).max(axis=1)
    second = U @ c[1] + ((U @ B[1]) @ points_2.T).max(axis=1)
    np.testing.assert_allclose(first, second, atol=1e-12)  # both polytopes attain the max
    np.testing.assert_allclose(np.maximum(first, second), found.offsets[pick], atol=1e-12)


@pytest.mark.parametrize("seed", [100, 101, 102, 104, 107, 108])  # force-closure draws
def test_random_soft_pairs_certificate(seed):
    rng = np.random.default_rng(seed)
    contacts = random_pair(rng, through_centre=seed % 2 == 0)
    center = rng.normal(size=3) * 0.005
    fast = wrench_ball(contacts, center, SCALE, tol=1e-2)
    assert fast.method == "facet_pairs" and fast.status == "optimal"
    assert 0 < fast.lower <= fast.upper <= fast.lower * (1 + 1e-2)
    sampled = sampled_minimum(contacts, center)
    assert fast.lower <= sampled and fast.upper <= sampled * (1 + 1e-9)
    reference = wrench_ball(contacts, center, SCALE, tol=1e-2, method="qhull")
    assert reference.method == "qhull" and reference.status == "optimal"
    assert fast.lower <= reference.upper and reference.lower <= fast.upper
    # Each value is a local minimum within tol of epsilon, so they agree to tol (on these
    # draws to 1e-6, but elsewhere they end in different minima: test_quality_claims.py).
    assert fast.value <= reference.lower * (1 + 1e-2)
    assert reference.value <= fast.lower * (1 + 1e-2)


def test_raw_lower_bound_stays_below_an_independent_minimum():
    """Before any clamping, a tight lower bound (tol 1e-4) never exceeds a descended minimum."""
    rng = np.random.default_rng(5)
    for contacts in (squeeze(), random_pair(rng), random_pair(rng, through_centre=True)):
        c, B = unit_wrench_sets(contacts, np.zeros(3), SCALE)
        space = WrenchSpace(c, B, "L1")
        bounds = two_finger_bounds(TwoContactGeometry(c, B), space.support, np.inf, None,
                                   1e-4, 60)
        assert bounds.reliable and bounds.converged
        reference = wrench_ball(contacts, [0, 0, 0], SCALE, tol=1e-2, method="qhull")
        assert 0 < bounds.lower <= reference.upper * (1 + 1e-12)
        assert bounds.upper <= bounds.lower * (1 + 1e-4)


def test_tight_tolerance_and_exhausted_budget():
    contacts = random_pair(np.random.default_rng(21))
    tight = wrench_ball(contacts, [0, 0, 0], SCALE, tol=1e-3)
    assert tight.status == "optimal" and tight.upper / tight.lower - 1 <= 1e-3
    short = wrench_ball(contacts, [0, 0, 0], SCALE, tol=1e-3, max_iterations=1)
    assert short.method == "facet_pairs" and short.status == "max_iterations"
    assert 0 <= short.lower <= tight.upper and short.upper >= tight.lower


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), tol=st.sampled_from([1e-2, 3e-3]))
def test_certificate_holds_on_random_pairs(seed, tol):
    rng = np.random.default_rng(seed)
    contacts = random_pair(rng, through_centre=bool(seed % 2))
    result = wrench_ball(contacts, [0, 0, 0], SCALE, tol=tol)
    if result.status == "not_force_closure":
        return
    assert result.status == "optimal" and result.method == "facet_pairs"
    assert 0 < result.lower <= result.upper <= result.lower * (1 + tol)
    assert result.lower <= sampled_minimum(contacts, np.zeros(3), count=5_000, seed=seed % 97)


def test_method_selection_and_fallbacks():
    soft = squeeze()
    assert wrench_ball(soft, [0, 0, 0], SCALE).method == "facet_pairs"
    assert wrench_ball(soft, [0, 0, 0], SCALE, method="qhull").method == "qhull"
    assert wrench_ball(soft, [0, 0, 0], SCALE, norm="Linf").method == "facet_pairs"
    mixed = [soft[0], Contact([0.04, 0, 0], [-1, 0, 0], 0.5, 0.0, "hard")]
    assert wrench_ball(mixed, [0, 0, 0], SCALE).method == "qhull"
    three = soft + [Contact([0, 0.04, 0], [0, -1, 0], 0.5, 0.01)]
    assert wrench_ball(three, [0, 0, 0], SCALE).method == "qhull"
    # Both pads pushing the same way side by side: [B_1 B_2] has rank 3, no closed form.
    side = [Contact([0, 0, 0.01], [1, 0, 0], 0.5, 0.01), Contact([0, 0, -0.01], [1, 0, 0], 0.5,
                                                                 0.01)]
    c, B = unit_wrench_sets(side, np.zeros(3), SCALE)
    assert not TwoContactGeometry.applicable(c, B)
    assert wrench_ball(side, [0, 0, 0], SCALE).status == "not_force_closure"


def test_bad_method_arguments_name_themselves():
    soft = squeeze()
    with pytest.raises(ValueError, match="method"):
        wrench_ball(soft, [0, 0, 0], SCALE, method="sdp")
    with pytest.raises(ValueError, match="method='facet_pairs'"):
        wrench_ball(soft + [soft[0]], [0, 0, 0], SCALE, method="facet_pairs")
    hard = [Contact(c.position, c.normal, 0.5, 0.0, "hard") for c in soft]
    with pytest.raises(ValueError, match="method='facet_pairs'"):
        wrench_ball(hard, [0, 0, 0], SCALE, method="facet_pairs")
    with pytest.raises(ValueError, match="max_iterations"):
        wrench_ball(soft, [0, 0, 0], SCALE, max_iterations=0)


def test_nearly_hard_pad_converges_with_few_points():
    """en = 1.2e-4 m flattens one ellipsoid; weak facet pairs then share faces of that hull.

    Refining each hull at its own distinct weak faces keeps the polytope small (before that
    fix this grasp needed 1 200 hull points and 58 rounds).
    """
    contacts = [Contact([0.000452, 0.00035, 0.005017], [-0.0759, -0.0838, -0.9936], 1.013,
                        0.00864),
                Contact([-0.000298, -0.000837, -0.004971], [-0.1597, 0.1271, 0.979], 1.252,
                        0.000122)]
    center, scale = np.array([0.002093, -0.00025, 0.001952]), 0.0103
    result = wrench_ball(contacts, center, scale)
    assert result.method == "facet_pairs" and result.status == "optimal"
    assert result.hull_vertices < 400
    # qhull needs ~60 rounds (20 s) here; a few rounds still give valid, wider bounds.
    reference = wrench_ball(contacts, center, scale, method="qhull", max_iterations=4)
    assert result.lower <= reference.upper and reference.lower <= result.upper
    c, B = unit_wrench_sets(contacts, center, scale)
    U = np.random.default_rng(0).normal(size=(20_000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    sampled = WrenchSpace(c, B, "L1").support(U).min()
    assert result.lower <= sampled and result.upper <= sampled * (1 + 1e-9)
