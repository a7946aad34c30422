"""What a study run reached, as the terminal and ``--json`` show it: the one presenter of ``calib study
run``, ``resume`` and ``worker``.

It leads, as the report does, with the targets (met or not: the model's value at the best trial, the
target, the distance in the target's standard deviations) and the parameter changes (nominal ->
calibrated, the ratio, a bound reached), then the optimizer's account. Values are shown in the
engineer's units (:mod:`calib.present.display`); the JSON document stays SI (README, "JSON output").
No model is evaluated here: everything comes from the result and the study's problem.
"""
from __future__ import annotations

from dataclasses import dataclass

from calib.present.display import DisplayUnits

MET_SD = 1.0   # a target is met when the model is within one of its standard deviations


def at_bounds(problem, values: dict, tol: float = 1e-3) -> dict:
    """{free path: "lower" | "upper"} of the parameters within ``tol`` of the range (internal units) of a bound."""
    out = {}
    for p in problem.space.parameters:
        u, lo, hi = p.to_internal(values[p.path]), p.to_internal(p.lower), p.to_internal(p.upper)
        if u <= lo + tol * (hi - lo):
            out[p.path] = "lower"
        elif u >= hi - tol * (hi - lo):
            out[p.path] = "upper"
    return out


@dataclass(frozen=True)
class RunSummary:
    """``targets``: one row per target {name, feature, unit_si, target_si, sigma_si, weight, model_si (None: no
    completed trial), distance_sd, met (None: not fitted or no value)}; ``parameters``: one row per free and
    tied path {path, unit_si, kind ("free" | "tied"), leader, nominal_si, calibrated_si, ratio, at_bound}."""

    targets: tuple
    parameters: tuple

    @property
    def n_fitted(self) -> int:
        return sum(1 for t in self.targets if t["weight"] > 0)

    @property
    def n_met(self) -> int:
        return sum(1 for t in self.targets if t["met"])


def run_summary(problem, result) -> RunSummary:
    """The targets and parameter changes of ``result`` (a :class:`~calib.optimize.CalibrationResult`) of ``problem``."""
    t = problem.targets
    features = result.best_features or {}
    targets = []
    for name, feature, unit, y, s, w in zip(t.names, t.features, t.units, t.values, t.sigmas, t.weights):
        f = features.get(feature)
        d = None if f is None else (f - y) / s
        targets.append({"name": name, "feature": feature, "unit_si": _unit(unit), "target_si": y, "sigma_si": s,
                        "weight": w, "model_si": f, "distance_sd": d,
                        "met": None if d is None or w == 0 else abs(d) <= MET_SD})
    values = result.best_values or {}
    space = problem.space
    nominal = space.nominal()
    bounds = at_bounds(problem, values) if values else {}
    units = {p.path: p.unit for p in space.parameters}
    rows = []
    for path in space.all_paths:
        leader = space.ties.get(path)
        unit = units[leader or path]
        nom, cal = nominal[path], values.get(path)
        rows.append({"path": path, "unit_si": _unit(unit), "kind": "tied" if leader else "free", "leader": leader,
                     "nominal_si": nom, "calibrated_si": cal,
                     "ratio": None if cal is None or not nom else cal / nom, "at_bound": bounds.get(path)})
    return RunSummary(tuple(targets), tuple(rows))


def _unit(unit: str) -> str:
    return "" if unit in ("", "-", "dimensionless") else unit


def result_document(study_row: dict, result, summary: RunSummary) -> dict:
    """The ``--json`` document of a run: the result in SI with the units beside it, the targets and the
    parameter rows, and the study's stored summary (:func:`calib.study.storage.summary`)."""
    units = {r["path"]: r["unit_si"] for r in summary.parameters}
    return {"study": study_row, "status": result.status, "method": result.method, "message": result.message,
            "targets": list(summary.targets), "parameters": list(summary.parameters),
            "n_targets_fitted": summary.n_fitted, "n_targets_met": summary.n_met,
            "best_cost": result.best_cost, "best_values_si": dict(result.best_values), "units_si": units,
            "best_features_si": dict(result.best_features),
            "feature_units_si": {r["feature"]: r["unit_si"] for r in summary.targets},
            "best_residuals": list(result.best_residuals),
            "best_x_internal": list(result.best_x), "n_evaluations_run": result.n_evaluations_run,
            "n_evaluations_total": result.n_evaluations_total, "n_failed_total": result.n_failed_total,
            "regularization": result.regularization, "jacobian": result.jacobian,
            "pareto_front": [{"values_si": p["values"], "group_costs": p["group_costs"]} for p in result.pareto_front]}


def _table(rows: list[list[str]], right: set) -> list[str]:
    widths = [max(len(r[j]) for r in rows) for j in range(len(rows[0]))]
    return ["  " + "  ".join(c.rjust(w) if j in right else c.ljust(w) for j, (c, w) in enumerate(zip(r, widths))).rstrip()
            for r in rows]


def targets_lines(summary: RunSummary, display: DisplayUnits) -> list[str]:
    """The targets table: model value, target, sd, distance, met? (engineer's units)."""
    rows = [["target", "model", "target", "1 sd", "distance", "met?"]]
    for r in summary.targets:
        met = "reported, not fitted" if r["weight"] == 0 else "-" if r["met"] is None else "yes" if r["met"] else "NO"
        rows.append([r["name"], display.text(r["model_si"], r["unit_si"]), display.text(r["target_si"], r["unit_si"]),
                     display.text(r["sigma_si"], r["unit_si"], 3),
                     "-" if r["distance_sd"] is None else f"{r['distance_sd']:+.2f} sd", met])
    return _table(rows, {1, 2, 3, 4})


def parameter_lines(summary: RunSummary, display: DisplayUnits) -> list[str]:
    """Nominal -> calibrated per free parameter, the ratio and a bound reached; tied paths name their leader."""
    rows = [["parameter", "nominal", "", "calibrated", "ratio", ""]]
    for r in summary.parameters:
        if r["kind"] == "tied":
            rows.append([r["path"], "", "", f"= {r['leader']}", "", "(tied)"])
            continue
        ratio = "-" if r["ratio"] is None else f"x{r['ratio']:.3f}"
        rows.append([r["path"], display.text(r["nominal_si"], r["unit_si"]), "->",
                     display.text(r["calibrated_si"], r["unit_si"]), ratio,
                     f"at its {r['at_bound']} bound" if r["at_bound"] else ""])
    return _table(rows, {1, 3, 4})


def run_text(study_name: str, result, summary: RunSummary, display: DisplayUnits, *, details: list[str],
             next_steps: list[str]) -> str:
    """The terminal output of a run: the targets, the parameter changes, then ``details`` (the optimizer's
    account, storage) and ``next_steps`` (commands to run)."""
    head = (f"study {study_name}: {summary.n_met} of {summary.n_fitted} fitted targets met within {MET_SD:g} sd "
            f"({result.status}, {result.method}; {result.n_evaluations_total} evaluations, "
            f"{result.n_evaluations_run} this run, {result.n_failed_total} failed)")
    lines = [head] + targets_lines(summary, display)
    lines.append("parameters (nominal -> calibrated" + ("" if display.table else ", SI") + "):")
    lines += parameter_lines(summary, display)
    lines += details
    lines += [f"next: {' ; '.join(next_steps)}"] if next_steps else []
    return "\n".join(lines)
