"""Surface moments and the Taubin fit, against independent computations."""

from __future__ import annotations

import numpy as np
import pytest

from softgrasp.moments import (
    merge_moments,
    monomial_gradients,
    monomials,
    shift_matrix,
    sum_moments,
    triangle_moments,
)
from softgrasp.quadric import (
    PLANE,
    QUADRIC,
    classify_quadric,
    fit_moments,
    homogeneous_matrix,
    transform_coefficients,
)


def _split(tris):
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
    return np.concatenate(
        [np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
    )


def test_triangle_moments_are_exact():
    rng = np.random.default_rng(0)
    tri = rng.normal(size=(1, 3, 3)) * [3.0, 1.0, 2.0] + 10.0
    area, cen, M, V = triangle_moments(tri)
    # An exact rule gives the same integral on any subdivision (a rule of too low a degree
    # would not): the sum over 4**3 sub-triangles, shifted to the same centroid.
    sub = tri
    for _ in range(3):
        sub = _split(sub)
    A2, C2, M2, V2 = sum_moments(*triangle_moments(sub))
    assert A2 == pytest.approx(area[0], rel=1e-12)
    assert np.allclose(C2, cen[0], atol=1e-12)
    assert np.allclose(M2, M[0], rtol=1e-10, atol=1e-12)
    assert np.allclose(V2, V[0], rtol=1e-10, atol=1e-12)
    # And against a brute-force centroid-rule sum (O(h²) accurate) on a fine subdivision.
    for _ in range(4):
        sub = _split(sub)
    centres = sub.mean(axis=1) - cen[0]
    areas = 0.5 * np.linalg.norm(np.cross(sub[:, 1] - sub[:, 0], sub[:, 2] - sub[:, 0]), axis=1)
    p = monomials(centres)
    g = monomial_gradients(centres)
    assert np.allclose(np.einsum("f,fi,fj->ij", areas, p, p), M[0], rtol=1e-3, atol=1e-6)
    assert np.allclose(np.einsum("f,fki,fkj->ij", areas, g, g), V[0], rtol=1e-3, atol=1e-6)
    assert area[0] == pytest.approx(M[0, 9, 9])


def test_shift_matrix_maps_monomials():
    rng = np.random.default_rng(1)
    y = rng.normal(size=(20, 3))
    d = rng.normal(size=3)
    T = shift_matrix(d)
    assert np.allclose(monomials(y + d), monomials(y) @ T.T)


def test_merge_moments_equal_direct_sum():
    rng = np.random.default_rng(2)
    tris = rng.normal(size=(2, 3, 3)) + 50.0  # far from the origin on purpose
    area, cen, M, V = triangle_moments(tris)
    a, c, Mm, Vm = merge_moments(area[0], cen[0], M[0], V[0], area[1], cen[1], M[1], V[1])
    a2, c2, Ms, Vs = sum_moments(area, cen, M, V)
    assert a == pytest.approx(a2)
    assert np.allclose(c, c2)
    assert np.allclose(Mm, Ms) and np.allclose(Vm, Vs)
    # About the centroid, the first moments vanish.
    assert np.allclose(Mm[6:9, 9], 0.0, atol=1e-10)


def _fit_points(tri):
    area, cen, M, V = triangle_moments(tri)
    A, C, Ms, Vs = sum_moments(area, cen, M, V)
    kind, err, plane_err, a = fit_moments(Ms, Vs, A)
    return kind, err, plane_err, transform_coefficients(a, C, 1.0)


def test_planar_data_is_a_plane_not_a_garbage_quadric():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1, 1, size=(30, 3))
    pts[:, 2] = 0.3 * pts[:, 0] - 0.2 * pts[:, 1] + 5.0
    tri = pts[np.arange(30).reshape(10, 3)]
    kind, err, plane_err, a = _fit_points(tri)
    assert kind == PLANE
    assert err == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(a[:6], 0.0)
    n = np.array([0.3, -0.2, -1.0])
    normal = a[6:9] / np.linalg.norm(a[6:9])
    assert abs(abs(normal @ n) / np.linalg.norm(n) - 1.0) < 1e-9
    # ... and the plane passes through the data.
    assert np.allclose(np.einsum("i,ni->n", a, monomials(pts)), 0.0, atol=1e-12)


