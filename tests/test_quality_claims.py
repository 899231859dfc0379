"""What docs/quality.md claims of wrench_ball, checked (issue 19).

* ``value`` is within ``tol`` of epsilon (``lower <= eps <= value <= (1 + tol) lower``) and a
  local minimum of the support function, not always the global one; the two certificates'
  values therefore agree to ``tol``, not to 1e-6.
* On a grasp that is not force closure, ``direction`` is a wrench no contact can push
  along and ``upper`` its support value, zero.
* The symmetric soft pinch has the closed forms of both regimes, for both norms.
* The benchmark's cvxpy model with parameters states the same program as ``min_effort``.
"""

import importlib.util
import pathlib

import numpy as np
import pytest

from softgrasp.quality import Contact, min_effort, unit_wrench_sets, wrench_ball
from tests.test_quality_epsilon import SCALE, squeeze, tilted_pair

BENCH = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "bench_quality.py"

# A draw of the tests' random pair on which the qhull certificate's value (a descended
# local minimum) lies 4.8e-3 above epsilon at tol 1e-2, and the facet pairs' 1e-6 above.
APART = ([Contact([0.02673165303544613, 0.027368940049392262, -0.01167732189182501],
                  [-0.7559624638796503, -0.6482569356231735, 0.09101482638263349],
                  0.9542099805527127, 0.00808867039997938),
          Contact([-0.020007965544359112, -0.02444696361231346, 0.024536244311507013],
                  [0.44737469771094485, 0.5077613423608693, -0.7362297868545722],
                  0.9512486995180285, 0.012090961546019444)], SCALE)
# A harder draw (torque scale 3.8 mm) on which the warm facet pairs' value is a local
# minimum 5.1e-3 above epsilon at tol 1e-2.
LOCAL = ([Contact([0.023708906514790046, 0.01800418055600031, 0.044619467303177854],
                  [-0.5461343928896036, -0.45022079507641205, -0.7064265429497022],
                  0.8386492277137038, 0.0021516744382888563),
          Contact([-0.003223940509945091, -0.011647328700991314, -0.05225998057556921],
                  [0.05212141796542278, 0.14548893018237344, 0.9879859963499799],
                  0.8642617961867524, 0.009043303403262789)], 0.0037889395216816517)


def pieces(contacts, center, scale, u):
    """``h_i(u) = c_i·u + ||B_iᵀu||`` per contact, from the unit wrench sets."""
    c, B = unit_wrench_sets(contacts, center, scale)
    return c @ u + np.linalg.norm(np.einsum("kjm,j->km", B, u), axis=1)


def support(contacts, center, scale, u, norm="L1"):
    h = pieces(contacts, center, scale, u)
    return max(0.0, h.max()) if norm == "L1" else float(np.maximum(h, 0.0).sum())


@pytest.mark.parametrize(("grasp", "method"), [
    (APART, "facet_pairs"), (APART, "qhull"),
    (LOCAL, "facet_pairs")],  # qhull takes ~15 s on LOCAL (a 3.8 mm torque scale)
    ids=["apart-facet_pairs", "apart-qhull", "local-facet_pairs"])
def test_value_is_within_tol_of_epsilon_and_a_local_minimum(grasp, method):
    contacts, scale = grasp
    tol = 1e-2
    reference = wrench_ball(contacts, [0, 0, 0], scale, tol=1e-6, max_iterations=300)
    assert reference.status == "optimal"  # lower <= eps <= lower (1 + 1e-6)
    result = wrench_ball(contacts, [0, 0, 0], scale, tol=tol, method=method)
    assert result.status == "optimal" and result.method == method
    assert result.value == result.upper
    assert reference.lower <= result.value <= reference.lower * (1 + tol)
    assert result.lower <= reference.upper
    value = support(contacts, np.zeros(3), scale, result.direction)
    assert value == pytest.approx(result.value, rel=1e-12)
    # A local minimum: no nearby direction is lower (beyond the descent's precision).
    rng = np.random.default_rng(0)
    for radius in (1e-5, 1e-3):
        nearby = result.direction + radius * rng.normal(size=(200, 6))
        nearby /= np.linalg.norm(nearby, axis=1, keepdims=True)
        lowest = min(support(contacts, np.zeros(3), scale, u) for u in nearby)
        assert lowest >= result.value * (1 - 1e-8)


def test_the_certificates_agree_to_tol():
    contacts, scale = APART
    pair = [wrench_ball(contacts, [0, 0, 0], scale, tol=1e-2, method=method)
            for method in ("facet_pairs", "qhull")]
    assert all(r.status == "optimal" for r in pair)
    assert pair[0].lower <= pair[1].upper and pair[1].lower <= pair[0].upper
    assert pair[0].value <= pair[1].lower * (1 + 1e-2)
    assert pair[1].value <= pair[0].lower * (1 + 1e-2)
    # At tol 1e-3 the qhull certificate's refinement reaches the global minimum here.
    tight = [wrench_ball(contacts, [0, 0, 0], scale, tol=1e-3, method=method)
             for method in ("facet_pairs", "qhull")]
    assert tight[0].value == pytest.approx(tight[1].value, rel=1e-3)


