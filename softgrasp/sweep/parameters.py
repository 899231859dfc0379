"""The sweep's parameters by dotted name, read off the settings classes' declarations.

Every sweepable setting is declared once, on its settings dataclass
(:func:`softgrasp.parameters.parameter` with a ``sweep`` namespace): the tables here are
built from those declarations, and :func:`stage_inputs` turns one point's values (in the
config's units) into the stages' settings (SI).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..gripper import DEFAULT_GRIPPER, Gripper
from ..parameters import check_parameters, declared_parameters, parameter
from ..planner import PlanSettings
from ..segmentation import DecompositionSettings

__all__ = ["NAMESPACES", "PARAMETERS", "PLANNER_FIELDS", "SETTINGS_CLASSES", "ConfigError",
           "ObjectSettings", "Parameter", "stage_inputs", "suggest"]

NAMESPACES = ("object", "decomposition", "gripper", "contact", "planner")


class ConfigError(ValueError):
    """A sweep config that cannot run; the message names the file, the key and the value."""


@dataclass(frozen=True)
class Parameter:
    """One sweepable parameter.

    Attributes
    ----------
    name : str
        Dotted name, ``namespace.field``.
    kind : str
        ``"float"``, ``"int"``, ``"bool"``, ``"vector"`` (three numbers) or ``"plane"`` (one of
        ``choices``, or four numbers ``nx ny nz d`` with ``d`` a length).
    unit : str
        ``"length"`` (config units), ``"area"`` (config units²) or an SI unit / ``"1"``.
    minimum : float
        Smallest allowed value; ``strict`` says whether it is excluded.
    strict : bool
    optional : bool
        The default is None (resolved by the stage: e.g. the decomposition threshold).
    description : str
    """

    name: str
    kind: str
    unit: str
    minimum: float
    strict: bool
    optional: bool
    description: str
    choices: tuple = ()

    @property
    def namespace(self) -> str:
        return self.name.split(".", 1)[0]

    @property
    def field(self) -> str:
        return self.name.split(".", 1)[1]

    def scale(self, metres_per_unit: float) -> float:
        """SI value per config value."""
        return {"length": metres_per_unit, "area": metres_per_unit ** 2}.get(self.unit, 1.0)

    def check(self, value: Any, where: str) -> int | float | str | tuple[float, ...]:
        """The value as a float / int / tuple, or ConfigError naming ``where``."""
        if self.kind == "plane":
            return self._plane(value, where)
        if self.kind == "choice":
            if value not in self.choices:
                raise ConfigError(f"{where}: {self.name!r} must be one of "
                                  f"{list(self.choices)}, got {value!r}")
            return value
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise ConfigError(f"{where}: {self.name!r} must be true or false, got "
                                  f"{value!r}")
            return value
        if self.kind == "position":
            if (not isinstance(value, list) or len(value) != 3
                    or not all(_is_number(v) and math.isfinite(v) for v in value)):
                raise ConfigError(f"{where}: {self.name!r} must be a list of three finite "
                                  f"numbers (in the config's units), got {value!r}")
            return tuple(float(v) for v in value)
        if self.kind == "vector":
            if (not isinstance(value, list) or len(value) != 3
                    or not all(_is_number(v) for v in value)):
                raise ConfigError(f"{where}: {self.name!r} must be a list of three numbers, "
                                  f"got {value!r}")
            vector = tuple(float(v) for v in value)
            norm = math.sqrt(sum(v * v for v in vector))
            if not abs(norm - 1.0) < 1e-6:
                raise ConfigError(f"{where}: {self.name!r} must be a unit vector, got "
                                  f"{value!r} (length {norm:.6g})")
            return vector
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{where}: {self.name!r} must be an integer, got {value!r}")
        elif not _is_number(value):
            raise ConfigError(f"{where}: {self.name!r} must be a number, got {value!r}")
        number = int(value) if self.kind == "int" else float(value)
        if not math.isfinite(number) or number < self.minimum or (
                self.strict and number == self.minimum):
            bound = ">" if self.strict else ">="
            raise ConfigError(f"{where}: {self.name!r} must be a finite number "
                              f"{bound} {self.minimum:g}, got {value!r}")
        return number


    def _plane(self, value: Any, where: str) -> str | tuple[float, ...]:
        if isinstance(value, str) and value in self.choices:
            return value
        if (isinstance(value, list) and len(value) == 4 and all(_is_number(v) for v in value)
                and math.isfinite(sum(value)) and any(v != 0 for v in value[:3])):
            return tuple(float(v) for v in value)
        raise ConfigError(f"{where}: {self.name!r} must be one of {list(self.choices)} or a "
                          f"list of four numbers [nx, ny, nz, d] (d in the config's units), "
                          f"got {value!r}")


def _is_number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float)


@dataclass(frozen=True)
class ObjectSettings:
    """What a sweep may change about its objects (SI units)."""

    noise: float = parameter(0.0, unit="length", minimum=0.0, sweep="object",
                             doc="std of a seeded Gaussian displacement of every vertex "
                             "(0: none)")
    faces: int | None = parameter(None, kind="int", minimum=500, optional=True,
                                  sweep="object", doc="face count of a generated built-in "
                                  "object (default 8000)")

    def __post_init__(self):
        check_parameters(self)


SETTINGS_CLASSES = (ObjectSettings, DecompositionSettings, Gripper, PlanSettings)
"""The classes whose declared parameters (:mod:`softgrasp.parameters`) a sweep can set."""


def _declared() -> list:
    """Every sweepable parameter, read off the settings classes' declarations."""
    out = []
    for cls in SETTINGS_CLASSES:
        for f, c in declared_parameters(cls):
            if c.sweep is None:
                continue
            unit = {"direction": "1"}.get(c.unit, c.unit)
            minimum = -math.inf if c.minimum is None else c.minimum
            out.append(Parameter(f"{c.sweep}.{f.name}", c.kind, unit, minimum, c.strict,
                                 c.optional, c.doc, c.choices))
    order = {name: i for i, name in enumerate(NAMESPACES)}
    return sorted(out, key=lambda p: order[p.namespace])


