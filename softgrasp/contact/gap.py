"""Gap from a pad's plane to a surface along the pad normal, on a grid of pad points.

The gap at pad point ``(xi, eta)`` is the signed distance ``t`` along ``pad.normal`` from
the pad plane to where the line ``center + xi u + eta v + t n`` enters the object;
surfaces behind the pad plane give negative gaps (the pad already overlaps the object
there) and lines that miss the object give ``+inf``.

Two surfaces are supported: an analytic quadric (the entry root of a scalar quadratic per
line, exact) and a triangle mesh (every line is parallel to the pad normal, so casting
them is a 2-D point-in-triangle test in the pad plane with the height interpolated
barycentrically, exact for the mesh and without a spatial index).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from softgrasp._kernels import mesh_gap_grid
from softgrasp.contact.pad import Pad

if TYPE_CHECKING:
    import trimesh

__all__ = [
    "INTERIOR_CHOICES",
    "MeshGap",
    "QuadricGap",
    "quadric_matrices",
    "validate_coefficients",
]

INTERIOR_CHOICES = ("auto", "negative", "positive")


def validate_coefficients(coefficients: Any) -> np.ndarray:
    """Return quadric coefficients as a finite (10,) float array or raise ValueError.

    ``coefficients`` may be an array or any object with a ``coefficients`` attribute (a
    decomposition region). Order: ``[x^2, y^2, z^2, xy, yz, zx, x, y, z, 1]``, metres.
    """
    raw = getattr(coefficients, "coefficients", coefficients)
    try:
        array = np.array(raw, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(
            f"coefficients must be 10 finite numbers (quadric), got {raw!r}"
        ) from None
    if array.shape != (10,) or not np.all(np.isfinite(array)):
        raise ValueError(f"coefficients must be 10 finite numbers (quadric), got {raw!r}")
    if not np.any(array[:9]):
        raise ValueError(f"coefficients describe no surface (all but a9 are zero): {raw!r}")
    return array


def quadric_matrices(coefficients: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Split ``a`` into ``(Q, g, c)`` with ``f(p) = p^T Q p + g^T p + c``.

    The cross-term coefficients carry no factor 1/2 in ``a`` (CONVENTIONS.md), so the
    symmetric matrix ``Q`` holds half of each off the diagonal.
    """
    a = coefficients
    quadratic = np.array(
        [
            [a[0], a[3] / 2, a[5] / 2],
            [a[3] / 2, a[1], a[4] / 2],
            [a[5] / 2, a[4] / 2, a[2]],
        ]
    )
    return quadratic, np.array(a[6:9]), float(a[9])