def random_open_pairs(count, seed=3):
    """Two soft pads whose normals are far from opposed: most draws are not closed."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        q = -p + 1.2 * rng.normal(size=3)
        q /= np.linalg.norm(q)
        yield [Contact(0.04 * p, -p + 0.5 * rng.normal(size=3), 0.3, 0.005),
               Contact(0.04 * q, -q + 0.5 * rng.normal(size=3), 0.3, 0.004)]


OPEN_GRASPS = {
    "hard squeeze": (squeeze(model="hard"), np.zeros(3)),
    "frictionless": (squeeze(model="frictionless"), np.zeros(3)),
    "side by side": ([Contact([0, 0, 0.01], [1, 0, 0], 0.5, 0.01),
                      Contact([0, 0, -0.01], [1, 0, 0], 0.5, 0.01)], np.zeros(3)),
    "one pad": ([Contact([0.04, 0, 0], [-1, 0, 0], 0.5, 0.01)], np.zeros(3)),
    "three in a row": ([Contact([0, 0, z], [1, 0, 0], 0.5, 0.01) for z in (-0.02, 0, 0.02)],
                       np.zeros(3)),
    "far centre": ([tilted_pair(1)[0], Contact([0, 0, 0.01], tilted_pair(1)[0].normal, 0.5,
                                               0.01)], np.array([1000.0, 0, 0])),
    **{f"random {k}": (pair, np.zeros(3)) for k, pair in enumerate(random_open_pairs(6))},
}


@pytest.mark.parametrize("name", list(OPEN_GRASPS))
@pytest.mark.parametrize("norm", ["L1", "Linf"])
def test_open_grasps_report_a_direction_nothing_resists(name, norm):
    contacts, center = OPEN_GRASPS[name]
    for backend in ("clarabel", "cvxpy") if name in ("side by side", "random 0") else (
            "clarabel",):
        result = wrench_ball(contacts, center, SCALE, norm=norm, backend=backend)
        assert result.status == "not_force_closure"
        assert result.value == result.lower == 0.0
        assert np.linalg.norm(result.direction) == pytest.approx(1.0, abs=1e-12)
        # No contact can push along it: every h_i(direction) <= 0 (to rounding), so the
        # support value, reported as upper, is zero.
        h = pieces(contacts, center, SCALE, result.direction)
        assert h.max() <= 1e-9
        assert 0.0 <= result.upper <= 1e-9
        assert result.upper == pytest.approx(
            support(contacts, center, SCALE, result.direction, norm), abs=1e-12)


def test_random_open_pairs_are_not_closed():
    statuses = [wrench_ball(pair, [0, 0, 0], SCALE).status for pair in random_open_pairs(6)]
    assert statuses == ["not_force_closure"] * 6  # the draws above test what they say


PINCHES = [(mu, en, half_width, scale)
           for mu in (0.3, 1.2) for en in (0.002, 0.02)
           for half_width, scale in ((0.04, 0.003), (0.04, 0.04), (0.01, 0.01), (0.04, 0.2))]


def pinch_forms(mu, en, half_width, scale):
    """Both regimes of each norm: (value, direction) of the torsion and the force regime.

    ``m = mu en / scale``; ``k = half_width / scale``. Torsion about the axis, combined
    with an axial force in Linf (one pad unloaded); a force across the axis with the moment
    that cancels one pad's friction (L1) or unloads it (Linf).
    """
    m, k = mu * en / scale, half_width / scale
    l1_torsion = np.array([0, 0, 0, 1.0, 0, 0])
    l1_force = np.array([mu, 1.0, 0, 0, 0, 1 / k])
    linf_torsion = np.array([m, 0, 0, 1.0, 0, 0])
    linf_force = np.array([2 * mu, 1.0, 0, 0, 0, 1 / k])
    return {
        "L1": [(m, l1_torsion), (mu / np.sqrt(1 + mu**2 + 1 / k**2), l1_force)],
        "Linf": [(2 * m / np.sqrt(1 + m**2), linf_torsion),
                 (2 * mu / np.sqrt(1 + 4 * mu**2 + 1 / k**2), linf_force)],
    }


@pytest.mark.parametrize(("mu", "en", "half_width", "scale"), PINCHES)
def test_symmetric_pinch_closed_forms(mu, en, half_width, scale):
    contacts = squeeze(mu, en, half_width=half_width)
    for norm, forms in pinch_forms(mu, en, half_width, scale).items():
        for value, u in forms:  # each closed form is the support value of its direction
            assert support(contacts, np.zeros(3), scale, u / np.linalg.norm(u), norm) == \
                pytest.approx(value, rel=1e-12)
        closed = min(value for value, _ in forms)
        result = wrench_ball(contacts, [0, 0, 0], scale, norm=norm, tol=1e-3)
        assert result.status == "optimal"
        assert result.lower * (1 - 1e-9) <= closed <= result.upper * (1 + 1e-9)


def test_both_pinch_regimes_occur():
    chosen = {(norm, int(np.argmin([v for v, _ in forms])))
              for case in PINCHES for norm, forms in pinch_forms(*case).items()}
    assert chosen == {("L1", 0), ("L1", 1), ("Linf", 0), ("Linf", 1)}


def test_the_benchmarks_parameter_model_is_min_effort():
    import cvxpy as cp

    spec = importlib.util.spec_from_file_location("bench_quality", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    model = bench.ParametricEffort(2)
    assert model.problem.is_dpp()
    wrench = np.array([0.0, 0.0, -0.2 * 9.81, 0.01, 0.0, 0.0])
    for grasp in bench.grasps(3):
        direct = min_effort(grasp, wrench, [0, 0, 0], "max_normal")
        assert direct.status == "optimal"
        assert model.solve(grasp, wrench) == pytest.approx(direct.value, rel=1e-6)
        assert model.problem.status == cp.OPTIMAL
