"""Plain data from result dataclasses and back: one generic conversion, driven by units.

Every result type of softgrasp (a segment, a candidate, its contacts, its quality, the
object's mass properties, the gripper) declares the kind of each field once (see
:func:`softgrasp.units.quantity`); :func:`to_plain` turns an instance into JSON-ready
data with every length in the output's units, :func:`from_plain` reads it back into the
same type in SI, and :func:`flatten` makes a table row of it. Nothing converts field by
field.

Field metadata read here:

``unit``
    The quantity kind (``"length"``, ``"area"``, ``"curvature"``, ``"1"``, ...).
``serialize``
    False: the field stays in memory only (figures' grids, the posture).
``measure``
    The field holds a solver result (value, certified bounds, status): it is written as
    ``name`` (the value), ``name_bounds`` (``[lower, upper]``, when the result has them)
    and ``name_status``.
``shape``
    The length of a vector field, so that a missing vector still fills its columns.
``nulls``
    A missing nested record is written as its fields, all null, rather than as null.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from typing import TYPE_CHECKING, Any, SupportsFloat

import numpy as np

from .units import factor, si_factor, unit_of

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

__all__ = ["flatten", "from_plain", "null_plain", "plain_number", "to_plain"]


def plain_number(x: SupportsFloat) -> float | None:
    """A float for JSON: NaN and infinities become None."""
    x = float(x)
    return x if math.isfinite(x) else None


def _plain_value(value, scale: float):
    """Numbers, arrays and nested lists as JSON data, multiplied by ``scale``."""
    if value is None:
        return None
    if isinstance(value, str):
        return value
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        return int(value) if scale == 1.0 else plain_number(value * scale)
    if isinstance(value, float | np.floating):
        return plain_number(value * scale)
    if isinstance(value, np.ndarray | list | tuple):
        items = list(value)
        if items and all(isinstance(v, str) for v in items):
            return items
        if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
            return _plain_array(np.asarray(value, dtype=float), scale)
        return [_plain_value(v, scale) for v in items]
    raise TypeError(f"cannot write a {type(value).__name__} as plain data")


def _plain_array(a: np.ndarray, scale: float):
    if a.ndim == 0:
        return plain_number(a * scale)
    return [_plain_array(row, scale) if a.ndim > 1 else plain_number(row * scale)
            for row in a]


def _measure_plain(name: str, result, kind: str, metres_per_unit: float,
                   with_bounds: bool, expand_none: bool = False) -> dict:
    scale = factor(kind, metres_per_unit)
    out: dict = {}
    if result is None:
        out[name] = None
        if with_bounds:
            out[f"{name}_bounds"] = [None, None] if expand_none else None
        out[f"{name}_status"] = None
        return out
    out[name] = plain_number(result.value * scale)
    if with_bounds:
        out[f"{name}_bounds"] = [plain_number(result.lower * scale),
                                 plain_number(result.upper * scale)]
    out[f"{name}_status"] = result.status
    return out


@functools.lru_cache(maxsize=256)
def _type_hints(cls) -> dict:
    """``typing.get_type_hints(cls)``, resolved once per record class: resolving the
    string annotations is by far the largest cost of writing a plan's rows."""
    return typing.get_type_hints(cls)


def _field_type(cls, name: str):
    return _type_hints(cls)[name]


def _record_type(hint):
    """The dataclass a hint names (through ``X | None`` and ``tuple[X, ...]``), or None."""
    if dataclasses.is_dataclass(hint):
        return hint
    for arg in typing.get_args(hint):
        if arg is not type(None) and arg is not Ellipsis:
            found = _record_type(arg)
            if found is not None:
                return found
    return None


def _has_bounds(cls) -> bool:
    return cls is not None and {"lower", "upper"} <= {f.name for f in dataclasses.fields(cls)}