class QuadricGap:
    """Exact gap to the quadric ``a . p = 0`` along a pad's normal.

    Along the line ``o + t n`` the quadric is ``q(t) = A t^2 + B t + C``. The object is
    the side where ``sign * f < 0``; the line enters it where ``sign * q'(t) < 0``, which
    is the root ``t = (-B - sign sqrt(D)) / (2 A)`` whatever the sign of ``A`` (evaluated
    in the form that avoids cancellation). A pad point outside the object sees the entry
    ahead of it (``t >= 0``); one inside sees it behind (``t <= 0``, a negative gap); a
    line with no such entry misses (``+inf``).

    ``interior="auto"`` takes the convex side as the object when the quadratic part is
    semi-definite (ellipsoids, elliptic cylinders and paraboloids, bounded or convex
    pieces being what a pad grasps); otherwise (hyperboloids, cones, saddles, planes) the
    side that the pad pushes into at the surface crossing nearest to the pad plane.
    ``"negative"`` / ``"positive"`` fix the object to ``f < 0`` / ``f > 0``.
    """

    def __init__(self, coefficients: Any, pad: Pad, interior: str = "auto"):
        if interior not in INTERIOR_CHOICES:
            raise ValueError(f"interior must be one of {INTERIOR_CHOICES}, got {interior!r}")
        self.coefficients = validate_coefficients(coefficients)
        # Scale so the largest coefficient is 1: the roots are unchanged and the
        # arithmetic stays in range for coefficients of any magnitude.
        self._a = self.coefficients / np.max(np.abs(self.coefficients))
        self.pad = pad
        self.interior = interior
        self.sign = {"negative": 1.0, "positive": -1.0}.get(interior)
        quadratic, linear, constant = quadric_matrices(self._a)
        n, u, v, c = pad.normal, pad.width_axis, pad.height_axis, pad.center
        # q(t) for o = c + xi u + eta v, with its coefficients as polynomials in (xi, eta).
        self._A = float(n @ quadratic @ n)
        self._B_terms = (
            2 * float(c @ quadratic @ n) + float(linear @ n),
            2 * float(u @ quadratic @ n),
            2 * float(v @ quadratic @ n),
        )
        self._C_terms = (
            float(c @ quadratic @ c) + float(linear @ c) + constant,
            2 * float(u @ quadratic @ c) + float(linear @ u),
            2 * float(v @ quadratic @ c) + float(linear @ v),
            float(u @ quadratic @ u),
            float(v @ quadratic @ v),
            2 * float(u @ quadratic @ v),
        )

    def _line_coefficients(self, xi: np.ndarray, eta: np.ndarray):
        b0, b1, b2 = self._B_terms
        c0, c1, c2, cuu, cvv, cuv = self._C_terms
        B = b0 + b1 * xi + b2 * eta
        C = c0 + c1 * xi + c2 * eta + cuu * xi * xi + cvv * eta * eta + cuv * xi * eta
        return self._A, B, C

    def _convex_side_sign(self) -> float | None:
        eigenvalues = np.linalg.eigvalsh(quadric_matrices(self._a)[0])
        scale = np.max(np.abs(eigenvalues))
        if scale == 0.0:
            return None
        tolerance = 1e-9 * scale
        if np.all(eigenvalues >= -tolerance):
            return 1.0
        if np.all(eigenvalues <= tolerance):
            return -1.0
        return None

    def _choose_sign(self, xi: np.ndarray, eta: np.ndarray) -> None:
        self.sign = self._convex_side_sign()
        if self.sign is not None:
            return
        A, B, C = self._line_coefficients(xi, eta)
        nearest = np.full(np.shape(B), np.inf)
        slope = np.zeros(np.shape(B))
        for sign in (1.0, -1.0):
            root = self._entry(A, B, C, sign)
            closer = np.abs(root) < np.abs(nearest)
            nearest = np.where(closer, root, nearest)
            slope = np.where(closer, 2 * A * np.where(closer, root, 0.0) + B, slope)
        if np.all(np.isinf(nearest)):
            return  # no line meets the surface; any later call reports +inf gaps
        crossing = np.argmin(np.abs(nearest))
        # The pad pushes into the object there: sign * q' < 0.
        self.sign = -1.0 if slope.flat[crossing] > 0 else 1.0

    @staticmethod
    def _entry(A: float, B: np.ndarray, C: np.ndarray, sign: float) -> np.ndarray:
        discriminant = B * B - 4.0 * A * C
        hits = discriminant >= 0.0
        root_d = np.sqrt(np.where(hits, discriminant, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            stable_first = sign * B >= 0.0
            first_form = (-B - sign * root_d) / (2.0 * A)
            second_form = 2.0 * C / (-B + sign * root_d)
            root = np.where(stable_first, first_form, second_form)
        return np.where(hits & np.isfinite(root), root, np.inf)

    def __call__(self, xi, eta) -> np.ndarray:
        """Gap (metres) at pad points; ``+inf`` where the line does not enter the object."""
        xi, eta = np.broadcast_arrays(np.asarray(xi, dtype=float), np.asarray(eta, dtype=float))
        if self.sign is None:
            self._choose_sign(xi, eta)
            if self.sign is None:
                return np.full(xi.shape, np.inf)
        A, B, C = self._line_coefficients(xi, eta)
        entry = self._entry(A, B, C, self.sign)
        # Outside (sign * C > 0) the entry must lie ahead, inside behind.
        return np.where(entry * (self.sign * C) >= 0.0, entry, np.inf)

    def on_grid(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Gap on the grid ``xs`` (width) x ``ys`` (height): shape ``(len(ys), len(xs))``."""
        xi, eta = np.meshgrid(xs, ys)
        return self(xi, eta)

    def nearest_point(self) -> tuple[float, np.ndarray] | None:
        """The smallest gap over the whole pad plane and where it is, in closed form, or
        None when there is no single such point (a direction of constant gap, a saddle,
        no convex side).

        Where the gap ``t(xi, eta)`` is stationary, differentiating ``q(t) = 0`` gives
        ``t b + c + M p = 0`` (``b = (b1, b2)``, ``c = (c1, c2)``, ``M`` the Hessian of
        ``C`` in ``p = (xi, eta)``): ``p`` is affine in ``t``, and ``q(t; p(t)) = 0`` is a
        quadratic in ``t``. On a convex object the entry surface seen from the pad is the
        graph of a convex function, so the entry root among the two is the global minimum.
        """
        if self.sign is None:
            self._choose_sign(np.zeros(1), np.zeros(1))
        if self.sign is None or self._convex_side_sign() is None:
            return None
        b0, b1, b2 = self._B_terms
        c0, c1, c2, cuu, cvv, cuv = self._C_terms
        hessian = np.array([[2.0 * cuu, cuv], [cuv, 2.0 * cvv]])
        scale = max(abs(cuu), abs(cvv), abs(cuv))
        if scale == 0.0 or abs(np.linalg.det(hessian)) <= 1e-12 * scale * scale:
            return None
        b, c = np.array([b1, b2]), np.array([c1, c2])
        p0, p1 = -np.linalg.solve(hessian, c), -np.linalg.solve(hessian, b)
        half = 0.5 * hessian
        quadratic = self._A + b @ p1 + p1 @ half @ p1
        linear = b0 + b @ p0 + c @ p1 + 2.0 * p0 @ half @ p1
        constant = c0 + c @ p0 + p0 @ half @ p0
        best = None
        for t in np.roots([quadratic, linear, constant]):
            if abs(t.imag) > 1e-9 * max(1.0, abs(t.real)):
                continue
            point = p0 + t.real * p1
            gap = float(self(point[0], point[1]))
            # Only the entry sheet's stationary point is a gap; the other root is the exit.
            if np.isfinite(gap) and abs(gap - t.real) <= 1e-9 * max(1.0, abs(gap)) and (
                    best is None or gap < best[0]):
                best = (gap, point)
        return best


class MeshGap:
    """Exact gap to a triangle mesh along a pad's normal, by parallel ray casting.

    Every ray is parallel to the pad normal, so a ray through pad point ``(xi, eta)``
    hits a triangle iff the point lies in the triangle's projection onto the pad plane;
    the hit distance is the barycentric interpolation of the vertices' heights.

    Faces must be wound with outward normals (as trimesh keeps them; see
    ``trimesh.Trimesh.fix_normals``): a hit on a face whose normal opposes the pad normal
    is an entry. A pad point is inside the object when the last crossing behind it is an
    entry; its gap is then that (negative) distance, and otherwise the distance to the
    first crossing ahead of it.
    """

    def __init__(self, mesh: trimesh.Trimesh, pad: Pad):
        vertices = np.asarray(getattr(mesh, "vertices", None), dtype=float)
        faces = np.asarray(getattr(mesh, "faces", None))
        if vertices.ndim != 2 or vertices.shape[1:] != (3,) or faces.ndim != 2 or not len(faces):
            raise ValueError(f"mesh must be a triangle mesh with faces, got {mesh!r}")
        if not np.all(np.isfinite(vertices)):
            raise ValueError("mesh must have finite vertices, got non-finite coordinates")
        self.pad = pad
        self._local = pad.to_pad(vertices)
        self._local.flags.writeable = False
        self._faces = faces

    @property
    def vertices_in_pad_frame(self) -> np.ndarray:
        """(n, 3) read-only mesh vertices as ``(xi, eta, height along the normal)``, m."""
        return self._local

    def on_grid(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Gap on a regular grid ``xs`` x ``ys`` (increasing, evenly spaced), ``(ny, nx)``.

        Triangles seen edge-on have no projected area and are skipped (their neighbours
        cover the rays); the numpy form of the same arithmetic is
        :func:`softgrasp.contact._reference.mesh_gap_on_grid`."""
        xs = np.ascontiguousarray(xs, dtype=float)
        ys = np.ascontiguousarray(ys, dtype=float)
        return mesh_gap_grid(self._local, self._faces, xs, ys)
