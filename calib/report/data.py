"""Everything a study report shows, computed once: :func:`report_data` -> :class:`ReportData`.

The figures (:mod:`calib.report.figures`) and the renderers (:mod:`calib.report.render`) only
format this record; ``ReportData.to_dict()`` is the report's JSON file.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from optuna.trial import TrialState

from calib.study.compare import Comparison, compare
from calib.present.run_summary import at_bounds as at_bounds_of
from calib.sensitivity import local
from calib.sensitivity.statements import check_claims, unmet_targets
from calib.study.storage import best_trial, summary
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

    progress : :func:`calib.study.storage.summary` of the study; last_result : the stored result of the last
    run (status, message, regularization); sensitivity : local results where they could be computed
    (nominal first); sensitivity_failures : {"nominal" | "optimum": reason}; optimum : the local result
    at the optimum or None; unmet_names : fitted targets missed by more than one uncertainty; claims :
    the model's claims checked at nominal and at the optimum (dicts with ``at``); mode_shapes :
    {label: {state: (frequencies (n,) Hz, shapes (n_dof, n) -, dof names)}} or None; spectra :
    {label: {channel: (frequency (n,) Hz, amplitude (n,) m/s^2)}} or None; spectra_note : why the
    spectra are missing, if the model has them but they failed.

    card : one row per target, what the report leads with {name, feature, unit (SI), target, sigma,
    weight, nominal, calibrated, residual, met (None: the set failed or weight 0), limit (words: what
    stops an unmet target)}; next_steps : what to try next, in words; intervals : {free path: (low,
    high, note)} SI, the note explaining an unbounded or bound-limited interval in words;
    at_bounds : {free path: "lower" | "upper"} at the optimum; measured_spectra : {channel:
    (frequency Hz, amplitude m/s^2)} of a measured dataset to overlay, or None; target_lines :
    {label: Hz} of the mode targets, marked on the spectra; bounds : {free path: (lower, upper)} SI;
    mode_labels : {"nominal" | "calibrated": the model's ``mode_labels(values)``, or {"failure": reason}}
    (models with that hook), None otherwise.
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
    card: tuple = ()
    next_steps: tuple = ()
    intervals: dict | None = None
    at_bounds: dict | None = None
    measured_spectra: dict | None = None
    target_lines: dict | None = None
    bounds: dict | None = None
    mode_labels: dict | None = None

    def to_dict(self) -> dict:
        """The report's JSON document (``<study>.json``)."""
        return {"study": self.study, "verdict": self.verdict, "summary": list(self.card),
                "next_steps": list(self.next_steps), "unmet_targets": [u.to_dict() for u in self.unmet],
                "intervals_si": {p: {"low": lo, "high": hi, "note": note}
                                 for p, (lo, hi, note) in (self.intervals or {}).items()},
                "at_bounds": self.at_bounds or {},
                "claims": list(self.claims), "mode_labels": self.mode_labels,
                "sensitivity": [r.to_dict() for r in self.sensitivity],
                "comparison": self.comparison.to_dict()}


def report_data(study, spec, *, progress=None, measured=None) -> ReportData:
    """Compute the report of a stored ``study`` and its :class:`~calib.study.spec.StudySpec`.

    ``progress``: a :class:`calib.common.progress.Progress` told of each stage (the sensitivities, mode shapes
    and driven-run spectra take most of the time); ``measured``: a
    :class:`~calib.data.dataset.RigDataset` whose spectra are overlaid on the model's.

    Raises
    ------
    CalibError
        the study has no completed trial, or the sensitivity fails at nominal and at the optimum.
    """
    from calib.common.progress import quiet

    progress = quiet(progress)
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
            sens.append(local.analyze(problem, problem.space.as_vector(values), at=at, progress=progress))
        except EvaluationFailure as exc:   # e.g. an optimum on the edge where a tracked mode is lost
            sens.append(None)
            failures[at] = exc.reason
    computed = tuple(s for s in sens if s is not None)
    if not computed:
        raise CalibError(f"sensitivity failed at nominal and at the optimum: {failures}")
    optimum = sens[-1]
    sets = {"nominal": {}, "calibrated": calibrated}
    if hasattr(problem.model, "mode_shapes"):
        progress.stage("mode shapes, nominal and calibrated")
    shapes = model_mode_shapes(problem.model, sets)
    labels = model_mode_labels(problem.model, sets)
    if hasattr(problem.model, "spectra"):
        progress.stage("spectra of a driven run, nominal and calibrated (the longest step)")
    spectra, spectra_note = model_spectra(problem.model, sets)
    progress.stage("why targets are (not) met, claims")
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
    at_bounds = at_bounds_of(problem, calibrated)
    intervals = _intervals(problem, optimum, at_bounds)
    card = _card(comparison, unmet)
    progress_info = summary(study)
    steps = _next_steps(study.study_name, problem, optimum, unmet, at_bounds, progress_info, card, spec.storage)
    if spec.model_name == "rig":
        steps = steps[:-1] + (diagnosis_step(study.study_name, spec.storage, spec.targets_path, bool(unmet or at_bounds)),
                              steps[-1])
    lines = {r["name"]: r["target"] for r in comparison.targets if r["unit"] == "Hz" and "mode" in r["feature"]}
    measured_spectra = None
    if measured is not None and spectra:
        measured_spectra = _measured_spectra(measured, next(iter(spectra.values())))
    progress.close()
    return ReportData(study.study_name, spec.description, spec.model_name, progress_info,
                      study.user_attrs.get("last_result", {}), calibrated, comparison, computed, failures, optimum,
                      unmet, unmet_names, verdict, claims, _convergence(study), shapes, spectra, spectra_note,
                      _pareto(study), card, steps, intervals, at_bounds, measured_spectra, lines,
                      {p.path: (p.lower, p.upper) for p in problem.space.parameters}, labels)


