"""Units: the one place that knows how input units map to metres and how a quantity scales.

Inside softgrasp every length is in metres, forces in N and torques in N·m (SI). Inputs
carry units (``m``, ``cm`` or ``mm``) and public outputs (JSON, tables, figures, the
console) report lengths in the input's units; the conversion happens here and only at
those edges.

A quantity's kind is declared once, on the dataclass field that holds it, with
:func:`quantity`; :func:`factor` then gives the factor that turns its SI value into the
output's units. Kinds:

``"length"``, ``"area"``, ``"volume"``, ``"curvature"``
    Scale as metres to the power 1, 2, 3 and -1.
``"direction"``
    A unit vector (no unit).
anything else (``"1"``, ``"N"``, ``"kg"``, ``"kg/m^3"``, ``"s"``)
    Not a length: reported as it is.
"""

from __future__ import annotations

import dataclasses
from typing import Any

__all__ = ["LENGTH_POWERS", "UNITS_TO_METRES", "factor", "quantity", "readable_units",
           "si_factor", "unit_label", "unit_of", "unit_scale"]

UNITS_TO_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}
LENGTH_POWERS = {"length": 1, "area": 2, "volume": 3, "curvature": -1}


def unit_scale(units: str) -> float:
    """Metres per one unit of ``units`` ('m', 'cm' or 'mm')."""
    try:
        return UNITS_TO_METRES[units]
    except (KeyError, TypeError):
        raise ValueError(
            f"units: unknown value {units!r}; expected one of {sorted(UNITS_TO_METRES)}"
        ) from None


def factor(kind: str, metres_per_unit: float) -> float:
    """The factor that turns an SI value of ``kind`` into one in units of
    ``metres_per_unit`` metres (1 for kinds that are not lengths)."""
    power = LENGTH_POWERS.get(kind, 0)
    return (1.0 / metres_per_unit) ** power if power else 1.0


def si_factor(kind: str, metres_per_unit: float) -> float:
    """The factor that turns a value of ``kind`` in units of ``metres_per_unit`` metres
    into SI (the inverse of :func:`factor`)."""
    power = LENGTH_POWERS.get(kind, 0)
    return metres_per_unit ** power if power else 1.0


def readable_units(units: str) -> tuple[str, float]:
    """The unit to print lengths in, and the factor from ``units`` to it: millimetres for
    inputs in m or cm (a 25 mm semi-axis reads 24.9, not 0.02), the input's own otherwise."""
    if units in ("m", "cm"):
        return "mm", unit_scale(units) / unit_scale("mm")
    return units, 1.0


def unit_label(kind: str, units: str) -> str:
    """How a quantity of ``kind`` reads in ``units``: ``"mm^2"``, ``"1/mm"``, ``"N"``."""
    power = LENGTH_POWERS.get(kind)
    if power is None:
        return kind
    if power == 1:
        return units
    if power == -1:
        return f"1/{units}"
    return f"{units}^{power}"


def quantity(kind: str = "1", default: Any = dataclasses.MISSING, *,
             default_factory: Any = dataclasses.MISSING, serialize: bool = True, doc: str = "",
             **metadata: Any) -> Any:
    """A dataclass field that declares its quantity's kind (see the module docstring).

    ``serialize=False`` keeps the field out of plain-data views (JSON, table rows): large
    arrays for figures, or objects that only live in memory.
    """
    meta = {"unit": kind, "serialize": serialize, "doc": doc, **metadata}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def unit_of(field: dataclasses.Field) -> str:
    """The kind a field declares (``"1"`` when it declares none)."""
    return field.metadata.get("unit", "1")
