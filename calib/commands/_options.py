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


def rig_overrides(items: list[str]) -> dict[str, str]:
    """``--set PATH=VALUE`` items as {path: value text}: the value keeps its unit, and a bare number is
    accepted only for a dimensionless path (the rig's loader converts and checks each one)."""
    out = {}
    for item in items:
        path, sep, value = item.partition("=")
        if not sep or not path.strip() or not value.strip():
            raise InputError("--set", "must be PATH=VALUE", item, 'write e.g. --set bushing.B3.k.z="900 N/mm"')
        out[path.strip()] = value.strip().strip("'\"")
    return out


def output_path(path, element: str, kind: str = "folder"):
    """Refuse, before any work, an output ``path`` that cannot be created (see :mod:`core.outputs`)."""
    from core.outputs import check_output_path

    if path is not None:
        check_output_path(path, element, kind)
    return path


def positive_quantity(text, unit: str, element: str) -> float:
    """:func:`quantity` that must be > 0 (checked before the unit is suggested, so the fix is valid)."""
    try:
        bare = float(text)
    except (TypeError, ValueError):
        bare = None
    if bare is not None and not bare > 0:
        raise InputError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"')
    value = quantity(text, unit, element)
    if not value > 0:
        raise InputError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"')
    return value
