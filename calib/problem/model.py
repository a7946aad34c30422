"""The calibration-model protocol and the check of a study's ``model.options`` (see :mod:`calib.models`)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from calib.problem.parameters import ParameterSpace
from core.errors import InputError
from core.units import to_si


@runtime_checkable
class CalibrationModel(Protocol):
    name: str

    @property
    def parameters(self) -> ParameterSpace: ...

    @property
    def features(self) -> dict[str, str]: ...

    def evaluate(self, values: dict[str, float]) -> dict[str, float]: ...


@dataclass(frozen=True)
class FeatureJacobian:
    """What a model's optional ``feature_jacobian(values, directions, features)`` hook returns.

    derivatives : {feature: {direction: d feature / d t}} (feature SI unit per unit t of the
    direction) for the features the model differentiates; a feature left out is one it cannot
    (the caller differences it); methods : {feature: how its derivatives were obtained}, e.g.
    ``"exact: ..."`` or ``"central differences ..."``.
    """

    derivatives: dict
    methods: dict = field(default_factory=dict)


def parse_options(model_name: str, options: dict, units: dict) -> dict:
    """Check a study's ``model.options`` against ``units`` and return the checked values.

    ``units`` maps each option to its SI unit (a quantity, returned in SI), ``bool`` (true/false), a
    tuple of allowed strings, or None (left to the caller, not returned)."""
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