def to_plain(record: Any, metres_per_unit: float = 1.0, expand_none: bool = False) -> dict:
    """A dataclass instance as plain data, lengths in units of ``metres_per_unit`` metres.

    ``expand_none``: missing nested records and vectors become their fields and
    components, all None (the form of a table row, whose columns never change).
    """
    out: dict = {}
    for f in dataclasses.fields(record):
        if not f.metadata.get("serialize", True):
            continue
        value = getattr(record, f.name)
        kind = unit_of(f)
        hint = _field_type(type(record), f.name)
        nested = _record_type(hint)
        if f.metadata.get("measure"):
            out.update(_measure_plain(f.name, value, kind, metres_per_unit,
                                      _has_bounds(nested), expand_none))
        elif dataclasses.is_dataclass(value):
            out[f.name] = to_plain(value, metres_per_unit, expand_none)
        elif value is None and nested is not None and (expand_none or f.metadata.get("nulls")):
            out[f.name] = null_plain(nested, expand_none)
        elif value is None and expand_none and "shape" in f.metadata:
            out[f.name] = [None] * f.metadata["shape"]
        elif isinstance(value, tuple | list) and value and dataclasses.is_dataclass(value[0]):
            out[f.name] = [to_plain(v, metres_per_unit, expand_none) for v in value]
        else:
            out[f.name] = _plain_value(value, factor(kind, metres_per_unit))
    return out


def null_plain(cls: type[DataclassInstance], expand_none: bool = False) -> dict:
    """The plain form of a missing ``cls`` record: every field present, all None."""
    out: dict = {}
    hints = _type_hints(cls)
    for f in dataclasses.fields(cls):
        if not f.metadata.get("serialize", True):
            continue
        nested = _record_type(hints[f.name])
        if f.metadata.get("measure"):
            out.update(_measure_plain(f.name, None, "1", 1.0, _has_bounds(nested),
                                      expand_none))
        elif expand_none and nested is not None:
            out[f.name] = null_plain(nested, expand_none)
        elif expand_none and "shape" in f.metadata:
            out[f.name] = [None] * f.metadata["shape"]
        else:
            out[f.name] = None
    return out


def from_plain(cls: type[DataclassInstance], data: dict,
               metres_per_unit: float = 1.0) -> Any:
    """A ``cls`` instance (SI) from its plain form in units of ``metres_per_unit`` metres.

    Fields the data lacks take their default, or None; solver results (``measure``
    fields) get their value, bounds and status and None elsewhere.
    """
    hints = _type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if not f.metadata.get("serialize", True) or (
                f.name not in data and not f.metadata.get("measure")):
            values[f.name] = _default(f)
            continue
        scale = si_factor(unit_of(f), metres_per_unit)
        if f.metadata.get("measure"):
            values[f.name] = _measure_from_plain(_record_type(hint), f.name, data, scale)
        else:
            values[f.name] = _value_from_plain(hint, data[f.name], metres_per_unit, scale)
    return cls(**values)


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def _measure_from_plain(cls, name: str, data: dict, scale: float):
    value = data.get(name)
    if value is None and data.get(f"{name}_status") is None:
        return None
    fields = {"value": math.nan if value is None else value * scale,
              "status": data.get(f"{name}_status")}
    bounds = data.get(f"{name}_bounds")
    if bounds is not None:
        fields["lower"], fields["upper"] = (math.nan if b is None else b * scale
                                            for b in bounds)
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{n: fields.get(n) for n in names})


def _value_from_plain(hint, value, metres_per_unit: float, scale: float):
    if value is None:
        return None
    nested = _record_type(hint)
    if nested is not None and isinstance(value, dict):
        return from_plain(nested, value, metres_per_unit)
    if nested is not None and isinstance(value, list):
        return tuple(from_plain(nested, v, metres_per_unit) for v in value)
    base = _non_optional(hint)
    if base is np.ndarray:
        return np.array([math.nan if v is None else v for v in np.ravel(value)],
                        dtype=float).reshape(np.shape(value)) * scale
    if base is float:
        return float(value) * scale
    if base in (tuple, list) or typing.get_origin(base) in (tuple, list):
        return tuple(value)
    return value


def _non_optional(hint):
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        return args[0] if len(args) == 1 else hint
    return hint


def flatten(value: Any, key: str = "", row: dict | None = None) -> dict:
    """Plain data as one flat row: nested keys joined by dots, list items by their index,
    a list of names as one space-separated string."""
    row = {} if row is None else row
    if isinstance(value, dict):
        for sub, item in value.items():
            flatten(item, f"{key}.{sub}" if key else sub, row)
    elif isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        row[key] = " ".join(value)
    elif isinstance(value, list) and not value:
        row[key] = ""
    elif isinstance(value, list):
        for i, item in enumerate(value):
            flatten(item, f"{key}.{i}", row)
    else:
        row[key] = value
    return row
