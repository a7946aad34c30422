"""Models the calibration service can drive, behind one protocol, found through an explicit registry.

A model is anything with named parameters that computes named features:

- ``name`` : registry key; ``parameters`` : :class:`~calib.problem.parameters.ParameterSpace` of every path
  the model exposes (nominal values and default bounds, SI);
- ``features`` : ``{feature_name: SI unit}`` it can compute;
- ``evaluate(values) -> {feature_name: float}`` for a partial ``{path: SI value}`` (paths not given
  keep their nominal value), raising :class:`~core.errors.EvaluationFailure` when it cannot;
- optionally ``symbolic_features(values) -> {feature_name: casadi expression}`` for the features it
  can express symbolically (used by the casadi/IPOPT optimizer for exact derivatives), and
  ``mode_shapes(values) -> {state: (frequencies Hz, shapes (n_dof, n_modes), dof names[, mode labels])}`` (plotted
  before/after in reports), ``spectra(values) -> {channel: (frequency Hz, amplitude)}`` (spectra
  before/after in reports), ``at_nominal(values) -> model`` (the same model with its reference
  state, e.g. the mode shapes it tracks, at a study's nominal values), ``mode_labels(values) ->
  {"reference": str, "labels": {label: decision}}`` (how its tracked modes were named, ambiguities
  included; reports state it, see :mod:`model.rig.mode_labels`) and ``claims()`` (claims
  about its parameters that reports check, see :mod:`calib.sensitivity.statements`);
- optionally ``feature_jacobian(values, directions, features) ->``
  :class:`~calib.problem.model.FeatureJacobian`: derivatives of features along parameter directions
  (``{name: {path: d value / d t}}``), each feature with how it was obtained; least_squares and the
  local sensitivity use it and difference only what it leaves out (:func:`calib.problem.objective.residual_jacobian`);
- optionally ``feature_uncertainties -> {feature: feature holding its own uncertainty}`` (e.g. the
  rate of an irregular stick-slip run and its standard error): the objective combines it with the
  target's uncertainty and charges for it (:mod:`calib.problem.objective`).
"""
from __future__ import annotations

from calib.problem.model import CalibrationModel, parse_options
from core.errors import InputError

__all__ = ["CalibrationModel", "MODELS", "build_model", "parse_options"]


def _three_dof(parameter_set: str, options: dict, effects=(), values=None):
    from calib.models.three_dof import ThreeDofModel

    if effects or values:
        raise InputError("model '3dof'", "takes no [[effect]] tables and no [model] values (the rig model does)",
                         "effects" if effects else "values", "remove them or use the rig model")
    return ThreeDofModel.from_parameter_set(parameter_set or "thesis", options)


def _rig(parameter_set: str, options: dict, effects=(), values=None):
    from calib.models.rig import RigCalibrationModel

    return RigCalibrationModel.from_parameter_set(parameter_set, options, effects, values)


# name -> factory(parameter_set, options[, effects, values]) -> CalibrationModel
MODELS = {
    "3dof": _three_dof,
    "rig": _rig,
}


def build_model(name: str, parameter_set: str | None = None, options: dict | None = None,
                source: str | None = None, effects: tuple = (), values: dict | None = None) -> CalibrationModel:
    """Instantiate the registered model ``name`` with its ``parameter_set`` (None: the model's default --
    ``thesis`` for the 3-DOF model, the baseline's bushing set for the rig, :mod:`calib.common.baseline`), with
    ``effects`` (unmodelled effects added, :mod:`model.rig.effects`) and ``values`` ({path: SI} set on
    the model before it is built), for the models that take them (the rig)."""
    if name not in MODELS:
        raise InputError(f"model '{name}'", f"must be one of {sorted(MODELS)}", name,
                         "choose a registered model", source)
    if effects or values:   # only models whose factory takes them (the rig's)
        return MODELS[name](parameter_set, dict(options or {}), tuple(effects), dict(values or {}))
    return MODELS[name](parameter_set, dict(options or {}))
