"""Values given on the command line, shared by the commands: quantities with units and
``--set PATH=VALUE`` rig parameter overrides."""
from __future__ import annotations

from core.errors import InputError
from core.units import to_si


def quantity(text, unit: str, element: str) -> float:
    """A quantity from the command line: '8 bar', '8bar' or a bare number in ``unit`` (SI)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return to_si(text, unit, element=element)


def rig_overrides(items: list[str]) -> dict[str, float | str]:
    """``--set PATH=VALUE`` items as {path: value}: a bare number is SI, text keeps its unit."""
    out = {}
    for item in items:
        path, sep, value = item.partition("=")
        if not sep or not path.strip() or not value.strip():
            raise InputError("--set", "must be PATH=VALUE", item, 'write e.g. --set bushing.B3.k.z="900 N/mm"')
        value = value.strip().strip("'\"")
        try:
            out[path.strip()] = float(value)
        except ValueError:
            out[path.strip()] = value
    return out
