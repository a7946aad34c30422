"""Calibrated vs nominal (and any other parameter set) for every parameter of the model.

A parameter-set file gives further columns::

    [parameter_set]
    name = "thesis_table_6_2"
    [parameters]
    k1 = "2.1e6 N/m"          # units checked against the model's (N/mm vs N/m, N s/mm, N/rad ...)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from calib.problem.objective import Problem
from core.errors import EvaluationFailure, InputError


@dataclass(frozen=True)
class Comparison:
    """``parameters``: one row per model path {path, unit, nominal, calibrated, ratio, change_percent,
    free, tied, placeholder (why, or None), <label>: value, <label>_ratio, <label>_change_percent (against
    nominal)}, free and tied paths first; ``targets``: one row per target {name, feature, unit, target,
    uncertainty, weight, value_<set>, residual_<set>, met_<set>} for sets nominal, calibrated and every
    further label (met: |residual| <= 1 sigma; None when the set failed)."""

    labels: tuple
    parameters: list
    targets: list

    def to_dict(self) -> dict:
        """JSON (SI): the rows with their SI unit under ``unit_si`` (the one JSON convention, README)."""
        def row(r):
            return {("unit_si" if k == "unit" else k): v for k, v in r.items()}
        return {"sets": list(self.labels), "parameters": [row(r) for r in self.parameters],
                "targets": [row(r) for r in self.targets]}


def model_unit(model):
    """``unit_of(path)`` for :func:`calib.study.parameter_sets.read_parameter_set`: the SI unit of a path of
    ``model``; a path it does not have is an :class:`InputError` listing the paths."""
    catalog = model.parameters

    def unit_of(path: str) -> str:
        if path not in catalog.paths:
            raise InputError(f"parameter '{path}'", f"must be a path of model '{model.name}'", path,
                             f"use one of {list(catalog.paths)}")
        return catalog[path].unit
    return unit_of


def load_parameter_set(path, model) -> tuple[str, dict]:
    """Read a parameter-set TOML into ``(name, {path: SI value})``, units checked per line."""
    from calib.study.parameter_sets import read_parameter_set

    pset = read_parameter_set(path, model_unit(model))
    return pset.name, pset.values


def compare(problem: Problem, calibrated: dict, others: dict | None = None) -> Comparison:
    """Compare ``calibrated`` ({path: SI}) with nominal and ``others`` ({label: {path: SI}})."""
    others = dict(others or {})
    catalog = problem.model.parameters
    # the study's nominal (a study may move the start of a free parameter away from the model's)
    nominal = {**catalog.nominal(), **problem.space.nominal()}
    sets = {"nominal": problem.space.nominal(), "calibrated": dict(calibrated)}
    sets.update(others)
    rows = []
    free = set(problem.space.paths)
    tied = set(problem.space.ties)
    placeholders = getattr(problem.model, "placeholders", dict)()
    order = sorted(catalog.parameters, key=lambda p: 0 if p.path in free else 1 if p.path in tied else 2)
    for p in order:
        nom = nominal[p.path]
        cal = calibrated.get(p.path, nom)
        row = {"path": p.path, "unit": p.unit, "free": p.path in free, "tied": p.path in tied,
               "placeholder": placeholders.get(p.path), "nominal": nom, "calibrated": cal,
               "ratio": cal / nom if nom else math.nan, "change_percent": 100 * (cal - nom) / nom if nom else math.nan}
        for label, values in others.items():
            v = values.get(p.path, nom)
            row[label] = v
            row[f"{label}_ratio"] = v / nom if nom else math.nan
            row[f"{label}_change_percent"] = 100 * (v - nom) / nom if nom else math.nan
        rows.append(row)
    t = problem.targets
    target_rows = [{"name": n, "feature": f, "unit": u, "target": y, "uncertainty": s, "weight": w}
                   for n, f, u, y, s, w in zip(t.names, t.features, t.units, t.values, t.sigmas, t.weights)]
    for label, values in sets.items():
        try:
            features, failure = problem.model.evaluate(dict(values)), None
        except EvaluationFailure as exc:
            features, failure = {}, exc.reason
        for row in target_rows:
            value = features.get(row["feature"])
            row[f"value_{label}"] = value
            row[f"residual_{label}"] = None if value is None else (value - row["target"]) / row["uncertainty"]
            row[f"met_{label}"] = None if value is None else abs(row[f"residual_{label}"]) <= 1.0
            if failure:
                row[f"failure_{label}"] = failure
    return Comparison(tuple(sets), rows, target_rows)
