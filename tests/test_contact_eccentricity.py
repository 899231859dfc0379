"""Closed-form eccentricities checked against independent numerical integration."""

import math

import numpy as np
import pytest
from scipy import integrate

from softgrasp.contact import eccentricity_ellipse, eccentricity_strip

QUAD_TOL = dict(epsabs=0.0, epsrel=1e-12)


def ellipse_eccentricity_by_polar_quadrature(a, b):
    """e_n of s = 1 - x^2/a^2 - y^2/b^2 by quadrature in plain polar coordinates.

    Independent of the closed form's elliptic substitution: the patch boundary is the
    polar curve r(t) = 1 / sqrt(cos^2 t / a^2 + sin^2 t / b^2) and both the moment and
    the load are integrated numerically over one quadrant.
    """

    def inverse_square_radius(t):
        return math.cos(t) ** 2 / a**2 + math.sin(t) ** 2 / b**2

    def boundary(t):
        return 1.0 / math.sqrt(inverse_square_radius(t))

    def pressure(r, t):
        return 1.0 - r * r * inverse_square_radius(t)

    moment = integrate.dblquad(
        lambda r, t: r * pressure(r, t) * r, 0.0, math.pi / 2, 0.0, boundary, **QUAD_TOL
    )[0]
    load = integrate.dblquad(
        lambda r, t: pressure(r, t) * r, 0.0, math.pi / 2, 0.0, boundary, **QUAD_TOL
    )[0]
    return moment / load


def strip_eccentricity_by_cartesian_quadrature(a, b):
    """e_n of s = 1 - x^2/a^2 over |x| <= a, |y| <= b, by quadrature over one quadrant."""
    moment = integrate.dblquad(
        lambda y, x: math.hypot(x, y) * (1.0 - x * x / a**2), 0.0, a, 0.0, b, **QUAD_TOL
    )[0]
    load = integrate.dblquad(lambda y, x: 1.0 - x * x / a**2, 0.0, a, 0.0, b, **QUAD_TOL)[0]
    return moment / load


ELLIPSES = [(1.0, 1.0), (2.0, 0.5), (0.5, 2.0), (4.0, 0.25), (8.0, 0.125), (0.012, 0.007)]
STRIPS = [(1.0, 1.0), (1.0, 3.0), (3.0, 1.0), (0.009, 0.02), (0.02, 0.009), (0.01, 2.0),
          (1.0, 1e-3), (1e-3, 1.0)]


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize(("a", "b"), ELLIPSES)
def test_exact_ellipse_matches_polar_quadrature(a, b):
    expected = ellipse_eccentricity_by_polar_quadrature(a, b)
    assert eccentricity_ellipse(a, b) == pytest.approx(expected, rel=1e-8)


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize(("a", "b"), STRIPS)
def test_strip_matches_cartesian_quadrature(a, b):
    expected = strip_eccentricity_by_cartesian_quadrature(a, b)
    assert eccentricity_strip(a, b) == pytest.approx(expected, rel=1e-8)


def test_circle_values_agree_for_all_three_models():
    for model in ("exact", "approx", "ciocarlie"):
        assert eccentricity_ellipse(0.01, 0.01, model=model) == pytest.approx(
            8.0 / 15.0 * 0.01, rel=1e-14
        )


def test_ciocarlie_is_the_circle_of_equal_area():
    a, b = 3.0, 0.2
    radius = math.sqrt(a * b)
    assert eccentricity_ellipse(a, b, model="ciocarlie") == pytest.approx(
        eccentricity_ellipse(radius, radius), rel=1e-14
    )


def test_ciocarlie_underestimates_elongated_ellipses():
    # The figures ANCHORS.md quotes for GraspIt!: about 8 % low at aspect 2, 27 % at 4.
    ratio2 = eccentricity_ellipse(2**0.5, 2**-0.5, "ciocarlie") / eccentricity_ellipse(
        2**0.5, 2**-0.5
    )
    ratio4 = eccentricity_ellipse(2.0, 0.5, "ciocarlie") / eccentricity_ellipse(2.0, 0.5)
    assert 1 - ratio2 == pytest.approx(0.0828, abs=5e-4)
    assert 1 - ratio4 == pytest.approx(0.2676, abs=5e-4)