def test_two_planes_are_rejected():
    # Two flat strips meeting at a right angle: the plane pair xz = 0 would fit exactly.
    tri = np.array(
        [
            [[0, 0, 0], [1, 0, 0], [1, 1, 0]], [[0, 0, 0], [1, 1, 0], [0, 1, 0]],
            [[0, 0, 0], [0, 1, 0], [0, 1, 1]], [[0, 0, 0], [0, 1, 1], [0, 0, 1]],
        ],
        dtype=float,
    )
    kind, err, plane_err, a = _fit_points(tri)
    ev = np.sort(np.abs(np.linalg.eigvalsh(homogeneous_matrix(a))))
    assert kind == PLANE or ev[1] > 1e-3 * ev[3]
    assert err > 1e-4  # nothing non-degenerate fits a crease exactly


def test_world_coefficients_vanish_on_the_surface():
    from tests.conftest import ellipsoid_mesh, moved, rigid_motion

    mesh = moved(ellipsoid_mesh([30.0, 20.0, 10.0]), *rigid_motion(4))
    kind, err, _, a = _fit_points(mesh.vertices[mesh.faces])
    assert kind == QUADRIC
    v = mesh.vertices
    f = np.einsum("i,ni->n", a, monomials(v))
    grad = np.einsum("i,nki->nk", a, monomial_gradients(v))
    distance = np.abs(f) / np.linalg.norm(grad, axis=1)
    assert distance.max() < 0.05  # mm, vertices lie on the true ellipsoid; facets inside


@pytest.mark.parametrize(
    "uvw, expected",
    [
        ((1 / 9, 1 / 4, 1.0), "ellipsoid"),
        ((1.0, 1.0, -1.0), "hyperboloid_of_one_sheet"),
        ((1.0, -1.0, -1.0), "hyperboloid_of_two_sheets"),
    ],
)
def test_classify_central_quadrics(uvw, expected):
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", [20, 30, 40], degrees=True).as_matrix()
    c = np.array([5.0, -3.0, 2.0])
    u, v, w = uvw
    # Points on the canonical surface, then moved: x = R y + c.
    rng = np.random.default_rng(5)
    ys = []
    while len(ys) < 200:
        y = rng.uniform(-3, 3, size=2)
        rest = 1 - u * y[0] ** 2 - v * y[1] ** 2
        if rest / w > 0:
            ys.append([y[0], y[1], np.sqrt(rest / w)])
    pts = np.array(ys) @ R.T + c
    Q = R @ np.diag(uvw) @ R.T
    b = -2 * Q @ c
    k = c @ Q @ c - 1
    a = np.array([Q[0, 0], Q[1, 1], Q[2, 2], 2 * Q[0, 1], 2 * Q[1, 2], 2 * Q[0, 2], *b, k])
    shape = classify_quadric(a, pts)
    assert shape.type == expected
    assert np.allclose(shape.center, c, atol=1e-9)
    assert np.allclose(np.sort(shape.semi_axes), np.sort(1 / np.sqrt(np.abs(uvw))), rtol=1e-9)
    assert np.linalg.det(shape.axes) == pytest.approx(1.0)


def test_classify_cylinder_and_paraboloid():
    pts = np.random.default_rng(6).uniform(-1, 1, size=(300, 3))
    theta = pts[:, 0] * np.pi
    cyl = np.c_[3 * np.cos(theta), 2 * np.sin(theta), 10 * pts[:, 2]]
    a_cyl = np.array([1 / 9, 1 / 4, 0, 0, 0, 0, 0, 0, 0, -1.0])
    shape = classify_quadric(a_cyl, cyl)
    assert shape.type == "elliptic_cylinder"
    assert np.allclose(shape.semi_axes[:2], [2, 3])
    assert np.isnan(shape.semi_axes[2])
    assert abs(shape.axes[2] @ [0, 0, 1]) == pytest.approx(1.0)
    par = np.c_[pts[:, 0], pts[:, 1], pts[:, 0] ** 2 + 2 * pts[:, 1] ** 2]
    a_par = np.array([1, 2, 0, 0, 0, 0, 0, 0, -1, 0.0])
    assert classify_quadric(a_par, par).type == "elliptic_paraboloid"
