"""Units at the boundary: every number a person edits carries its unit, parsed by pint.

Inside the code everything is SI (m, kg, s, N, rad, Pa). ``to_si("5000 N/mm", "N/m")`` returns
5.0e6; a wrong dimension or a missing unit raises :class:`~core.errors.UnitError` naming the
element.
"""
from __future__ import annotations

import functools
import math

import pint

from core.errors import UnitError


@functools.cache
def registry() -> pint.UnitRegistry:
    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


def to_si(text: str | float | int, unit: str, element: str = "value", source: str | None = None,
          allow_bare: bool = False, positive: bool = False) -> float:
    """Parse ``text`` (e.g. ``"63.8 N/mm"``) and return its magnitude in the SI ``unit``.

    Parameters
    ----------
    text : quantity string, or a bare number when ``allow_bare`` (dimensionless values)
    unit : SI unit the caller wants, e.g. ``"N/m"``; its dimension is the rule
    element : name of what is parsed, used in error messages
    positive : the value must be > 0 (checked before a missing unit is suggested, so the fix is valid)
    """
    value = _to_si(text, unit, element, source, allow_bare, positive)
    if positive and not value > 0:
        raise UnitError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"', source)
    return value


def _to_si(text, unit, element, source, allow_bare, positive) -> float:
    ureg = registry()
    if isinstance(text, bool):
        raise UnitError(element, f"must be a quantity in {unit}", text, f'write it as "<number> {unit}"', source)
    if isinstance(text, (int, float)):
        if not math.isfinite(text):
            raise UnitError(element, "must be a finite number", text, "give a finite value", source)
        if allow_bare or ureg.parse_units(unit).dimensionless:
            return float(text)
        if positive and not text > 0:
            raise UnitError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"', source)
        raise UnitError(element, f"needs a unit compatible with {unit}", text,
                        f'write it as "{text} {unit}"', source)
    try:
        q = ureg.Quantity(str(text).strip())
    except Exception:
        raise UnitError(element, f"must be a quantity in {unit}", text,
                        f'write it as "<number> {unit}"', source) from None
    if not isinstance(q, pint.Quantity):
        q = ureg.Quantity(q)
    if q.dimensionless and not ureg.parse_units(unit).dimensionless:
        if positive and not q.magnitude > 0:
            raise UnitError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"', source)
        raise UnitError(element, f"needs a unit compatible with {unit}", text,
                        f'write it as "{q.magnitude} {unit}"', source)
    try:
        value = float(q.to(unit).magnitude)
    except pint.DimensionalityError:
        raise UnitError(element, f"unit must be compatible with {unit}", text,
                        f"give it in {unit} or an equivalent unit", source) from None
    except (TypeError, ValueError):   # a magnitude that is not a number (e.g. a complex or a list)
        raise UnitError(element, f"must be a quantity in {unit}", text, f'write it as "<number> {unit}"',
                        source) from None
    if not math.isfinite(value):
        raise UnitError(element, "must be a finite quantity (no nan or inf)", text,
                        f'write it as "<number> {unit}" with a finite number', source)
    return value
