"""Models the calibration service can drive, behind one protocol, found through an explicit registry.

A model is anything with named parameters that computes named features:

- ``name`` : registry key; ``parameters`` : :class:`~calib.parameters.ParameterSpace` of every path
  the model exposes (nominal values and default bounds, SI);
- ``features`` : ``{feature_name: SI unit}`` it can compute;
- ``evaluate(values) -> {feature_name: float}`` for a partial ``{path: SI value}`` (paths not given
  keep their nominal value), raising :class:`~core.errors.EvaluationFailure` when it cannot;
- optionally ``symbolic_features(values) -> {feature_name: casadi expression}`` for the features it
  can express symbolically (used by the casadi/IPOPT optimizer for exact derivatives), and
  ``mode_shapes(values) -> {state: (frequencies Hz, shapes (n_dof, n_modes), dof names)}`` (plotted
  before/after in reports), ``spectra(values) -> {channel: (frequency Hz, amplitude)}`` (spectra
  before/after in reports), ``at_nominal(values) -> model`` (the same model with its reference
  state, e.g. the mode shapes it tracks, at a study's nominal values) and ``claims()`` (claims
  about its parameters that reports check, see :mod:`calib.sensitivity.statements`).
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

from calib.parameters import ParameterSpace
from core.errors import InputError


@runtime_checkable
class CalibrationModel(Protocol):
    name: str

    @property
    def parameters(self) -> ParameterSpace: ...

    @property
    def features(self) -> dict[str, str]: ...

    def evaluate(self, values: dict[str, float]) -> dict[str, float]: ...


def parse_options(model_name: str, options: dict, units: dict) -> dict:
    """Check a study's ``model.options`` against ``units`` and return the checked values.

    ``units`` maps each option to its SI unit (a quantity, returned in SI), ``bool`` (true/false), a
    tuple of allowed strings, or None (left to the caller, not returned)."""
    from core.units import to_si

    unknown = sorted(set(options) - set(units))
    if unknown:
        raise InputError("model.options", f"the {model_name} model knows {sorted(units)}", unknown,
                         "remove the unknown option")
    out = {}
    for k, v in options.items():
        rule = units[k]
        if rule is None:
            continue
        if rule is bool:
            if not isinstance(v, bool):
                raise InputError(f"model.options.{k}", "must be true or false", v, f"write {k} = true")
            out[k] = v
        elif isinstance(rule, tuple):
            if v not in rule:
                raise InputError(f"model.options.{k}", f"must be one of {rule}", v, f'write {k} = "{rule[0]}"')
            out[k] = v
        else:
            out[k] = to_si(v, rule, element=f"model.options.{k}")
    return out


def _three_dof(parameter_set: str, options: dict):
    from calib.models.three_dof import ThreeDofModel

    return ThreeDofModel.from_parameter_set(parameter_set, options)


def _rig(parameter_set: str, options: dict):
    from calib.models.rig import RigCalibrationModel

    return RigCalibrationModel.from_parameter_set(parameter_set, options)


# name -> factory(parameter_set, options) -> CalibrationModel
MODELS = {
    "3dof": _three_dof,
    "rig": _rig,
}


def build_model(name: str, parameter_set: str = "thesis", options: dict | None = None,
                source: str | None = None) -> CalibrationModel:
    """Instantiate the registered model ``name`` with its ``parameter_set``."""
    if name not in MODELS:
        raise InputError(f"model '{name}'", f"must be one of {sorted(MODELS)}", name,
                         "choose a registered model", source)
    return MODELS[name](parameter_set, dict(options or {}))
