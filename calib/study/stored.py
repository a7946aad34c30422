"""What the commands ask of stored studies: the list, their progress, the optimum of one, its
comparison with nominal (and a parameter-set file); the report of one is
:func:`calib.report.write_stored_report`.

``url`` is a SQLAlchemy URL; None means ``$CALIB_STORAGE`` or the default (see
:func:`calib.study.spec.storage_url`). The storage must exist: nothing here creates one.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import optuna

from calib.study.parameter_sets import ParameterSet, is_file_reference, read_parameter_set
from calib.study.runner import resume_spec
from calib.study.storage import best_trial, open_storage, open_stored_study, summary
from calib.study.spec import StudySpec, storage_url
from core.errors import CalibError, InputError
from core.tomlsource import without_bom


@dataclass(frozen=True)
class StoredStudies:
    """``storage``: the URL read; ``studies``: one JSON-ready row per study."""

    storage: str
    studies: list


@dataclass(frozen=True)
class StoredOptimum:
    """A stored ``study``, its study file as a :class:`~calib.study.spec.StudySpec` and the values
    ({path: SI}, free and tied) of its best trial."""

    study: optuna.Study
    spec: StudySpec
    values: dict


def list_studies(url: str | None = None) -> StoredStudies:
    """Every study in the storage: :func:`study_row` (state, dates, trials, best cost, met/unmet) plus
    ``n_trials`` and ``spec_path``."""
    url = storage_url(url)
    storage = open_storage(url, create=False)
    rows = [study_row(open_stored_study(storage, s.study_name, url, complete=False))
            for s in optuna.get_all_study_summaries(storage, False)]
    return StoredStudies(url, rows)


def study_status(url: str | None = None, name: str | None = None) -> StoredStudies:
    """:func:`study_row` of study ``name``, or of every stored study."""
    url = storage_url(url)
    storage = open_storage(url, create=False)
    names = [name] if name else [s.study_name for s in optuna.get_all_study_summaries(storage, False)]
    return StoredStudies(url, [study_row(open_stored_study(storage, n, url, complete=False)) for n in names])


def study_row(study: optuna.Study) -> dict:
    """:func:`calib.study.storage.summary` of ``study`` and: ``state`` (running, interrupted, complete,
    stopped, empty, half-created), ``state_reason``, ``n_live`` (trials whose owner's heartbeat is
    live, :func:`calib.study.trial_store.live_trials`: the one definition of a running trial), ``started``/``last_activity`` (ISO dates of the first trial's start
    and the last trial's end), ``n_trials``, and per fitted target of the best trial ``met`` / ``unmet``
    (|residual| <= 1 uncertainty) with ``residuals_sigma``."""
    from optuna.trial import TrialState

    from calib.study.storage import is_complete
    from calib.study.trial_store import live_trials

    row = summary(study)
    trials = study.get_trials(deepcopy=False)
    starts = [t.datetime_start for t in trials if t.datetime_start]
    ends = [t.datetime_complete or t.datetime_start for t in trials if t.datetime_complete or t.datetime_start]
    running = [t for t in trials if t.state == TrialState.RUNNING]
    live = live_trials(study)
    last = study.user_attrs.get("last_result", {})
    budget = row["budget_n_trials"] or 0
    if not is_complete(study):
        state, why = "half-created", (f"its creation was interrupted before the study file was stored; 'calib study "
                                      f"delete {study.study_name}' removes it")
    elif live:
        state, why = "running", f"{len(live)} trial(s) being evaluated"
    elif running or last.get("status") == "interrupted":
        state, why = "interrupted", "stopped before its budget; 'calib study resume' continues it"
    elif not trials:
        state, why = "empty", "no trial yet"
    elif row["n_evaluations"] >= budget:
        state, why = "complete", f"budget of {budget} evaluations used"
    elif last:
        state, why = "complete", f"optimizer finished: {last.get('status')} ({last.get('message', '')})"
    else:
        state, why = "stopped", "no run finished; 'calib study resume' continues it"
    best = best_trial(study)
    names = study.user_attrs.get("target_names", [])
    residuals = (best.user_attrs.get("evaluation", {}).get("residuals", []) if best else [])
    sigma = dict(zip(names, residuals))
    row.update({"state": state, "state_reason": why, "n_trials": len(trials), "n_live": len(live),
                "started": min(starts).isoformat(timespec="seconds") if starts else None,
                "last_activity": max(ends).isoformat(timespec="seconds") if ends else None,
                "residuals_sigma": sigma, "met": [n for n, r in sigma.items() if abs(r) <= 1.0],
                "unmet": [n for n, r in sigma.items() if abs(r) > 1.0]})
    return row


def stored_optimum(name: str, url: str | None = None) -> StoredOptimum:
    """Study ``name``, its (unchanged) study file and its best trial.

    Raises
    ------
    CalibError
        the study has no completed trial yet (or its files changed, see :func:`calib.study.runner.resume_spec`).
    """
    study, spec = resume_spec(name, url)
    best = best_trial(study)
    if best is None:
        raise CalibError(f"study '{name}' has no completed trial yet")
    return StoredOptimum(study, spec, spec.problem.space.expand({p: best.params[p] for p in spec.problem.space.paths}))


def compare_stored(name: str, url: str | None = None, against: str = "nominal", parameters=()):
    """:func:`calib.study.compare.compare` of the optimum of study ``name`` with nominal and, unless
    ``against`` is ``"nominal"``, the parameter set ``against``, and each of ``parameters`` (a
    parameter-set file or the name of another stored study, its best trial)."""
    from calib.study.compare import compare, model_unit

    opt = stored_optimum(name, url)
    others = {}
    refs = ([] if against == "nominal" else [against]) + list(parameters or ())
    for ref in refs:
        pset = resolve_parameter_set(ref, model_unit(opt.spec.problem.model), url)
        label = pset.name if pset.name not in ("nominal", "calibrated", *others) else f"{pset.name}_{len(others) + 1}"
        others[label] = pset.values
    return compare(opt.spec.problem, opt.values, others)


def study_parameter_set(name: str, url: str | None = None, opt: StoredOptimum | None = None) -> ParameterSet:
    """The best trial of stored study ``name`` as a parameter set (its free and tied paths), with the
    model, rig file and bushing set of its study file as provenance. ``opt``: its
    :func:`stored_optimum`, if the caller has it (the model is built once per command)."""
    import tomllib

    opt = opt or stored_optimum(name, url)
    model = tomllib.loads(without_bom(opt.spec.text)).get("model", {})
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


@dataclass(frozen=True)
class ExportedSet:
    """What ``calib study export`` wrote: the file ``path`` and the ``parameter_set``; ``rows``: one
    JSON-ready row per parameter {path, unit_si, value_si, nominal_si, free, value_text (engineer's units)}."""

    path: str
    parameter_set: ParameterSet
    rows: list

    def to_dict(self) -> dict:
        return {"file": self.path, "name": self.parameter_set.name, "info": self.parameter_set.info,
                "parameters": self.rows}


def export_study(name: str, url: str | None, out) -> ExportedSet:
    """Write the best trial of study ``name`` to the parameter-set file ``out`` (folders created)."""
    import datetime

    from calib.present.display import display_units
    from calib.study.parameter_sets import parameter_set_text

    opt = stored_optimum(name, url)
    pset = study_parameter_set(name, url, opt)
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
    own = {Path(p).resolve() for p in (opt.study.user_attrs.get("spec_path"), opt.study.user_attrs.get("targets_path")) if p}
    if out.resolve() in own:
        raise InputError("--out", "must not be the study's own study or target file", str(out),
                         f"write e.g. --out {out.stem}_calibrated.toml")
    out.parent.mkdir(parents=True, exist_ok=True)
    display = display_units()
    out.write_text(parameter_set_text(pset, units, nominal=nominal, free=free, display=display, header=header),
                   encoding="utf-8")
    rows = [{"path": p, "unit_si": units[p], "value_si": v, "nominal_si": nominal.get(p), "free": p in free,
             "value_text": display.text(v, units[p], 6)} for p, v in pset.values.items()]
    return ExportedSet(str(out), pset, rows)


@dataclass(frozen=True)
class DeletedStudy:
    """What ``calib study delete`` removed from ``storage``: study ``study`` with its definition, its
    ``n_trials`` trials (``n_complete`` complete, ``n_live`` running with live heartbeats when
    ``forced``) and ``n_drivers`` driver records."""

    study: str
    storage: str
    n_trials: int
    n_complete: int
    n_live: int
    n_drivers: int
    half_created: bool
    forced: bool


def delete_stored_study(name: str, url: str | None = None, force: bool = False) -> DeletedStudy:
    """Delete study ``name`` and everything stored with it. Refused while another process holds the
    study's lease (a sequential driver) or trials run with live heartbeats, unless ``force``.

    Raises
    ------
    InputError
        no such study, or in use (and not ``force``)."""
    from calib.study.leases import LeaseHeld, study_lease

    url = storage_url(url)
    storage = open_storage(url, create=False)
    study = open_stored_study(storage, name, url, complete=False)
    try:
        with study_lease(study):
            return _delete(study, storage, url, force)
    except LeaseHeld:
        if not force:
            raise _in_use(name, url, "a sequential driver holds its lease") from None
        return _delete(study, storage, url, force)


def _in_use(name: str, url: str, why: str) -> InputError:
    return InputError(f"study '{name}'", f"is in use ({why})", url,
                      f"wait for it (calib study status {name}) or stop its drivers; --force deletes it anyway "
                      "(its drivers then stop with an error)")


def _delete(study, storage, url: str, force: bool) -> DeletedStudy:
    from optuna.trial import TrialState

    from calib.study.storage import drivers, is_complete
    from calib.study.trial_store import live_trials

    live = live_trials(study)
    if live and not force:
        raise _in_use(study.study_name, url, f"{len(live)} trial(s) running with live heartbeats")
    trials = study.get_trials(deepcopy=False)
    done = DeletedStudy(study.study_name, url, len(trials), sum(t.state == TrialState.COMPLETE for t in trials),
                        len(live), len(drivers(study)), not is_complete(study), force)
    optuna.delete_study(study_name=study.study_name, storage=storage)
    return done