NOT_DETERMINED = "not determined"
NOT_DETERMINED_TEXT = ("Not determined: the fitted targets do not change when the parameter moves (alone or together "
                       "with others, along a null direction of the weighted Jacobian), so the linearized 95 % interval is "
                       "unbounded and no interval is given. Fix such a parameter or add a target that moves it.")


def _intervals(problem, optimum, at_bounds) -> dict:
    """{free path: (low, high, note)}: the linearized 95 % interval at the optimum and, in words, why it
    is unbounded or reaches past the bounds."""
    import math

    if optimum is None:
        return {}
    out = {}
    for p, lo, hi in zip(optimum.paths, optimum.ci_low, optimum.ci_high):
        par = problem.space[p]
        if p in optimum.undetermined or not (math.isfinite(lo) and math.isfinite(hi)):
            note = NOT_DETERMINED
        elif lo < par.lower or hi > par.upper:
            note = "wider than the bounds: the targets constrain it less than the bounds do"
        else:
            note = ""
        if p in at_bounds:
            note = (note + "; " if note else "") + f"at its {at_bounds[p]} bound"
        out[p] = (float(lo), float(hi), note)
    return out


def _card(comparison, unmet) -> tuple:
    """The summary card: one row per target with met? and, for an unmet one, what limits it."""
    why = {u.name: u for u in unmet}
    rows = []
    for r in comparison.targets:
        res = r.get("residual_calibrated")
        met = None if res is None or r["weight"] == 0 else abs(res) <= 1.0
        limit = ""
        if r["weight"] == 0:
            limit = "reported, not fitted (weight 0)"
        elif res is None:
            limit = f"the model failed at the optimum: {r.get('failure_calibrated', '')}"
        elif not met and r["name"] in why:
            u = why[r["name"]]
            blocked = ", ".join(f"{b['path']} ({b['bound']})" for b in u.blocked[:4]) or "none"
            if u.corner_value is not None and abs((u.corner_value - u.target) / r["uncertainty"]) > 1:
                reach = (u.corner_value - u.target) / r["uncertainty"]
                unit = "" if r["unit"] in ("", "-", "dimensionless") else f" {r['unit']}"
                limit = (f"the bounds cannot meet it: {u.corner_value:.5g}{unit} at the bounds that help ({reach:+.2f} sd); "
                         f"at a bound: {blocked}")
            elif u.corner_value is not None:
                limit = "the bounds reach it; the other targets and the prior hold it back"
            else:
                limit = f"the model fails where the helping bounds meet: {u.corner_reason}"
        elif not met:
            limit = "missed at the optimum (no sensitivity there to say why)"
        rows.append({"name": r["name"], "feature": r["feature"], "unit": r["unit"], "target": r["target"],
                     "sigma": r["uncertainty"], "weight": r["weight"], "nominal": r.get("value_nominal"),
                     "calibrated": r.get("value_calibrated"), "residual": res, "met": met, "limit": limit})
    return tuple(rows)


