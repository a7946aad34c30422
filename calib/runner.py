"""Run and resume stored studies: a validated :class:`~calib.study_spec.StudySpec` plus an Optuna storage.

Everything that can be wrong with the input is checked (by ``read_study_file``) before the storage is
opened, so a bad file never creates or touches a database.
"""
from __future__ import annotations

import json
from dataclasses import asdict

import optuna

from calib.optimize import CalibrationResult, calibrate, is_pareto
from calib.storage import create_study, open_storage, open_stored_study
from calib.study_spec import StudySpec, read_study_file, storage_url
from core.errors import CalibError


def run_study(spec: StudySpec, workers: int = 1, progress: bool = False) -> tuple[optuna.Study, CalibrationResult]:
    """Create the study in ``spec.storage`` and run it to its budget (or until Ctrl-C)."""
    storage = open_storage(spec.storage, create=True)
    study = create_study(storage, spec, spec.problem, is_pareto(spec.method))
    return study, _calibrate(spec, study, workers, progress)


def resume_spec(name: str, url: str | None = None, n_trials: int | None = None) -> tuple[optuna.Study, StudySpec]:
    """Load study ``name`` and its study file (which must still read as when the study began)."""
    url = storage_url(url)
    storage = open_storage(url, create=False)
    study = open_stored_study(storage, name, url)
    path, text = study.user_attrs.get("spec_path"), study.user_attrs.get("spec_text")
    try:
        current = open(path, encoding="utf-8").read()
    except OSError:
        raise CalibError(f"study '{name}': its study file {path} is gone; resume needs it (targets, model)") from None
    if current != text:
        raise CalibError(f"study '{name}': {path} changed since the study began; restore it or run it as a new "
                         f"study under another [study] name")
    tpath, ttext = study.user_attrs.get("targets_path"), study.user_attrs.get("targets_text")
    if tpath is not None:
        try:
            tcurrent = open(tpath, encoding="utf-8").read()
        except OSError:
            tcurrent = None
        if tcurrent != ttext:
            raise CalibError(f"study '{name}': its target file {tpath} is gone or changed since the study began; "
                             f"restore it or run a new study under another [study] name")
    budget = n_trials if n_trials is not None else study.user_attrs.get("n_trials")
    spec = read_study_file(path, n_trials=budget, storage=url)
    return study, spec


def resume_study(name: str, url: str | None = None, n_trials: int | None = None, workers: int = 1,
                 progress: bool = False) -> tuple[optuna.Study, CalibrationResult]:
    """Continue ``name``: completed trials kept, interrupted ones retried, the budget total across runs."""
    study, spec = resume_spec(name, url, n_trials)
    if n_trials is not None:
        study.set_user_attr("n_trials", spec.n_trials)
    return study, _calibrate(spec, study, workers, progress)


def _calibrate(spec: StudySpec, study, workers: int, progress: bool) -> CalibrationResult:
    result = calibrate(spec.problem, spec.method, study=study, budget=spec.n_trials, seed=spec.seed,
                       settings=spec.settings, workers=workers, progress=progress)
    record = asdict(result)
    record["pareto_front"] = record["pareto_front"][:200]
    study.set_user_attr("last_result", json.loads(json.dumps(record, default=float)))
    return result
