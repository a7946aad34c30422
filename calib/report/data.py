"""Everything a study report shows, computed once: :func:`report_data` -> :class:`ReportData`.

The figures (:mod:`calib.report.figures`) and the renderers (:mod:`calib.report.render`) only
format this record; ``ReportData.to_dict()`` is the report's JSON file.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from optuna.trial import TrialState

from calib.compare import Comparison, compare
from calib.sensitivity import local
from calib.sensitivity.statements import check_claims, unmet_targets
from calib.storage import best_trial, summary
from core.errors import CalibError, EvaluationFailure


@dataclass(frozen=True)
class Convergence:
    """trial_numbers (n,) and costs (n,) chi-square (sum over groups) of the complete trials, in trial
    order; failed_numbers: trials that failed or were interrupted."""

    trial_numbers: tuple
    costs: tuple
    failed_numbers: tuple


@dataclass(frozen=True)
class ParetoPoints:
    """Two-objective view of a Pareto study: points (n, 2) and front (m, 2) chi-square of the groups
    ``groups[0]`` and ``groups[1]``."""

    groups: tuple
    points: np.ndarray
    front: np.ndarray


@dataclass(frozen=True)
class ReportData:
    """What the report of one stored study shows.

    progress : :func:`calib.storage.summary` of the study; last_result : the stored result of the last
    run (status, message, regularization); sensitivity : local results where they could be computed
    (nominal first); sensitivity_failures : {"nominal" | "optimum": reason}; optimum : the local result
    at the optimum or None; unmet_names : fitted targets missed by more than one uncertainty; claims :
    the model's claims checked at nominal and at the optimum (dicts with ``at``); mode_shapes :
    {label: {state: (frequencies (n,) Hz, shapes (n_dof, n) -, dof names)}} or None; spectra :
    {label: {channel: (frequency (n,) Hz, amplitude (n,) m/s^2)}} or None; spectra_note : why the
    spectra are missing, if the model has them but they failed.
    """

    study: str
    description: str
    model_name: str
    progress: dict
    last_result: dict
    calibrated: dict
    comparison: Comparison
    sensitivity: tuple
    sensitivity_failures: dict
    optimum: local.LocalResult | None
    unmet: tuple
    unmet_names: tuple
    verdict: str
    claims: tuple
    convergence: Convergence
    mode_shapes: dict | None
    spectra: dict | None
    spectra_note: str | None
    pareto: ParetoPoints | None

    def to_dict(self) -> dict:
        """The report's JSON document (``<study>.json``)."""
        return {"study": self.study, "verdict": self.verdict, "unmet_targets": [u.to_dict() for u in self.unmet],
                "claims": list(self.claims), "sensitivity": [r.to_dict() for r in self.sensitivity],
                "comparison": self.comparison.to_dict()}


def report_data(study, spec) -> ReportData:
    """Compute the report of a stored ``study`` and its :class:`~calib.study_spec.StudySpec`.

    Raises
    ------
    CalibError
        the study has no completed trial, or the sensitivity fails at nominal and at the optimum.
    """
    problem = spec.problem
    best = best_trial(study)
    if best is None:
        raise CalibError(f"study '{study.study_name}' has no completed trial to report on")
    calibrated = problem.space.expand({p: best.params[p] for p in problem.space.paths})
    points = (("nominal", problem.space.nominal()), ("optimum", calibrated))
    comparison = compare(problem, calibrated)
    sens, failures = [], {}
    for at, values in points:
        try:
            sens.append(local.analyze(problem, problem.space.as_vector(values), at=at))
        except EvaluationFailure as exc:   # e.g. an optimum on the edge where a tracked mode is lost
            sens.append(None)
            failures[at] = exc.reason
    computed = tuple(s for s in sens if s is not None)
    if not computed:
        raise CalibError(f"sensitivity failed at nominal and at the optimum: {failures}")
    optimum = sens[-1]
    sets = {"nominal": {}, "calibrated": calibrated}
    shapes = model_mode_shapes(problem.model, sets)
    spectra, spectra_note = model_spectra(problem.model, sets)
    if optimum is not None:
        unmet = tuple(unmet_targets(problem, optimum))
        unmet_names = tuple(u.name for u in unmet)
    else:
        unmet = ()
        unmet_names = tuple(r["name"] for r in comparison.targets if r["weight"] > 0
                            and r.get("residual_calibrated") is not None and abs(r["residual_calibrated"]) > 1)
    verdict = ("All fitted targets are met within their uncertainties." if not unmet_names else
               "Targets not met within one uncertainty: " + ", ".join(unmet_names) +
               (" (see 'Why targets are not met')." if unmet else "."))
    checked = [check_claims(problem, values) for _, values in points]
    claims = tuple({"at": at, **claim} for pair in zip(*checked) for (at, _), claim in zip(points, pair))
    return ReportData(study.study_name, spec.description, spec.model_name, summary(study),
                      study.user_attrs.get("last_result", {}), calibrated, comparison, computed, failures, optimum,
                      unmet, unmet_names, verdict, claims, _convergence(study), shapes, spectra, spectra_note,
                      _pareto(study))


def model_mode_shapes(model, sets: dict) -> dict | None:
    """Mode shapes per state for each parameter set ({label: {path: SI}}), if the model offers
    ``mode_shapes(values)``; else None."""
    if not hasattr(model, "mode_shapes"):
        return None
    return {label: model.mode_shapes(values) for label, values in sets.items()}


def model_spectra(model, sets: dict) -> tuple[dict | None, str | None]:
    """Spectra of a driven run for each parameter set (models with ``spectra(values)``):
    ``(spectra, None)``, ``(None, reason)`` when they fail, ``(None, None)`` for other models."""
    if not hasattr(model, "spectra"):
        return None, None
    try:
        return {label: model.spectra(values) for label, values in sets.items()}, None
    except (EvaluationFailure, CalibError) as exc:
        return None, f"spectra not computed: {exc}"


def _convergence(study) -> Convergence:
    trials = study.get_trials(deepcopy=False)
    done = [t for t in trials if t.state == TrialState.COMPLETE]
    return Convergence(tuple(t.number for t in done), tuple(float(np.sum(t.values)) for t in done),
                       tuple(t.number for t in trials if t.state == TrialState.FAIL))


def _pareto(study) -> ParetoPoints | None:
    if len(study.directions) < 2:
        return None
    done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if not done:
        return None
    groups = study.user_attrs.get("groups", ["objective 0", "objective 1"])
    return ParetoPoints(tuple(groups), np.array([t.values[:2] for t in done]),
                        np.array([t.values[:2] for t in study.best_trials]))
