"""The flat finger pad: a rectangle with a pushing direction."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from softgrasp._validation import positive_finite_float
from softgrasp._vectors import cross3

__all__ = ["Pad", "positive_finite_float"]

ORTHOGONALITY_TOLERANCE = 1e-6




def _finite_vector(name: str, value, unit: bool) -> np.ndarray:
    try:
        vector = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 3-vector of finite numbers, got {value!r}") from None
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        raise ValueError(f"{name} must be a 3-vector of finite numbers, got {value!r}")
    if unit:
        length = float(np.linalg.norm(vector))
        if length < 1e-12:
            raise ValueError(f"{name} must be a non-zero direction, got {value!r}")
        vector = vector / length
    vector.flags.writeable = False
    return vector


@dataclass(frozen=True, eq=False)
class Pad:
    """A flat rectangular finger pad, in metres.

    Pad coordinates ``(xi, eta)`` measure from ``center`` along ``width_axis`` and
    ``height_axis = normal x width_axis``; together with ``normal`` they form a
    right-handed frame ``(width_axis, height_axis, normal)``.

    Parameters
    ----------
    center : (3,) array_like
        Centre of the pad face, world coordinates, metres.
    normal : (3,) array_like
        Pushing direction: points from the pad *into* the object (the opposite of the
        object's outward surface normal at the contact). Normalized on construction.
    width_axis : (3,) array_like
        Direction of the pad's width, orthogonal to ``normal``. Normalized on construction.
    width, height : float
        Side lengths of the pad along ``width_axis`` and ``height_axis``, metres.

    Raises
    ------
    ValueError
        If a vector is not a finite 3-vector, a direction is zero, ``width_axis`` is not
        orthogonal to ``normal`` (to 1e-6 after normalization), or a side is not positive
        and finite.
    """

    center: np.ndarray
    normal: np.ndarray
    width_axis: np.ndarray
    width: float
    height: float

    def __post_init__(self):
        object.__setattr__(self, "center", _finite_vector("center", self.center, unit=False))
        normal = _finite_vector("normal", self.normal, unit=True)
        width_axis = _finite_vector("width_axis", self.width_axis, unit=True)
        cosine = float(normal @ width_axis)
        if abs(cosine) > ORTHOGONALITY_TOLERANCE:
            raise ValueError(
                f"width_axis must be orthogonal to normal, got cosine {cosine:.3g} between them"
            )
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "width_axis", width_axis)
        object.__setattr__(self, "width", positive_finite_float("width", self.width))
        object.__setattr__(self, "height", positive_finite_float("height", self.height))

    @property
    def height_axis(self) -> np.ndarray:
        """(3,) unit vector ``normal x width_axis`` (read-only; computed once)."""
        axis = self.__dict__.get("_height_axis")
        if axis is None:
            axis = cross3(self.normal, self.width_axis)
            axis.flags.writeable = False
            object.__setattr__(self, "_height_axis", axis)
        return axis

    def rotation(self) -> np.ndarray:
        """(3, 3) rows ``width_axis, height_axis, normal``: world -> pad coordinates."""
        return np.stack([self.width_axis, self.height_axis, self.normal])

    def to_pad(self, points: ArrayLike) -> np.ndarray:
        """World points (..., 3) to pad coordinates (..., 3): ``(xi, eta, along normal)``."""
        return (np.asarray(points, dtype=float) - self.center) @ self.rotation().T

    def to_world(self, xi: ArrayLike, eta: ArrayLike, along_normal: ArrayLike = 0.0) -> np.ndarray:
        """Pad coordinates (broadcast arrays) to world points (..., 3), metres."""
        xi, eta, along_normal = np.broadcast_arrays(
            np.asarray(xi, dtype=float), np.asarray(eta, dtype=float),
            np.asarray(along_normal, dtype=float),
        )
        return (
            self.center
            + xi[..., None] * self.width_axis
            + eta[..., None] * self.height_axis
            + along_normal[..., None] * self.normal
        )
