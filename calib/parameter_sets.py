"""Parameter sets as files: a calibration's result the engineer can read, keep, edit and hand to any
command (``--parameters FILE|STUDY`` on ``modes``, ``simulate``, ``data generate``, ``compare``,
``sensitivity``).

File format (every number with its unit; written in the display units, :mod:`calib.display`)::

    [parameter_set]
    name = "rig_4mms_8bar"
    source = "calib study export rig_4mms_8bar"     # free strings: provenance
    model = "rig"
    rig = "thesis"               # rig models: the rig file ...
    bushings = "nominal"         # ... and the bushing set every path not listed keeps

    [parameters]
    "bushing.B1.k.x" = "4949.35 N/mm"
    "friction.mu_s" = 0.3412

A reference that is not a ``.toml`` file is the name of a stored study: its best trial.
"""
from __future__ import annotations

import datetime
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from calib.display import DisplayUnits, display_units
from core.errors import InputError
from core.tomlsource import check_keys, read_toml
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


def study_parameter_set(name: str, url: str | None = None) -> ParameterSet:
    """The best trial of stored study ``name`` as a parameter set (its free and tied paths), with the
    model, rig file and bushing set of its study file as provenance."""
    from calib.storage import best_trial
    from calib.stored import stored_optimum

    opt = stored_optimum(name, url)
    model = tomllib.loads(opt.spec.text).get("model", {})
    info = {"source": f"calib study export {name}", "study": name, "study_file": opt.spec.path,
            "model": opt.spec.model_name}
    if opt.spec.model_name == "rig":
        info["rig"] = str(model.get("options", {}).get("rig", "thesis"))
        info["bushings"] = str(model.get("parameter_set", "nominal"))
    best = best_trial(opt.study)
    info["best_trial"] = str(best.number)
    info["best_cost"] = f"{sum(best.values):.6g}"
    return ParameterSet(name, dict(opt.values), f"study '{name}'", info)


def resolve_parameter_set(ref: str, unit_of: Callable[[str], str], url: str | None = None) -> ParameterSet:
    """``ref``: a parameter-set file, or the name of a stored study (in ``url``)."""
    if is_file_reference(ref):
        return read_parameter_set(ref, unit_of)
    pset = study_parameter_set(ref, url)
    for path in pset.values:
        unit_of(path)     # the study's paths must exist here too
    return pset


def _toml_string(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def parameter_set_text(pset: ParameterSet, units: dict, *, nominal: dict | None = None, free: set | None = None,
                       display: DisplayUnits | None = None, header: str = "") -> str:
    """The TOML text of ``pset``: ``units`` {path: SI unit}; values in ``display`` units (10 digits, so a
    read-back is exact to 1e-10); a comment per line with the nominal value and free/tied, when given."""
    display = display or display_units()
    lines = [f"# {line}".rstrip() for line in header.splitlines()] + (["#"] if header else [])
    lines += ["[parameter_set]", f"name = {_toml_string(pset.name)}"]
    lines += [f"{k} = {_toml_string(v)}" for k, v in pset.info.items() if k != "name"]
    lines += ["", "[parameters]"]
    width = max([len(p) + 2 for p in pset.values] + [10])
    for path, v in pset.values.items():
        unit = units[path]
        shown = display.unit(unit)
        value = f"{display.value(v, unit):.10g}"
        entry = _toml_string(f"{value} {shown}") if shown else value
        comment = []
        if free is not None:
            comment.append("free" if path in free else "tied")
        if nominal is not None and path in nominal:
            comment.append(f"nominal {display.text(nominal[path], unit, 6)}")
        lines.append(f"{_toml_string(path):{width}s} = {entry}" + (f"    # {', '.join(comment)}" if comment else ""))
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class ExportedSet:
    """What ``calib study export`` wrote: the file ``path`` and the ``parameter_set``; ``rows``: one
    JSON-ready row per parameter {path, unit_si, value_si, nominal_si, free, value}."""

    path: str
    parameter_set: ParameterSet
    rows: list

    def to_dict(self) -> dict:
        return {"file": self.path, "name": self.parameter_set.name, "info": self.parameter_set.info,
                "parameters": self.rows}


def export_study(name: str, url: str | None, out) -> ExportedSet:
    """Write the best trial of study ``name`` to the parameter-set file ``out`` (folders created)."""
    from calib.stored import stored_optimum

    pset = study_parameter_set(name, url)
    opt = stored_optimum(name, url)
    catalog = opt.spec.problem.model.parameters
    space = opt.spec.problem.space
    units = {p: catalog[p].unit for p in pset.values}
    nominal = space.nominal()
    free = set(space.paths)
    info = {**pset.info, "exported": datetime.datetime.now().isoformat(timespec="seconds")}
    pset = ParameterSet(pset.name, pset.values, pset.origin, info)
    header = (f"Calibrated parameters of study '{name}' (best trial {info['best_trial']}, chi-square cost "
              f"{info['best_cost']}).\nUse with --parameters FILE on calib modes, simulate, data generate, compare "
              "and sensitivity.\nPaths not listed keep the values of the rig file's bushing set named below.")
    out = Path(out)
    if out.suffix.lower() != ".toml":
        raise InputError("--out", "must be a .toml file", str(out), "write e.g. --out calibrated.toml")
    out.parent.mkdir(parents=True, exist_ok=True)
    display = display_units()
    out.write_text(parameter_set_text(pset, units, nominal=nominal, free=free, display=display, header=header),
                   encoding="utf-8")
    rows = [{"path": p, "unit_si": units[p], "value_si": v, "nominal_si": nominal.get(p), "free": p in free,
             "value": display.text(v, units[p], 6)} for p, v in pset.values.items()]
    return ExportedSet(str(out), pset, rows)
