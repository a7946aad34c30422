"""Units at the boundary: every number a person edits carries its unit, parsed by pint.

Inside the code everything is SI (m, kg, s, N, rad, Pa). ``to_si("5000 N/mm", "N/m")`` returns
5.0e6; a wrong dimension or a missing unit raises :class:`~core.errors.UnitError` naming the
element.
"""
from __future__ import annotations

import functools

import pint

from core.errors import UnitError


@functools.cache
def registry() -> pint.UnitRegistry:
    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


def to_si(text: str | float | int, unit: str, element: str = "value", source: str | None = None,
          allow_bare: bool = False) -> float:
    """Parse ``text`` (e.g. ``"63.8 N/mm"``) and return its magnitude in the SI ``unit``.

    Parameters
    ----------
    text : quantity string, or a bare number when ``allow_bare`` (dimensionless values)
    unit : SI unit the caller wants, e.g. ``"N/m"``; its dimension is the rule
    element : name of what is parsed, used in error messages
    """
    ureg = registry()
    if isinstance(text, bool):
        raise UnitError(element, f"must be a quantity in {unit}", text, f'write it as "<number> {unit}"', source)
    if isinstance(text, (int, float)):
        if allow_bare or ureg.parse_units(unit).dimensionless:
            return float(text)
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
        raise UnitError(element, f"needs a unit compatible with {unit}", text,
                        f'write it as "{q.magnitude} {unit}"', source)
    try:
        return float(q.to(unit).magnitude)
    except pint.DimensionalityError:
        raise UnitError(element, f"unit must be compatible with {unit}", text,
                        f"give it in {unit} or an equivalent unit", source) from None
