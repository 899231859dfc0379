"""Small vector helpers for single 3-vectors, where numpy's per-call overhead dominates.

``np.cross`` on two 3-vectors costs about 30 µs (it moves axes and broadcasts); the
planner takes hundreds of thousands of them on a large object. :func:`cross3` computes
the same products and differences in the same order, so its result is bit-identical.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross3"]


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` for two (3,) float arrays, as a new (3,) float array."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
