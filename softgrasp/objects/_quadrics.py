"""Ground truth of the built-in objects: quadric records, and the finished mesh."""

from __future__ import annotations

import numpy as np
import trimesh

DEFAULT_FACES = 8000
MIN_FACES = 500
MAX_FACES = 2_000_000


# --------------------------------------------------------------------------------------
# Ground-truth quadric records
# --------------------------------------------------------------------------------------


def _sorted_frame(axes, semi_axes, last_fixed: bool):
    """Sort axes (rows) by semi-axis, shortest first, and make the frame right-handed.

    When ``last_fixed`` the third axis (a cylinder's generatrix, a hyperboloid's axis)
    stays last and only the first two are sorted.
    """
    axes = np.asarray(axes, dtype=np.float64)
    semi = list(semi_axes)
    n_sorted = 2 if last_fixed else 3
    order = sorted(range(n_sorted), key=lambda i: semi[i])
    order += list(range(n_sorted, 3))
    axes = axes[order]
    semi = [semi[i] for i in order]
    if np.linalg.det(axes) < 0:
        # Flip a sorted (not fixed) axis so a fixed generatrix keeps its direction.
        axes[n_sorted - 1] = -axes[n_sorted - 1]
    return axes, semi


def _coefficients(matrix, center, constant):
    """Quadric ``(x-c)^T A (x-c) + constant`` as ``a0..a9`` of the paper's Eq. (1)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    center = np.asarray(center, dtype=np.float64)
    linear = -2.0 * matrix @ center
    return [
        float(matrix[0, 0]),
        float(matrix[1, 1]),
        float(matrix[2, 2]),
        float(2.0 * matrix[0, 1]),
        float(2.0 * matrix[1, 2]),
        float(2.0 * matrix[0, 2]),
        float(linear[0]),
        float(linear[1]),
        float(linear[2]),
        float(center @ matrix @ center + constant),
    ]


def _ellipsoid_record(name, center, axes, semi_axes, **extra):
    axes, semi = _sorted_frame(axes, semi_axes, last_fixed=False)
    matrix = sum(np.outer(e, e) / s**2 for e, s in zip(axes, semi, strict=True))
    return {
        "name": name,
        "type": "ellipsoid",
        "center": [float(v) for v in center],
        "axes": axes.tolist(),
        "semi_axes": [float(s) for s in semi],
        "coefficients": _coefficients(matrix, center, -1.0),
        **extra,
    }


def _vertical_cylinder_record(name, radius, z0, z1):
    axes = np.eye(3)
    matrix = np.diag([1.0 / radius**2, 1.0 / radius**2, 0.0])
    center = [0.0, 0.0, 0.5 * (z0 + z1)]
    return {
        "name": name,
        "type": "elliptic_cylinder",
        "center": center,
        "axes": axes.tolist(),
        "semi_axes": [float(radius), float(radius), None],
        "coefficients": _coefficients(matrix, center, -1.0),
        "z_range": [float(min(z0, z1)), float(max(z0, z1))],
    }


def _hyperboloid_record(name, z_center, waist_radius, c, z0, z1):
    axes = np.eye(3)
    matrix = np.diag([1.0 / waist_radius**2, 1.0 / waist_radius**2, -1.0 / c**2])
    center = [0.0, 0.0, float(z_center)]
    return {
        "name": name,
        "type": "hyperboloid_of_one_sheet",
        "center": center,
        "axes": axes.tolist(),
        "semi_axes": [float(waist_radius), float(waist_radius), float(c)],
        "coefficients": _coefficients(matrix, center, -1.0),
        "z_range": [float(min(z0, z1)), float(max(z0, z1))],
    }


def _horizontal_plane_record(name, z, normal_z, r0, r1):
    center = [0.0, 0.0, float(z)]
    coefficients = [0.0] * 6 + [0.0, 0.0, float(normal_z), float(-normal_z * z)]
    return {
        "name": name,
        "type": "plane",
        "center": center,
        "normal": [0.0, 0.0, float(normal_z)],
        "coefficients": coefficients,
        "radial_range": [float(min(r0, r1)), float(max(r0, r1))],
    }


def _quadric_values(coefficients, points):
    """Evaluate ``a . p(x)`` for each row of ``points`` (n, 3)."""
    x, y, z = np.asarray(points, dtype=np.float64).T
    monomials = np.stack([x * x, y * y, z * z, x * y, y * z, z * x, x, y, z, np.ones_like(x)])
    return np.asarray(coefficients, dtype=np.float64) @ monomials


# --------------------------------------------------------------------------------------
# Ellipsoids and the duck
# --------------------------------------------------------------------------------------


def _check_faces(faces) -> int:
    if isinstance(faces, bool) or not isinstance(faces, int | np.integer):
        raise ValueError(f"faces must be an integer, got {faces!r}")
    if not MIN_FACES <= faces <= MAX_FACES:
        raise ValueError(f"faces must be between {MIN_FACES} and {MAX_FACES}, got {faces}")
    return int(faces)


def _finish(vertices, tri, name, records, face_piece) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(tri, dtype=np.int64),
        process=False,
    )
    mesh.metadata.update(
        {
            "units": "mm",
            "name": name,
            "primitives": records,
            "face_primitive": [int(p) for p in face_piece],
        }
    )
    return mesh