def test_approx_is_exact_at_both_limits_and_close_between():
    aspect = np.logspace(0.0, 6.0, 3001)
    exact = eccentricity_ellipse(aspect, 1.0)
    approx = eccentricity_ellipse(aspect, 1.0, model="approx")
    relative = approx / exact - 1.0
    assert relative[0] == pytest.approx(0.0, abs=1e-15)
    assert abs(relative[-1]) < 1e-5  # b/a = 1e-6: the degenerate (segment) limit
    assert np.all(relative >= -1e-15)
    assert 0.0135 < relative.max() < 0.0136


def test_degenerate_limits_of_the_exact_forms():
    # b -> 0: E(1) = 1, so e_n -> 16 a / (15 pi); strips tend to 3a/8 and b/2.
    assert eccentricity_ellipse(1.0, 1e-9) == pytest.approx(16.0 / (15.0 * math.pi), rel=1e-9)
    assert eccentricity_strip(1.0, 1e-7) == pytest.approx(3.0 / 8.0, rel=1e-6)
    assert eccentricity_strip(1e-7, 1.0) == pytest.approx(0.5, rel=1e-6)


def test_strip_is_stable_for_very_long_patches():
    # b >> a: the printed form loses digits to cancellation; ours keeps them.
    a, b = 1e-6, 1.0
    excess = eccentricity_strip(a, b) - b / 2
    # Expanding Eq. 19 in t = a/b: e_n = b/2 + (a^2/b) (ln(2b/a)/10 + 31/300) + O(t^4 ln t),
    # checked against quadrature at a/b = 1e-3, where the expansion is already accurate.
    def expansion(a_, b_):
        return b_ / 2 + a_**2 / b_ * (math.log(2 * b_ / a_) / 10 + 31.0 / 300.0)

    reference = strip_eccentricity_by_cartesian_quadrature(1e-3, 1.0)
    assert expansion(1e-3, 1.0) == pytest.approx(reference, rel=1e-8)
    assert excess == pytest.approx(expansion(a, b) - b / 2, rel=1e-4)


def test_order_of_semi_axes_does_not_matter_and_results_scale_linearly():
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0.001, 0.05, size=(2, 20))
    for model in ("exact", "approx", "ciocarlie"):
        np.testing.assert_allclose(
            eccentricity_ellipse(a, b, model), eccentricity_ellipse(b, a, model), rtol=1e-15
        )
        np.testing.assert_allclose(
            eccentricity_ellipse(7.0 * a, 7.0 * b, model),
            7.0 * eccentricity_ellipse(a, b, model),
            rtol=1e-13,
        )
    np.testing.assert_allclose(
        eccentricity_strip(7.0 * a, 7.0 * b), 7.0 * eccentricity_strip(a, b), rtol=1e-13
    )


def test_vectorized_results_match_scalar_calls_and_broadcast():
    a = np.array([[1.0, 2.0, 4.0]])
    b = np.array([[1.0], [0.5]])
    ellipse = eccentricity_ellipse(a, b)
    strip = eccentricity_strip(a, b)
    assert ellipse.shape == strip.shape == (2, 3)
    assert ellipse[1, 2] == eccentricity_ellipse(4.0, 0.5)
    assert strip[1, 2] == eccentricity_strip(4.0, 0.5)
    assert isinstance(eccentricity_ellipse(1.0, 2.0), float)
    assert isinstance(eccentricity_strip(1.0, 2.0), float)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "wide", [1.0, -2.0]])
@pytest.mark.parametrize("function", [eccentricity_ellipse, eccentricity_strip])
def test_bad_semi_axes_raise_value_errors_naming_the_argument(function, bad):
    with pytest.raises(ValueError, match=r"^a must be"):
        function(bad, 1.0)
    with pytest.raises(ValueError, match=r"^b must be"):
        function(1.0, bad)


def test_unknown_model_is_rejected():
    with pytest.raises(ValueError, match="model must be one of"):
        eccentricity_ellipse(1.0, 1.0, model="hertz")
