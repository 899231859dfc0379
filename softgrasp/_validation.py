"""Argument checks shared by every stage: user mistakes become ValueErrors naming the value."""

from __future__ import annotations

import math
from typing import Any


def positive_finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` and the value."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return number
