"""Parameters declared once: type, unit, bounds and meaning on the dataclass field itself.

Every settings class of softgrasp (:class:`~softgrasp.segmentation.DecompositionSettings`,
:class:`~softgrasp.surface.CloudSettings`, :class:`~softgrasp.planner.PlanSettings`,
:class:`~softgrasp.gripper.Gripper`, ...) declares its fields with :func:`parameter`, in
SI units, in the spirit of scikit-learn's ``_parameter_constraints``; its
``__post_init__`` calls :func:`check_parameters`, which validates and normalises every
field and raises an error naming the field and the value. The sweep's parameter table
(``softgrasp sweep --list-parameters``) is read off these declarations
(:func:`declared_parameters`), so nothing states a kind, unit or bound twice.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._validation import finite_point

__all__ = ["Constraint", "check_parameters", "declared_parameters", "parameter"]

KINDS = ("float", "int", "vector", "position", "choice", "bool", "plane")


@dataclass(frozen=True)
class Constraint:
    """What a parameter may be.

    Attributes
    ----------
    kind : {'float', 'int', 'vector', 'position', 'choice', 'bool', 'plane'}
        ``"vector"`` is three numbers forming a unit vector, ``"position"`` any three finite
        numbers (a position, scaled with the length unit); ``"plane"`` is one of the
        ``choices`` or four numbers ``(nx, ny, nz, d)`` of the plane ``n·x + d = 0``
        (normalised so that ``n`` is a unit vector).
    unit : str
        Quantity kind (see :mod:`softgrasp.units`): ``"length"``, ``"area"``, ``"1"``,
        ``"kg/m^3"``, ...; the value is SI.
    minimum : float or None
        Smallest allowed value (``strict``: excluded).
    strict : bool
    choices : tuple of str
        The allowed values of a ``"choice"``.
    optional : bool
        None is allowed (the stage then resolves its own default).
    doc : str
        One line: what the parameter does.
    sweep : str or None
        The sweep namespace (``"planner"``, ``"contact"``, ...); None: not sweepable.
    """

    kind: str = "float"
    unit: str = "1"
    minimum: float | None = None
    strict: bool = False
    choices: tuple = ()
    optional: bool = False
    doc: str = ""
    sweep: str | None = None

    def describe_bound(self) -> str:
        """``"a positive number"``, ``"an integer >= 3"``, ``"one of ['a', 'b']"``."""
        if self.kind == "choice":
            return f"one of {list(self.choices)}"
        if self.kind == "vector":
            return "three numbers forming a unit vector"
        if self.kind == "position":
            return "three finite numbers"
        if self.kind == "plane":
            return f"one of {list(self.choices)} or four numbers nx ny nz d"
        noun = "an integer" if self.kind == "int" else "a number"
        if self.minimum is None:
            return noun
        if self.minimum == 0 and self.kind == "float":
            return "a positive number" if self.strict else "a non-negative number"
        return f"{noun} {'>' if self.strict else '>='} {self.minimum:g}"

    def validate(self, name: str, value: Any, error: type[Exception] = ValueError) -> Any:
        """The value normalised (float, int, unit ndarray, str), or ``error`` naming it."""
        if value is None and self.optional:
            return None
        check = {"float": self._float, "int": self._int, "vector": self._vector,
                 "position": self._position, "choice": self._choice, "bool": self._bool,
                 "plane": self._plane}[self.kind]
        return check(name, value, error)

    def _bounded(self, name, number, value, error):
        if self.minimum is not None and (number < self.minimum
                                         or (self.strict and number == self.minimum)):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}")
        return number

    def _float(self, name, value, error):
        if isinstance(value, bool) or not isinstance(value, int | float | np.floating
                                                     | np.integer):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}")
        number = float(value)
        if not math.isfinite(number):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}")
        return self._bounded(name, number, value, error)

    def _int(self, name, value, error):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}")
        return self._bounded(name, int(value), value, error)

    def _vector(self, name, value, error):
        try:
            vector = np.array(value, dtype=float).reshape(3)
        except (TypeError, ValueError):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}") from None
        norm = float(np.linalg.norm(vector))
        if not (np.isfinite(vector).all() and norm > 0):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}")
        return vector / norm

    def _position(self, name, value, error):
        return finite_point(name, value, error, self.describe_bound())

    def _choice(self, name, value, error):
        if value not in self.choices:
            raise error(f"{name}: unknown value {value!r}; expected one of "
                        f"{list(self.choices)}")
        return value

    def _plane(self, name, value, error):
        if isinstance(value, str):
            return self._choice(name, value, error)
        try:
            plane = np.array(value, dtype=float).reshape(4)
        except (TypeError, ValueError):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}") from None
        norm = float(np.linalg.norm(plane[:3]))
        if not (np.isfinite(plane).all() and norm > 0):
            raise error(f"{name}: must be {self.describe_bound()}, got {value!r}")
        return tuple(float(v) for v in plane / norm)

    def _bool(self, name, value, error):
        if not isinstance(value, bool | np.bool_):
            raise error(f"{name}: must be true or false, got {value!r}")
        return bool(value)


def parameter(default: Any = dataclasses.MISSING, *, kind: str = "float", unit: str = "1",
              minimum: float | None = None, strict: bool = False,
              choices: Iterable[str] = (), optional: bool = False, doc: str = "",
              sweep: str | None = None, default_factory: Any = dataclasses.MISSING) -> Any:
    """A dataclass field with its :class:`Constraint` (see the module docstring).

    Typed ``Any`` so that a declaration reads ``x: float = parameter(...)``, as with
    :func:`dataclasses.field`.
    """
    if kind not in KINDS:
        raise ValueError(f"kind: unknown value {kind!r}; expected one of {list(KINDS)}")
    constraint = Constraint(kind, unit, minimum, strict, tuple(choices), optional, doc, sweep)
    metadata = {"unit": unit, "serialize": True, "doc": doc, "constraint": constraint}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def declared_parameters(cls) -> list:
    """``[(field, Constraint)]`` of every declared parameter of a dataclass, in order."""
    return [(f, f.metadata["constraint"]) for f in dataclasses.fields(cls)
            if "constraint" in f.metadata]


def check_parameters(instance: object, error: type[Exception] = ValueError,
                     label: str = "{name}") -> None:
    """Validate and normalise every declared field of a (frozen) dataclass in place.

    ``label`` formats the field's name in messages (``"gripper field '{name}'"``).
    """
    for f, constraint in declared_parameters(type(instance)):
        value = constraint.validate(label.format(name=f.name), getattr(instance, f.name),
                                    error)
        object.__setattr__(instance, f.name, value)
