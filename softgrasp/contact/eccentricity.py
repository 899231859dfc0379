"""Closed-form eccentricity ``e_n`` of Winkler contact patches.

The eccentricity of a soft contact is the ratio of the largest frictional moment about
the patch normal to the largest tangential friction force (paper Eq. 13):

    e_n = max(tau_n) / max(f_t) = (integral of r * s dA) / (integral of s dA)

with ``s`` the contact pressure and ``r`` the distance from the patch centre; the friction
coefficient cancels. Under the Winkler elastic foundation the pressure is proportional to
the interpenetration, which is quadratic for a flat pad pressed into a paraboloid.

These patch shapes have closed forms:

* an ellipse with semi-axes ``a, b`` under ``s = pmax (1 - x^2/a^2 - y^2/b^2)``
  (paper Eqs. 15-17; an ellipsoid or any doubly curved convex surface),
* a rectangle of half-width ``a`` and half-length ``b`` under ``s = pmax (1 - x^2/a^2)``
  (paper Eqs. 18-19, corrected; a cylinder pressed across its generatrix), and
* any convex polygon under uniform pressure (a flat pad pressed flat on a flat face,
  clipped to the face's outline), with the pad's rectangle as its simplest case.

Both return metres when the semi-axes are in metres (``e_n`` is a length). See
``docs/errata.md`` for the derivations and the corrections to the printed formulas.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ellipe

__all__ = ["ELLIPSE_MODELS", "eccentricity_ellipse", "eccentricity_polygon",
           "eccentricity_rectangle", "eccentricity_strip"]

ELLIPSE_MODELS = ("exact", "approx", "ciocarlie")


def _positive_finite(name: str, value) -> np.ndarray:
    """Return ``value`` as a float array, or raise ValueError naming ``name``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    bad = ~(np.isfinite(array) & (array > 0))
    if np.any(bad):
        offending = array[bad].flat[0] if array.ndim else array.item()
        raise ValueError(f"{name} must be positive and finite, got {offending!r}")
    return array


def _scalar_or_array(result: np.ndarray):
    return float(result) if result.ndim == 0 else result


def eccentricity_ellipse(a: ArrayLike, b: ArrayLike, model: str = "exact") -> float | np.ndarray:
    """Eccentricity ``e_n`` of an elliptic Winkler patch.

    The pressure is ``s = pmax (1 - x^2/a^2 - y^2/b^2)`` over the ellipse with semi-axes
    ``a`` and ``b`` (in either order), and ``e_n`` is taken about the ellipse centre.

    Parameters
    ----------
    a, b : float or array_like
        Semi-axes of the contact ellipse in metres (any length unit works; the result
        carries the same unit). Broadcast against each other. Must be positive and finite.
    model : {"exact", "approx", "ciocarlie"}
        ``"exact"``: paper Eq. 16, ``e_n = 16 a E(m) / (15 pi)`` with ``a >= b``,
        ``m = 1 - (b/a)^2`` and ``E`` the complete elliptic integral of the second kind in
        the *parameter* convention (``scipy.special.ellipe(m)``, ``m = k^2``).
        ``"approx"``: paper Eq. 17, ``e_n = 8/(15 pi) sqrt(4 (a - b)^2 + pi^2 a b)``,
        exact for a circle and for a degenerate (``b -> 0``) ellipse; it
        over-estimates in between, by at most 1.35 % (near ``a/b = 5.5``).
        ``"ciocarlie"``: ``e_n = 8/15 sqrt(a b)``, the area-only value of GraspIt! and
        the paper's ref. [16]; exact only for a circle.

    Returns
    -------
    float or ndarray
        ``e_n`` in the unit of ``a`` and ``b``; a float for scalar inputs.

    Raises
    ------
    ValueError
        If ``a`` or ``b`` is not positive and finite, or ``model`` is unknown.
    """
    if model not in ELLIPSE_MODELS:
        raise ValueError(f"model must be one of {ELLIPSE_MODELS}, got {model!r}")
    a = _positive_finite("a", a)
    b = _positive_finite("b", b)
    major, minor = np.maximum(a, b), np.minimum(a, b)
    if model == "exact":
        # Patch coordinates x = a rho cos(t), y = b rho sin(t) separate the integral into
        # int_0^1 rho^2 (1 - rho^2) d rho = 2/15 times the ellipse perimeter 4 a E(m).
        parameter = 1.0 - (minor / major) ** 2
        result = 16.0 / (15.0 * math.pi) * major * ellipe(parameter)
    elif model == "approx":
        result = 8.0 / (15.0 * math.pi) * np.sqrt(
            4.0 * (major - minor) ** 2 + math.pi**2 * major * minor
        )
    else:
        result = 8.0 / 15.0 * np.sqrt(major * minor)
    return _scalar_or_array(np.asarray(result, dtype=float))


def _excess_over_t3(t: np.ndarray) -> np.ndarray:
    """``(asinh(t) - t sqrt(1 + t^2)) / t^3``, accurate also for small ``t``.

    The two terms cancel to third order (the difference is
    ``-2 int_0^t s^2 / sqrt(1 + s^2) ds``), so small ``t`` uses that integral's series.
    """
    t = np.asarray(t, dtype=float)
    direct = (np.arcsinh(t) - t * np.sqrt(1.0 + t * t)) / np.where(t > 0, t**3, 1.0)
    # -2 sum_k binom(-1/2, k) t^(2k) / (2k + 3); terms to k = 9 reach 1e-17 for t < 0.1.
    series = np.zeros_like(t)
    coefficient = 1.0
    for k in range(10):
        series += -2.0 * coefficient * t ** (2 * k) / (2 * k + 3)
        coefficient *= -(2 * k + 1) / (2 * k + 2)
    return np.where(t < 0.1, series, direct)


