"""Quantities with units in YAML files (``12 in``, ``3 mm``, ``15 deg``), converted to SI."""

from __future__ import annotations

import math
import re

from .errors import InputError

__all__ = ["INCH", "LENGTH_UNITS", "ANGLE_UNITS", "parse_length", "parse_angle", "parse_quantity"]

#: One inch in metres (the thesis and the building code measure in inches).
INCH = 0.0254
LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": INCH, "ft": 12 * INCH}
ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z]*)\s*$")


def parse_quantity(value, units: dict[str, float], *, default_unit: str | None,
                   source: str | None = None, field: str | None = None) -> float:
    """Convert ``value`` (a number or ``"<number> <unit>"``) to SI using ``units``."""
    if isinstance(value, bool):
        raise InputError(f"expected a quantity, got {value!r}", source=source, field=field)
    if isinstance(value, (int, float)):
        unit, number = default_unit, float(value)
        if unit is None and number == 0.0:
            return 0.0          # zero is zero in any unit
        if unit is None:
            raise InputError(f"{value!r} has no unit; write it as e.g. '{value} "
                             f"{next(iter(units))}'", source=source, field=field)
    elif isinstance(value, str):
        m = _QUANTITY.match(value)
        if not m:
            raise InputError(f"expected '<number> <unit>', got {value!r}", source=source,
                             field=field)
        number, unit = float(m.group(1)), (m.group(2) or default_unit)
        if unit is None:
            raise InputError(f"{value!r} has no unit", source=source, field=field)
    else:
        raise InputError(f"expected a quantity, got {type(value).__name__}", source=source,
                         field=field)
    if unit not in units:
        raise InputError(f"unknown unit {unit!r}; expected one of {', '.join(units)}",
                         source=source, field=field)
    result = number * units[unit]
    if not math.isfinite(result):
        raise InputError(f"not finite: {value!r}", source=source, field=field)
    return result


def parse_length(value, *, default_unit: str | None = None, source=None, field=None) -> float:
    """Length in metres."""
    return parse_quantity(value, LENGTH_UNITS, default_unit=default_unit, source=source,
                          field=field)


def parse_angle(value, *, default_unit: str | None = None, source=None, field=None) -> float:
    """Angle in radians."""
    return parse_quantity(value, ANGLE_UNITS, default_unit=default_unit, source=source,
                          field=field)
