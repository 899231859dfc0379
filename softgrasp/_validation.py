"""Argument checks shared by every stage: user mistakes become ValueErrors naming the value."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def positive_finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` and the value."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return number


def nonnegative_finite_float(name: str, value: Any) -> float:
    """``value`` as a float ``>= 0``, or ValueError naming ``name`` and the value."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}") from None
    if not (math.isfinite(number) and number >= 0.0):
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
    return number


def finite_point(name: str, value: Any, error: type[Exception] = ValueError,
                 expected: str = "three finite numbers") -> np.ndarray:
    """``value`` as a (3,) float array, or ``error`` naming ``name`` and the value."""
    try:
        point = np.array(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise error(f"{name}: must be {expected}, got {value!r}") from None
    if not np.isfinite(point).all():
        raise error(f"{name}: must be {expected}, got {value!r}")
    return point