def eccentricity_strip(a: ArrayLike, b: ArrayLike) -> float | np.ndarray:
    """Eccentricity ``e_n`` of a rectangular Winkler patch (cylinder contact).

    The patch is the rectangle ``|x| <= a, |y| <= b`` with pressure
    ``s = pmax (1 - x^2/a^2)``: ``x`` runs across the cylinder's generatrix (the curved
    direction, over which the interpenetration falls to zero at ``|x| = a``) and ``y``
    along it (where the pressure is constant up to the pad's or the cylinder's end at
    ``|y| = b``). ``e_n`` is taken about the rectangle's centre:

        e_n = [ a b (22 a^2 - 3 b^2) d + 8 a^5 ln((b + d)/a)
                + b^3 (20 a^2 + 3 b^2) ln((a + d)/b) ] / (80 a^3 b),   d = sqrt(a^2 + b^2)

    This is paper Eq. 19 with its dimensionally inconsistent ``8 a^2`` corrected to
    ``8 a^5`` (derivation in ``docs/errata.md``). It is evaluated in a rearranged form
    that avoids the cancellation of its first and last terms when ``b >> a``.

    Parameters
    ----------
    a : float or array_like
        Half-width across the generatrix, metres. Positive and finite.
    b : float or array_like
        Half-length along the generatrix, metres. Positive and finite. Broadcast with ``a``.

    Returns
    -------
    float or ndarray
        ``e_n`` in the unit of ``a`` and ``b``. Limits: ``3 a / 8`` for ``b << a`` and
        ``b / 2`` for ``b >> a``.

    Raises
    ------
    ValueError
        If ``a`` or ``b`` is not positive and finite.
    """
    a = _positive_finite("a", a)
    b = _positive_finite("b", b)
    a, b = np.broadcast_arrays(a, b)
    t = a / b
    # Eq. 19 divided by b^5 t^3: the cancelling pair -3 t sqrt(1+t^2) + 3 asinh(t) is
    # grouped into _excess_over_t3, every other term is positive.
    bracket = (
        22.0 * np.sqrt(1.0 + t * t)
        + 8.0 * t * t * np.arcsinh(1.0 / t)
        + 20.0 * np.arcsinh(t) / t
        + 3.0 * _excess_over_t3(t)
    )
    return _scalar_or_array(np.asarray(b * bracket / 80.0, dtype=float))


def eccentricity_rectangle(a: float, b: float) -> float:
    """Eccentricity ``e_n`` of a uniformly pressed rectangle ``|x| <= a, |y| <= b``.

    A flat pad pressed flat on a flat face: the pressure is the same everywhere, so
    ``e_n`` is the mean distance from the centre,

        e_n = d / 3 + a^2 / (6 b) ln((b + d) / a) + b^2 / (6 a) ln((a + d) / b),
        d = sqrt(a^2 + b^2),

    from ``int_0^a int_0^b sqrt(x^2 + y^2) dy dx = [2 a b d + a^3 ln((b + d)/a)
    + b^3 ln((a + d)/b)] / 6``. A square of side 2 gives 0.7652.
    """
    a = float(_positive_finite("a", a))
    b = float(_positive_finite("b", b))
    d = math.hypot(a, b)
    return d / 3 + a * a / (6 * b) * math.log((b + d) / a) + b * b / (6 * a) * math.log(
        (a + d) / b)


def eccentricity_polygon(vertices: ArrayLike) -> tuple[float, float, np.ndarray]:
    """Area, eccentricity ``e_n`` and centroid of a uniformly pressed convex polygon.

    ``e_n`` is the mean distance from the centroid. Split into triangles with their apex
    there, each edge at distance ``h`` from it, running from ``s_1`` to ``s_2`` along the
    edge from the foot of the perpendicular, contributes exactly

        int r dA = h^3 / 6 [F(s_2 / h) - F(s_1 / h)],  F(t) = t sqrt(1 + t^2) + asinh(t)

    (polar coordinates: ``int rho(theta)^3 / 3 dtheta`` with ``rho = h sec``). For the
    rectangle this is :func:`eccentricity_rectangle`.

    Parameters
    ----------
    vertices : (k, 2) array_like
        The polygon, convex, counter-clockwise, in metres.

    Returns
    -------
    area : float
        m².
    en : float
        m.
    centroid : (2,) ndarray
    """
    p = np.asarray(vertices, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise ValueError(f"vertices must be a (k >= 3, 2) polygon, got shape {p.shape}")
    q = np.roll(p, -1, axis=0)
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = 0.5 * float(cross.sum())
    if not area > 0:
        raise ValueError("vertices must be a counter-clockwise polygon with positive area")
    centroid = np.array([((p[:, 0] + q[:, 0]) * cross).sum(),
                         ((p[:, 1] + q[:, 1]) * cross).sum()]) / (6.0 * area)
    a, b = p - centroid, q - centroid
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    keep = length > 0
    a, b, edge, length = a[keep], b[keep], edge[keep], length[keep]
    tangent = edge / length[:, None]
    h = np.abs(a[:, 0] * tangent[:, 1] - a[:, 1] * tangent[:, 0])
    s1, s2 = np.einsum("ij,ij->i", a, tangent), np.einsum("ij,ij->i", b, tangent)
    safe = np.where(h > 0, h, 1.0)

    def F(t):
        return t * np.sqrt(1.0 + t * t) + np.arcsinh(t)

    moment = np.where(h > 0, safe**3 / 6.0 * (F(s2 / safe) - F(s1 / safe)), 0.0)
    return area, float(moment.sum() / area), centroid