def _next_steps(name, problem, optimum, unmet, at_bounds, info, card, storage=None) -> tuple:
    """What to try next, in words, most useful first; the commands carry ``--storage`` unless ``storage``
    is the default."""
    from calib.study.spec import storage_option

    steps = []
    n_fit = sum(1 for w in problem.targets.weights if w > 0)
    n_free = len(problem.space)
    if optimum is not None and optimum.rank < n_free:
        fitted = {f for f, w in zip(problem.targets.features, problem.targets.weights) if w > 0}
        own = set((getattr(problem.model, "feature_uncertainties", {}) or {}).values())   # not measurable targets
        more = [f for f in getattr(problem.model, "features", ()) if f not in fitted and f not in own][:3]
        add = (f"add targets for features the model computes and the study does not fit yet ({', '.join(more)}; "
               "a measurement at another condition counts too)" if more else
               "add measured targets (other operating conditions or sensors: 'calib data targets')")
        steps.append(f"{n_fit} fitted targets cannot determine {n_free} free parameters (the targets fix {optimum.rank} "
                     f"combinations): {add}, or fix the parameters that are not determined "
                     f"({len(optimum.undetermined)} listed below).")
    for u in unmet:
        blocked = [b["path"] for b in u.blocked[:3]]
        if blocked:
            steps.append(f"{u.name}: the parameters that would help sit at a bound ({', '.join(blocked)}); widen "
                         "those bounds if the hardware allows it, or look for what the model lacks "
                         "(an unmodelled effect) rather than forcing the bushings further.")
    if at_bounds and not unmet:
        steps.append(f"{len(at_bounds)} parameters ended at a bound ({', '.join(list(at_bounds)[:4])}"
                     f"{', ...' if len(at_bounds) > 4 else ''}): check those bounds before trusting the values.")
    if info.get("n_failed_evaluations"):
        steps.append(f"{info['n_failed_evaluations']} evaluations failed; their reasons are stored with the trials "
                     "(calib study status shows the count).")
    if all(r["met"] is not False for r in card):
        steps.append("Every fitted target is met: check the undetermined parameters before reading meaning into them.")
    out = f"{name}_calibrated.toml"
    steps.append(f"Use the calibrated set: calib study export {name}{storage_option(storage)} --out {out}, then "
                 f"calib modes thesis --parameters {out} / calib simulate thesis --parameters {out}.")
    return tuple(steps)


def target_datasets(targets_path) -> list[str]:
    """The datasets a target set was derived from, as its ``source`` names them (``calib data frf D``,
    ``calib data targets D...``); [] when it does not say."""
    from calib.problem.targets import load_targets

    try:
        source = str(load_targets(targets_path).provenance.get("source", ""))
    except CalibError:
        return []
    for tool in ("calib data targets ", "calib data frf "):
        if source.startswith(tool):
            return source[len(tool):].split()
    return []


def diagnosis_step(name: str, storage: str | None, targets_path, missing_physics: bool) -> str:
    """The report's step toward the diagnosis of what this calibration leaves (issue 17): the command with
    the study's own storage and parameters filled in, and the recalibration it writes."""
    from calib.study.spec import storage_option

    data = " ".join(target_datasets(targets_path)) or "DATASET..."
    out = f"{name}_with_effect.toml"
    why = ("The targets the bushings cannot reach, or reach only at their bounds, point to physics the model lacks: "
           if missing_physics else "To check that the calibrated bushings are not absorbing something the model lacks: ")
    return (f"{why}calib diagnose {data} --parameters {name}{storage_option(storage)} --emit-study {out} (the gap left "
            f"after this calibration, the candidate effects ranked; the measured datasets, one per condition, on the "
            f"rig file's sensors), then calib study run {out}{storage_option(storage)} (the recalibration with the "
            f"effect found and the bushings the data identify).")


def _measured_spectra(dataset, model_spectra: dict) -> dict | None:
    """Amplitude spectra of ``dataset``'s channels that the model's spectra show (same band-pass and
    amplitude scaling as the model side: Hann, 20-4000 Hz)."""
    from signals.spectra import amplitude_spectrum, bandpass

    out = {}
    for channel in model_spectra:
        if channel not in dataset.channel_names:
            continue
        x = bandpass(dataset.column(channel), dataset.sample_rate, low_hz=20.0,
                     high_hz=min(4000.0, 0.45 * dataset.sample_rate))
        sp = amplitude_spectrum(x, dataset.sample_rate)
        out[channel] = (np.asarray(sp.frequency_hz), np.abs(np.ravel(sp.amplitude)))
    return out or None


def model_mode_shapes(model, sets: dict) -> dict | None:
    """Mode shapes per state for each parameter set ({label: {path: SI}}), if the model offers
    ``mode_shapes(values)``; else None. A set whose modes cannot be named (a lost or ambiguous label,
    said by :func:`model_mode_labels`) is left out; None when no set has them."""
    if not hasattr(model, "mode_shapes"):
        return None
    out = {}
    for label, values in sets.items():
        try:
            out[label] = model.mode_shapes(values)
        except EvaluationFailure:
            continue
    return out or None


def model_mode_labels(model, sets: dict) -> dict | None:
    """How each parameter set's modes were labelled (models with ``mode_labels(values)``), or
    {"failure": reason} for a set whose rig cannot be compiled; None for other models."""
    if not hasattr(model, "mode_labels"):
        return None
    out = {}
    for label, values in sets.items():
        try:
            out[label] = model.mode_labels(values)
        except (EvaluationFailure, CalibError) as exc:
            out[label] = {"failure": str(exc)}
    return out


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
