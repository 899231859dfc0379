"""Surface moments of the quadric monomials over triangles.

For the monomial vector ``p = [x², y², z², xy, yz, zx, x, y, z, 1]`` (the paper's Eq. 1) a
region's Taubin fit needs

    M = ∫ p pᵀ dA          (10, 10)
    V = ∫ ∇p ∇pᵀ dA        (10, 10), i.e. Σ_k ∫ ∂p/∂x_k ∂p/∂x_kᵀ dA

Both integrands are polynomials (degree 4 and 2) over flat triangles, so a degree-4
triangle rule integrates them exactly. Moments are additive, so a cluster's moments are
the sum of its faces' moments -- provided they are taken about the same origin.

Why every moment is stored about its own area centroid: a small cluster far from the
origin has moments whose informative part lies many digits below their magnitude (the
x⁴ entries are ~|c|⁴ while the shape lives in ~h⁴ differences), and that information is
lost when the sums are formed. Keeping each cluster's moments about its centroid and
shifting by the (small) offset between centroids when two clusters merge is the
parallel-axis rule of stable variance merging; the shift is an exact linear map
``p(y + d) = T(d) p(y)``.
"""

from __future__ import annotations

import numpy as np

from ._kernels import (  # noqa: F401  (re-exported: the compiled parts of this stage)
    N_MONOMIALS,
    merge_moments,
    shift_matrix,
)

# Dunavant's 6-point rule, exact for polynomials of degree 4 on a triangle.
_W_A = 0.223381589678011
_W_B = 0.109951743655322
_L_A = (0.108103018168070, 0.445948490915965)
_L_B = (0.816847572980459, 0.091576213509771)
QUADRATURE_BARYCENTRIC = np.array(
    [
        [_L_A[0], _L_A[1], _L_A[1]],
        [_L_A[1], _L_A[0], _L_A[1]],
        [_L_A[1], _L_A[1], _L_A[0]],
        [_L_B[0], _L_B[1], _L_B[1]],
        [_L_B[1], _L_B[0], _L_B[1]],
        [_L_B[1], _L_B[1], _L_B[0]],
    ]
)
QUADRATURE_WEIGHTS = np.array([_W_A, _W_A, _W_A, _W_B, _W_B, _W_B])


def monomials(points: np.ndarray) -> np.ndarray:
    """The monomial vector p for each point.

    Parameters
    ----------
    points : (..., 3) array

    Returns
    -------
    (..., 10) array ``[x², y², z², xy, yz, zx, x, y, z, 1]``.
    """
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    one = np.ones_like(x)
    return np.stack([x * x, y * y, z * z, x * y, y * z, z * x, x, y, z, one], axis=-1)


def monomial_gradients(points: np.ndarray) -> np.ndarray:
    """Gradient of p at each point: (..., 3, 10), row k is ∂p/∂x_k."""
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    zero = np.zeros_like(x)
    one = np.ones_like(x)
    gx = np.stack([2 * x, zero, zero, y, zero, z, one, zero, zero, zero], axis=-1)
    gy = np.stack([zero, 2 * y, zero, x, z, zero, zero, one, zero, zero], axis=-1)
    gz = np.stack([zero, zero, 2 * z, zero, y, x, zero, zero, one, zero], axis=-1)
    return np.stack([gx, gy, gz], axis=-2)


def triangle_moments(
    triangles: np.ndarray, chunk: int = 20000
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact moments of each triangle about its own area centroid.

    Parameters
    ----------
    triangles : (F, 3, 3) array
        Vertex coordinates of each face.
    chunk : int
        Faces processed per vectorized block (bounds the temporary memory).

    Returns
    -------
    area : (F,) array
    centroid : (F, 3) array
    M : (F, 10, 10) array, ∫ p pᵀ dA in coordinates relative to ``centroid``
    V : (F, 10, 10) array, ∫ ∇pᵀ∇p dA in the same coordinates
    """
    triangles = np.asarray(triangles, dtype=np.float64)
    n = len(triangles)
    centroid = triangles.mean(axis=1)
    cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1)
    M = np.empty((n, N_MONOMIALS, N_MONOMIALS))
    V = np.empty((n, N_MONOMIALS, N_MONOMIALS))
    for start in range(0, n, chunk):
        sl = slice(start, min(start + chunk, n))
        local = triangles[sl] - centroid[sl, None, :]
        q = np.einsum("qk,fkd->fqd", QUADRATURE_BARYCENTRIC, local)  # (f, 6, 3)
        root_w = np.sqrt(QUADRATURE_WEIGHTS[None, :] * area[sl, None])  # (f, 6)
        # Weighted Gram matrices as batched matmuls (far faster than 3-operand einsum).
        p = monomials(q) * root_w[:, :, None]  # (f, 6, 10)
        M[sl] = np.matmul(p.transpose(0, 2, 1), p)
        g = (monomial_gradients(q) * root_w[:, :, None, None]).reshape(len(q), -1, 10)
        V[sl] = np.matmul(g.transpose(0, 2, 1), g)
    return area, centroid, M, V




def sum_moments(
    area: np.ndarray, centroid: np.ndarray, M: np.ndarray, V: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """Moments of a whole set of pieces about the set's area centroid (numpy, any size).

    Parameters are stacked per piece as returned by :func:`triangle_moments`.
    """
    total = area.sum()
    c = (area[:, None] * centroid).sum(axis=0) / total
    d = centroid - c
    T = _shift_matrices(d)
    return (
        total,
        c,
        np.einsum("fij,fjk,flk->il", T, M, T),
        np.einsum("fij,fjk,flk->il", T, V, T),
    )


def _shift_matrices(d: np.ndarray) -> np.ndarray:
    """Vectorized :func:`shift_matrix` for (n, 3) offsets."""
    n = len(d)
    T = np.tile(np.eye(N_MONOMIALS), (n, 1, 1))
    dx, dy, dz = d[:, 0], d[:, 1], d[:, 2]
    for (i, j), v in {
        (0, 6): 2 * dx, (0, 9): dx * dx, (1, 7): 2 * dy, (1, 9): dy * dy,
        (2, 8): 2 * dz, (2, 9): dz * dz, (3, 6): dy, (3, 7): dx, (3, 9): dx * dy,
        (4, 7): dz, (4, 8): dy, (4, 9): dy * dz, (5, 6): dz, (5, 8): dx,
        (5, 9): dz * dx, (6, 9): dx, (7, 9): dy, (8, 9): dz,
    }.items():
        T[:, i, j] = v
    return T
