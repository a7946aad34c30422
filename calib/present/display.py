"""Display units: how a number is shown to a person. SI inside and in every ``--json`` document;
tables, reports, exported parameter sets and messages in the engineer's units.

The default table follows the rig file's convention (model/rigs/thesis_rig.toml, and ADAMS's
mm-N-s-deg units the thesis's tables use): bushing stiffness N/mm, damping N*s/mm, rotational
stiffness N*mm/deg, the contact law's k in N/mm^2, speeds mm/s, lengths mm. A quantity whose SI unit
is not in the table is shown in SI.

Override with ``CALIB_DISPLAY_UNITS``: ``si`` (everything in SI), or comma-separated
``SI=DISPLAY`` pairs over the default, e.g. ``CALIB_DISPLAY_UNITS="N*m/rad=N*mm/rad,m/s=m/s"``.
"""
from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from types import MappingProxyType

from core.errors import InputError
from core.units import conversion_factor

# SI unit (as the models name it) -> display unit
ENGINEERING = MappingProxyType({
    "N/m": "N/mm", "N*s/m": "N*s/mm", "N*m/rad": "N*mm/deg", "N*m*s/rad": "N*mm*s/deg",
    "N/m^2": "N/mm^2", "m/s": "mm/s", "m": "mm", "kg*m^2": "kg*mm^2",
})
_DIMENSIONLESS = ("", "-", "dimensionless")
ENV = "CALIB_DISPLAY_UNITS"


@functools.cache
def _factor(si: str, shown: str) -> float:
    return conversion_factor(si, shown)


@dataclass(frozen=True)
class DisplayUnits:
    """``table``: {SI unit: display unit}. :meth:`unit`, :meth:`value` and :meth:`text` of a value in SI."""

    table: MappingProxyType

    def unit(self, si_unit: str) -> str:
        """The display unit of ``si_unit`` ("" for a dimensionless quantity)."""
        if si_unit in _DIMENSIONLESS:
            return ""
        return self.table.get(si_unit, si_unit)

    def value(self, value_si, si_unit: str):
        """``value_si`` (a float, or None) in the display unit of ``si_unit``."""
        if value_si is None or si_unit in _DIMENSIONLESS:
            return value_si
        shown = self.unit(si_unit)
        return value_si if shown == si_unit else value_si * _factor(si_unit, shown)

    def text(self, value_si, si_unit: str, digits: int = 5) -> str:
        """``"4949.4 N/mm"``; ``"-"`` for None or NaN, ``"inf"`` kept as a word."""
        v = self.value(value_si, si_unit)
        if v is None or (isinstance(v, float) and math.isnan(v)):
            return "-"
        shown = self.unit(si_unit)
        return f"{v:.{digits}g} {shown}".rstrip()


def display_units(spec: str | None = None) -> DisplayUnits:
    """The display units in force: ``spec`` (or ``$CALIB_DISPLAY_UNITS``) over the default table.

    Raises
    ------
    InputError
        a pair that is not ``SI=DISPLAY`` or whose units do not convert.
    """
    spec = os.environ.get(ENV, "") if spec is None else spec
    spec = spec.strip()
    if spec.lower() == "si":
        return DisplayUnits(MappingProxyType({}))
    table = dict(ENGINEERING)
    for item in filter(None, (s.strip() for s in spec.split(","))):
        si, sep, shown = (s.strip() for s in item.partition("="))
        if not sep or not si or not shown:
            raise InputError(ENV, "must be 'si' or comma-separated SI=DISPLAY pairs", item,
                             'write e.g. CALIB_DISPLAY_UNITS="N*m/rad=N*mm/rad"')
        try:
            _factor(si, shown)
        except Exception:
            raise InputError(ENV, f"'{si}' must convert to '{shown}'", item,
                             "pair an SI unit with a unit of the same dimension") from None
        table[si] = shown
    return DisplayUnits(MappingProxyType(table))
