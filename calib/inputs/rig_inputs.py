"""The values a rig command runs with: a rig file, its bushing set, a parameter set
(``--parameters FILE|STUDY``) and ``--set PATH=VALUE`` overrides on top, every one echoed.

The six selectors (rig, bushings, parameters, overrides, si, storage) travel together as one
:class:`RigSelection`, built once from the command line (:func:`calib.commands._options.rig_selection`)
and handed to the tasks (``calib simulate``, ``calib data generate``, ``calib modes``, ``calib
diagnose``), which resolve it with :func:`rig_inputs`.

A ``--set`` value for a path with a unit must carry its unit (``--set bushing.B4.k.y="600 N/mm"``): a
bare number for a dimensional path is refused (an ADAMS user means N/mm, SI means N/m, 1000x apart),
unless the caller says bare numbers are SI (``--si``). Dimensionless paths (``friction.mu_s``) take
bare numbers.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from calib.common.baseline import BASELINE
from calib.present.display import display_units
from core.errors import InputError


@dataclass(frozen=True)
class RigSelection:
    """Which rig values a command runs with, as given (nothing loaded yet).

    rig : rig TOML path or packaged rig name; bushings : bushing set (None: the parameter set's, else
    the command's default); parameters : a parameter-set file or the name of a stored study (its best
    trial), or None; overrides : {path: SI float or quantity string} from ``--set``, applied after the
    parameter set; si : a bare number of a dimensional ``--set`` path is SI (else it is refused);
    storage : URL of the storage holding a study named by ``parameters``.
    """

    rig: str = BASELINE.rig
    bushings: str | None = None
    parameters: str | None = None
    overrides: dict = field(default_factory=dict)
    si: bool = False
    storage: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "overrides", dict(self.overrides or {}))   # a copy: the record does not change


@dataclass(frozen=True)
class RigInputs:
    """``spec``: the loaded rig (its bushing set chosen); ``values`` {path: SI} to compile with;
    ``applied``: one JSON-ready row per applied value {path, origin, value_si, unit_si, was_si, value_text,
    was_text} (the texts in the engineer's units);
    ``parameter_set``: the name of the set applied, or None."""

    spec: object
    values: dict
    applied: tuple
    parameter_set: str | None = None

    def echo(self) -> list[str]:
        """One line per applied value: ``--set bushing.B4.k.y = 600 N/mm (rig file: 1080 N/mm)``."""
        return [f"{r['origin']}: {r['path']} = {r['value_text']} (rig file: {r['was_text']})" for r in self.applied]


def rig_inputs(selection: RigSelection, *, default_bushings: str = "nominal") -> RigInputs:
    """Load the rig of ``selection`` and collect the values to run it with: its bushing set (None:
    the parameter set's, if it names one, else ``default_bushings``), the parameter set, then the
    overrides (:class:`RigSelection`)."""
    from calib.study.parameter_sets import is_file_reference, parameter_set_info, read_parameter_set
    from calib.study.stored import study_parameter_set
    from model.rig.spec.load import load_rig
    from model.rig.spec.params import get_parameter

    rig, bushings, parameters, overrides = selection.rig, selection.bushings, selection.parameters, selection.overrides
    si, storage = selection.si, selection.storage

    pset = None
    if parameters is not None and not is_file_reference(parameters):
        pset = study_parameter_set(parameters, storage)
        if pset.info.get("model") != "rig":
            raise InputError(f"--parameters {parameters}", "must be a rig study or a parameter-set file",
                             pset.info.get("model"), "name a study of the rig model, or a .toml file")
    chosen = bushings or (pset.bushings if pset else None)
    if chosen is None and parameters is not None and pset is None:
        chosen = parameter_set_info(parameters).get("bushings")
    spec = load_rig(rig, chosen or default_bushings)
    if parameters is not None and pset is None:
        pset = read_parameter_set(parameters, lambda path: get_parameter(spec, path)[1])
    display = display_units()
    values, rows = {}, []

    def record(path, value_si, origin):
        was, unit = get_parameter(spec, path)
        values[path] = value_si
        rows.append({"path": path, "origin": origin, "value_si": value_si, "unit_si": unit, "was_si": was,
                     "value_text": display.text(value_si, unit, 6), "was_text": display.text(was, unit, 6)})

    if pset is not None:
        for path, v in pset.values.items():
            if path.startswith("effect."):
                continue   # an effect's parameters belong to the study's model, not to the rig file
            get_parameter(spec, path)
            record(path, v, f"parameters {pset.origin}")
    for path, raw in (overrides or {}).items():
        _, unit = get_parameter(spec, path)
        record(path, override_si(path, raw, unit, si), "--set")
    return RigInputs(spec, values, tuple(rows), None if pset is None else pset.name)


def override_si(path: str, raw, unit: str, si: bool) -> float:
    """The SI value of one ``--set`` item (``raw``: a float or a quantity string) for a path in SI ``unit``."""
    from calib.inputs.quantity_options import option_quantity

    if path == "contact_law.tangential_stiffness" and raw == "rigid":
        return float("inf")
    return option_quantity(raw, unit or "dimensionless", f"--set {path}", si=si)
