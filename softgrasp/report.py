"""The JSON document of a decomposition, with every length in the input's units.

The JSON layout of ``softgrasp decompose`` is a contract read by tests outside this
repository: top-level ``units`` and ``segments``; each segment has ``id``, ``type``,
``center`` [3], ``axes`` [3][3] (rows are unit vectors), ``semi_axes`` [3] (null where
undefined, e.g. a cylinder's generatrix), ``area``, ``fit_error``, ``face_count``. More
fields may be added; none of these is renamed.

For a point cloud the regions are sets of points: each segment's ``face_count`` is null
and ``point_count`` gives its points, ``visible_fraction`` how much of an ellipsoid's or
cylinder's surface its points cover (null for other types), and ``mesh`` describes the
cloud (``kind: "point_cloud"``, the points and every cleaning step).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .records import plain_number, to_plain
from .segmentation import Segment, Segmentation
from .surface import Surface

__all__ = ["SCHEMA_VERSION", "coefficients_in_units", "segment_to_dict",
           "segmentation_to_dict"]

SCHEMA_VERSION = 1


def coefficients_in_units(a: np.ndarray, metres_per_unit: float) -> np.ndarray:
    """Quadric coefficients for coordinates in the input's units (unit norm).

    With x_metres = s·x_units, f = a·p(s·x) = (a ∘ [s², s², s², s², s², s², s, s, s, 1])·p(x).
    """
    s = metres_per_unit
    d = np.array([s * s] * 6 + [s] * 3 + [1.0])
    out = np.asarray(a) * d
    return out / np.linalg.norm(out)


def segment_to_dict(seg: Segment, surface: Surface) -> dict:
    """One region as plain data (lengths in the input's units)."""
    s = surface.scale
    k = 1.0 / s
    length = seg.cylinder_length
    return {
        **to_plain(seg, s),
        "rms_error": plain_number(seg.rms_error * k),
        "length": None if length is None else plain_number(length * k),
        "coefficients": [plain_number(v) for v in coefficients_in_units(seg.coefficients, s)],
        **surface.region_fields(seg.elements, seg),
    }


def segmentation_to_dict(result: Segmentation) -> dict:
    """The JSON document of a decomposition (see the module docstring)."""
    surface = result.surface
    s = surface.scale
    u = surface.units
    parameters = {f.name: getattr(result.settings, f.name)
                  for f in dataclasses.fields(result.settings) if f.name != "threshold"}
    return {
        "schema_version": SCHEMA_VERSION,
        "units": u,
        "quantities": {
            "length": u,
            "area": f"{u}^2",
            "fit_error": f"{u}^2 (mean squared distance)",
            "curvature": f"1/{u}",
        },
        "source": surface.source,
        "mesh": surface.summary(),
        "threshold": plain_number(result.threshold / s**2),
        "parameters": parameters,
        "segments": [segment_to_dict(seg, surface) for seg in result.segments],
    }
