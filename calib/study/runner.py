"""Run, resume and join stored studies: a validated :class:`~calib.study.spec.StudySpec` plus an Optuna storage.

Everything that can be wrong with the input is checked (by ``read_study_file`` and the worker count)
before the storage is opened, so a bad file never creates or touches a database. Every driver is
recorded in the study (:func:`calib.study.storage.record_driver`); a sequential method holds the study's
driver lease (:mod:`calib.study.leases`) while it runs, so a second driver is refused with a clear message,
while population methods take any number of drivers (:mod:`calib.optimize.optuna_methods`).
"""
from __future__ import annotations

import contextlib
import json
from dataclasses import asdict

import optuna

from calib.study.leases import driver_lease
from calib.optimize import CalibrationResult, check_workers, is_pareto, is_sequential
from calib.problem.preflight import check_targets
from calib.study.calibrate import drive
from calib.study.storage import create_study, half_created, open_storage, open_stored_study, record_driver
from calib.study.spec import StudySpec, parse_study, read_study_file, storage_url
from core.errors import CalibError


def run_study(spec: StudySpec, workers: int = 1, progress: bool = False) -> tuple[optuna.Study, CalibrationResult]:
    """Create the study in ``spec.storage`` and run it to its budget (or until Ctrl-C). A target the
    model cannot be compared with at the start is refused first (:func:`calib.problem.preflight.check_targets`;
    nothing is created)."""
    check_workers(spec.method, workers)
    check_targets(spec.problem, spec.path)
    storage = open_storage(spec.storage, create=True)
    study = create_study(storage, spec, spec.problem, is_pareto(spec.method))
    return study, _calibrate(spec, study, workers, progress, "run", None)


def resume_spec(name: str, url: str | None = None, n_trials: int | None = None) -> tuple[optuna.Study, StudySpec]:
    """Load study ``name`` and its study file (which must still read as when the study began)."""
    url = storage_url(url)
    storage = open_storage(url, create=False)
    study = open_stored_study(storage, name, url)
    path, text = study.user_attrs.get("spec_path"), study.user_attrs.get("spec_text")
    try:
        current = open(path, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError):
        raise CalibError(f"study '{name}': its study file {path} is gone; resume needs it (targets, model)") from None
    if current != text:
        raise CalibError(f"study '{name}': {path} changed since the study began; restore it or run it as a new "
                         f"study under another [study] name")
    tpath, ttext = study.user_attrs.get("targets_path"), study.user_attrs.get("targets_text")
    if tpath is not None:
        try:
            tcurrent = open(tpath, encoding="utf-8").read()
        except (OSError, UnicodeDecodeError):
            tcurrent = None
        if tcurrent != ttext:
            raise CalibError(f"study '{name}': its target file {tpath} is gone or changed since the study began; "
                             f"restore it or run a new study under another [study] name")
    budget = n_trials if n_trials is not None else study.user_attrs.get("n_trials")
    spec = read_study_file(path, n_trials=budget, storage=url)
    return study, spec


def resume_study(name: str, url: str | None = None, n_trials: int | None = None, workers: int = 1,
                 progress: bool = False) -> tuple[optuna.Study, CalibrationResult]:
    """Continue ``name``: completed trials kept, interrupted ones retried, the budget total across runs.
    A new budget ``n_trials`` is stored only once this driver holds the study's lease (sequential
    methods), so a refused resume changes nothing."""
    study, spec = resume_spec(name, url, n_trials)
    return study, continue_study(study, spec, n_trials, workers, progress)


def continue_study(study: optuna.Study, spec: StudySpec, n_trials: int | None = None, workers: int = 1,
                   progress: bool = False) -> CalibrationResult:
    """Continue the stored ``study`` with its ``spec`` as :func:`resume_spec` read it (the model built
    once per command: the caller presents the result with the same spec)."""
    check_workers(spec.method, workers)
    return _calibrate(spec, study, workers, progress, "resume", n_trials)


def stored_spec(study: optuna.Study, url: str) -> StudySpec:
    """The study's definition rebuilt from the texts stored with it, not from files on this machine
    (which another machine may not have or may have changed). Stored texts are data from a database
    others may write to: nothing is written, and the paths they name are only names in messages
    (:func:`calib.study.spec.parse_study`)."""
    attrs = study.user_attrs
    text, ttext = attrs.get("spec_text"), attrs.get("targets_text")
    if not isinstance(text, str) or not isinstance(ttext, str):
        raise half_created(study, url)
    return parse_study(text, ttext, path=f"stored study '{study.study_name}'",
                       targets_path=f"stored targets of '{study.study_name}'", n_trials=attrs.get("n_trials"),
                       storage=url)


def join_study(name: str, url: str | None = None, workers: int = 1,
               progress: bool = False) -> tuple[optuna.Study, CalibrationResult]:
    """Join the stored study ``name`` as one more driver (``calib study worker``), from any machine
    that reaches the storage: claims trials until the stored budget is used up."""
    url = storage_url(url)
    study = open_stored_study(open_storage(url, create=False), name, url)
    check_workers(study.user_attrs.get("method", ""), workers)
    spec = stored_spec(study, url)
    return study, _calibrate(spec, study, workers, progress, "worker", None)


def _calibrate(spec: StudySpec, study, workers: int, progress: bool, kind: str, budget: int | None) -> CalibrationResult:
    """Drive ``study``; ``budget``: a new total to store (under the lease), None: the stored one, read
    when needed (a driver never writes back a budget it read earlier over one changed meanwhile)."""
    lease = driver_lease(study, spec.method) if is_sequential(spec.method) else contextlib.nullcontext()
    with lease:
        record_driver(study, kind, workers, spec.method)
        result = drive(spec.problem, spec.method, study=study, budget=budget, seed=spec.seed,
                       settings=spec.settings, workers=workers, progress=progress)   # both checked already
    record = asdict(result)
    record["pareto_front"] = record["pareto_front"][:200]
    study.set_user_attr("last_result", json.loads(json.dumps(record, default=float)))
    return result