PARAMETERS: dict = {p.name: p for p in _declared()}
"""Every sweepable parameter by dotted name, in table-column order."""

PLANNER_FIELDS = {f.name: f"{c.sweep}.{f.name}" for f, c in declared_parameters(PlanSettings)
                  if c.sweep is not None}
"""PlanSettings field -> dotted name."""


def stage_inputs(
    values: dict, metres_per_unit: float
) -> tuple[Gripper, PlanSettings, DecompositionSettings, ObjectSettings]:
    """The stage inputs of one point from its parameter values (config units), in SI.

    Returns
    -------
    gripper : softgrasp.gripper.Gripper
    settings : softgrasp.planner.PlanSettings
    decomposition : softgrasp.segmentation.DecompositionSettings
    objects : ObjectSettings

    Raises
    ------
    ValueError
        A combination a stage rejects (the message names the field).
    """
    def si(name):
        value = values[name]
        if value is None or PARAMETERS[name].kind in ("int", "bool", "choice"):
            return value
        if PARAMETERS[name].kind == "vector":
            return np.asarray(value, dtype=float)
        if PARAMETERS[name].kind == "position":
            return np.asarray(value, dtype=float) * metres_per_unit
        if PARAMETERS[name].kind == "plane":
            return value if isinstance(value, str) else (*value[:3],
                                                         value[3] * metres_per_unit)
        return value * PARAMETERS[name].scale(metres_per_unit)

    def fields_of(namespace):
        return {p.field: si(n) for n, p in PARAMETERS.items() if p.namespace == namespace}

    gripper = DEFAULT_GRIPPER.replace(**fields_of("gripper"))
    settings = PlanSettings(**{f: si(n) for f, n in PLANNER_FIELDS.items()})
    return (gripper, settings, DecompositionSettings(**fields_of("decomposition")),
            ObjectSettings(**fields_of("object")))


def suggest(name: str, choices: Collection[str]) -> str:
    close = []
    if "." in name:  # the right field in another namespace?
        tail = name.split(".", 1)[1]
        close = [c for c in choices if c.split(".", 1)[-1] == tail][:1]
    close = close or difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
