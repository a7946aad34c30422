"""Parameter sets as files: a calibration's result the engineer can read, keep, edit and hand to any
command (``--parameters FILE|STUDY`` on ``modes``, ``simulate``, ``data generate``, ``compare``,
``sensitivity``).

File format (every number with its unit; written in the display units, :mod:`calib.present.display`)::

    [parameter_set]
    name = "rig_4mms_8bar"
    source = "calib study export rig_4mms_8bar"     # free strings: provenance
    model = "rig"
    rig = "thesis"               # rig models: the rig file ...
    bushings = "nominal"         # ... and the bushing set every path not listed keeps

    [parameters]
    "bushing.B1.k.x" = "4949.35 N/mm"
    "friction.mu_s" = 0.3412

A reference that is not a ``.toml`` file is the name of a stored study: its best trial
(:func:`calib.study.stored.study_parameter_set`, :func:`calib.study.stored.resolve_parameter_set`; ``calib
study export`` is :func:`calib.study.stored.export_study`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from calib.present.display import DisplayUnits, display_units
from core.errors import InputError
from core.tomlsource import check_keys, read_toml, toml_string
from core.units import to_si


@dataclass(frozen=True)
class ParameterSet:
    """``values`` {path: SI} of a set named ``name``; ``origin``: the file or ``study 'NAME'`` it came
    from; ``info``: the strings of its ``[parameter_set]`` table (model, rig, bushings, provenance)."""

    name: str
    values: dict
    origin: str
    info: dict = field(default_factory=dict)

    @property
    def bushings(self) -> str | None:
        """The rig bushing set the values apply over, if the set names one."""
        return self.info.get("bushings")

    @property
    def rig(self) -> str | None:
        return self.info.get("rig")


def read_parameter_set(path, unit_of: Callable[[str], str]) -> ParameterSet:
    """Read a parameter-set file; ``unit_of(path)`` gives a parameter's SI unit (and raises
    :class:`InputError` for a path the model does not have). Units are checked per line."""
    data, smap = read_toml(path)
    check_keys(data, {"parameter_set", "parameters"}, {"parameters"}, f"parameter set '{path}'", smap.where())
    head = data.get("parameter_set", {})
    table = data["parameters"]
    if not isinstance(table, dict) or not isinstance(head, dict):
        raise InputError(f"parameter set '{path}'", "[parameter_set] and [parameters] must be tables", type(table).__name__,
                         'write [parameters] with "path" = "value unit" lines', smap.where("parameters"))
    values = {}
    for key, value in table.items():
        where = smap.where("parameters", key)
        try:
            unit = unit_of(key)
        except InputError as exc:
            raise InputError(f"parameter '{key}'", exc.rule, key, exc.fix, where) from None
        values[key] = to_si(value, unit or "dimensionless", element=f"parameter '{key}'", source=where)
    info = {str(k): str(v) for k, v in head.items()}
    return ParameterSet(str(head.get("name", Path(path).stem)), values, str(path), info)


def is_file_reference(ref: str) -> bool:
    """True when ``ref`` names a file (``.toml`` or existing), False for a stored study's name."""
    p = Path(ref)
    return p.suffix.lower() == ".toml" or p.is_file()


def parameter_set_info(path) -> dict:
    """The ``[parameter_set]`` table of a parameter-set file (what it names: model, rig, bushings), read
    before the file's values can be converted (their units depend on the rig it names)."""
    data, smap = read_toml(path)
    head = data.get("parameter_set", {})
    if not isinstance(head, dict):
        raise InputError(f"parameter set '{path}'", "[parameter_set] must be a table", head,
                         "write [parameter_set] with name = ...", smap.where("parameter_set"))
    return {str(k): str(v) for k, v in head.items()}


def parameter_set_text(pset: ParameterSet, units: dict, *, nominal: dict | None = None, free: set | None = None,
                       display: DisplayUnits | None = None, header: str = "") -> str:
    """The TOML text of ``pset``: ``units`` {path: SI unit}; values in ``display`` units (10 digits, so a
    read-back is exact to 1e-10); a comment per line with the nominal value and free/tied, when given."""
    display = display or display_units()
    lines = [f"# {line}".rstrip() for line in header.splitlines()] + (["#"] if header else [])
    lines += ["[parameter_set]", f"name = {toml_string(pset.name)}"]
    lines += [f"{k} = {toml_string(v)}" for k, v in pset.info.items() if k != "name"]
    lines += ["", "[parameters]"]
    width = max([len(p) + 2 for p in pset.values] + [10])
    for path, v in pset.values.items():
        unit = units[path]
        shown = display.unit(unit)
        value = f"{display.value(v, unit):.10g}"
        entry = toml_string(f"{value} {shown}") if shown else value
        comment = []
        if free is not None:
            comment.append("free" if path in free else "tied")
        if nominal is not None and path in nominal:
            comment.append(f"nominal {display.text(nominal[path], unit, 6)}")
        lines.append(f"{toml_string(path):{width}s} = {entry}" + (f"    # {', '.join(comment)}" if comment else ""))
    return "\n".join(lines) + "\n"
