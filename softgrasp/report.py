"""Plain-data (JSON) views of results, with every length in the input's units.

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

import json
import math
import os

import numpy as np

from .segmentation import Segment, Segmentation

SCHEMA_VERSION = 1


def _num(x):
    """A float for JSON: NaN and infinities become null."""
    x = float(x)
    return x if math.isfinite(x) else None


def _list(a, factor=1.0):
    return [_num(v * factor) if not isinstance(v, (list, np.ndarray)) else _list(v, factor)
            for v in np.asarray(a, dtype=float).tolist()]


def coefficients_in_units(a: np.ndarray, metres_per_unit: float) -> np.ndarray:
    """Quadric coefficients for coordinates in the input's units (unit norm).

    With x_metres = s·x_units, f = a·p(s·x) = (a ∘ [s², s², s², s², s², s², s, s, s, 1])·p(x).
    """
    s = metres_per_unit
    d = np.array([s * s] * 6 + [s] * 3 + [1.0])
    out = np.asarray(a) * d
    return out / np.linalg.norm(out)


def segment_to_dict(seg: Segment, metres_per_unit: float) -> dict:
    k = 1.0 / metres_per_unit  # metres -> input units
    semi = [None if not math.isfinite(v) else v * k for v in seg.semi_axes]
    cylinder_length = _num(seg.extent[2] * k) if seg.type == "elliptic_cylinder" else None
    return {
        "id": int(seg.id),
        "type": seg.type,
        "center": _list(seg.center, k),
        "axes": _list(seg.axes),
        "semi_axes": semi,
        "area": _num(seg.area * k * k),
        "fit_error": _num(seg.fit_error * k * k),
        "rms_error": _num(math.sqrt(max(seg.fit_error, 0.0)) * k),
        "plane_error": _num(seg.plane_error * k * k),
        "face_count": int(seg.face_count) if seg.element == "face" else None,
        "extent": _list(seg.extent, k),
        "length": cylinder_length,
        "tip_curvatures": _list(seg.tip_curvatures, 1.0 / k),
        "coefficients": _list(coefficients_in_units(seg.coefficients, metres_per_unit)),
    }


def segmentation_to_dict(result: Segmentation) -> dict:
    """The JSON document of a decomposition (see the module docstring)."""
    loaded = result.loaded
    s = loaded.scale
    u = loaded.units
    p = result.params
    return {
        "schema_version": SCHEMA_VERSION,
        "units": u,
        "quantities": {
            "length": u,
            "area": f"{u}^2",
            "fit_error": f"{u}^2 (mean squared distance)",
            "curvature": f"1/{u}",
        },
        "source": loaded.source,
        "mesh": loaded.summary(),
        "threshold": _num(result.threshold / s**2),
        "parameters": {
            "shape_weight": p.shape_weight,
            "tie_tolerance": p.tie_tolerance,
            "plane_ratio": p.plane_ratio,
            "flat_tol": p.flat_tol,
            "rank_tol": p.rank_tol,
        },
        "segments": [_with_cloud_fields(segment_to_dict(seg, s), seg, loaded)
                     for seg in result.segments],
    }


def _with_cloud_fields(data: dict, seg: Segment, loaded) -> dict:
    """A cloud segment's point count and visible fraction (after ``face_count``)."""
    if seg.element != "point":
        return data
    from .pointcloud import segment_coverage

    out = {}
    for key, value in data.items():
        out[key] = value
        if key == "face_count":
            out["point_count"] = int(seg.face_count)
            out["visible_fraction"] = segment_coverage(seg, loaded.points[seg.faces])
    return out


def write_json(data: dict, path: str, overwrite: bool = False) -> None:
    """Write ``data`` as indented JSON; refuses to replace a file unless ``overwrite``."""
    check_writable(path, overwrite)
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")


def check_writable(path: str, overwrite: bool) -> None:
    """Raise ValueError if ``path`` exists and may not be replaced, or cannot be written."""
    if os.path.exists(path) and not overwrite:
        raise OutputExistsError(f"{path}: already exists; pass --force to overwrite it")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise ValueError(f"{path}: the folder {parent} does not exist")


class OutputExistsError(ValueError):
    """An output file exists and overwriting was not asked for (a user mistake: ValueError)."""
