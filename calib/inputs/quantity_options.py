"""A quantity given on the command line (an option such as ``--pressure``, or a ``--set`` value): one rule.

A value carries its unit (``--pressure "8 bar"``, ``--speed 4mm/s``, ``--set bushing.B4.k.y="600 N/mm"``)
and is converted to SI. A bare number is refused where it can be misread: ``--pressure 8`` read in
SI is 8 Pa, ``--speed 4`` is 4 m/s, a bushing's ``600`` is 600 N/m, each a factor 1e3-1e5 from what
an engineer means (bar, mm/s, N/mm). The exceptions are:

- dimensionless quantities (``friction.mu_s=0.3``);
- quantities whose engineer's unit is the SI unit (Hz, s, kg, N: :func:`written_unit` is ``unit``),
  so ``--freq 25`` and ``--t-start 4`` cannot be misread;
- ``--si`` on the commands that have it: the caller says bare numbers are SI.
"""
from __future__ import annotations

import math

from core.errors import InputError

# the unit an engineer writes a quantity in, where the default display table (calib.present.display.ENGINEERING)
# has no entry: brake pressure in bar (the rig file's chamber, the thesis's 8 bar), angles in degrees
_WRITTEN = {"Pa": "bar", "rad": "deg"}


def _bare_number(text) -> float | None:
    if isinstance(text, bool):
        return None
    if isinstance(text, (int, float)):
        return float(text)
    try:
        return float(str(text).strip().strip("'\""))
    except ValueError:
        return None


def written_unit(unit: str) -> str:
    """The unit engineers write a quantity of SI ``unit`` in: the default display table's (the rig file's
    convention, not ``$CALIB_DISPLAY_UNITS``: what a bare number means must not depend on how results are
    shown), bar for Pa, deg for rad."""
    from calib.present.display import ENGINEERING

    return _WRITTEN.get(unit) or ENGINEERING.get(unit, unit)


def option_quantity(text, unit: str, element: str, *, si: bool | None = None, positive: bool = False) -> float:
    """The SI value of ``text`` given for ``element`` (an option or ``--set PATH``), a quantity in SI ``unit``.

    Parameters
    ----------
    text : "8 bar", "8bar", a quantity string, or a bare number (see the module docstring)
    unit : SI unit of the quantity ("Pa", "m/s", "N/m", "" or "dimensionless")
    element : what the message names ("--pressure", "--set bushing.B4.k.y")
    si : True: a bare number is SI (``--si`` given); False: ``--si`` exists but was not given;
        None: the command has no ``--si``
    positive : the value must be > 0 (checked before a unit is suggested, so the fix is valid)

    Raises
    ------
    InputError
        a bare number that could be misread, a unit of the wrong dimension, a non-positive value.
    """
    from core.units import registry, to_si

    dimensionless = unit in ("", "-", "dimensionless") or registry().parse_units(unit).dimensionless
    bare = _bare_number(text)
    if bare is not None and not math.isfinite(bare):
        raise InputError(element, "must be a finite quantity (no nan or inf)", text,
                         f'write it as "<number> {written_unit(unit)}" with a finite number')
    if bare is not None and positive and not bare > 0:
        raise InputError(element, f"must be > 0 {unit}".rstrip(), text, f'give a positive value, e.g. "1 {written_unit(unit)}"')
    if bare is not None and not (dimensionless or si or written_unit(unit) == unit):
        shown = written_unit(unit)
        if element.startswith("--set "):
            write = f'write --set {element.split(" ")[-1]}="{bare:g} {shown}"'
        elif element.startswith("--"):
            write = f'write {element} "{bare:g} {shown}"'
        else:
            write = f'write it as "{bare:g} {shown}"'
        also = f", or add --si if {bare:g} is in {unit}" if si is not None else ""
        raise InputError(element, f"needs a unit (it is a quantity in {unit}: a bare number is read as {bare:g} {unit}, "
                         f"not {shown})", text, write + also)
    if bare is not None:
        value = bare
    else:
        value = to_si(text, unit or "dimensionless", element=element)
    if positive and not value > 0:
        raise InputError(element, f"must be > 0 {unit}".rstrip(), text, f'give a positive value, e.g. "1 {written_unit(unit)}"')
    return value
