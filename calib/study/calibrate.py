"""``calibrate(problem, method, study=..., budget=...)``: run an optimizer of :mod:`calib.optimize` with
a :class:`~calib.study.recorder.Recorder` that stores every evaluation in the Optuna ``study``."""
from __future__ import annotations

import warnings

import optuna

from calib.optimize import METHODS, CalibrationResult, check_settings, check_workers, metric_names, result_of, run_method
from calib.problem.objective import Problem
from core.errors import InputError


def calibrate(problem: Problem, method: str = "least_squares", *, study: optuna.Study, budget: int | None, seed: int = 0,
              settings: dict | None = None, workers: int = 1, progress: bool = False) -> CalibrationResult:
    """Run ``method`` on ``problem`` until ``budget`` evaluations are stored in ``study`` in total.

    Evaluations already in ``study`` (a resumed run, or other workers) count toward ``budget`` and
    prefill the cache. ``budget`` is stored in the study (the storage enforces it for every worker);
    None: the study's stored budget (a worker joining, a resume that keeps it). ``workers`` processes evaluate in parallel (population methods only). Drivers
    of a stored study go through :mod:`calib.study.runner`, which holds the driver lease of a sequential method.
    """
    settings = dict(settings or {})
    check_settings(method, settings, problem)
    check_workers(method, workers)
    return drive(problem, method, study=study, budget=budget, seed=seed, settings=settings, workers=workers,
                 progress=progress)


def drive(problem: Problem, method: str, *, study: optuna.Study, budget: int | None, seed: int, settings: dict,
          workers: int, progress: bool = False) -> CalibrationResult:
    """:func:`calibrate` without its checks, for a caller that checked ``settings`` and ``workers``
    already (:mod:`calib.study.runner`: the settings when the study was read, the workers before the
    storage was opened), so each is checked once."""
    from calib.study.storage_faults import classify, is_storage_error
    from calib.study.trial_store import storage_name

    recorders: list = []
    try:
        return _drive(problem, method, study, budget, seed, dict(settings), workers, progress, recorders)
    except Exception as exc:   # a database error: named in one line, with what this run committed
        if not is_storage_error(exc):
            raise
        n = recorders[0].n_new if recorders else 0
        raise classify(exc, storage_name(study)).stopped(study.study_name, n) from None


def _drive(problem, method, study, budget, seed, settings, workers, progress, recorders) -> CalibrationResult:
    from calib.study.recorder import Recorder, stop_on_sigint

    chosen = METHODS[method]
    pareto = chosen.pareto
    _name_metrics(study, problem, pareto)
    stored = study.user_attrs.get("n_trials")
    if budget is None:
        if stored is None:
            raise InputError("budget", "must be given for a study that stores none", None, "pass budget=N")
        budget = stored
    elif stored != budget:
        study.set_user_attr("n_trials", budget)   # the storage enforces the budget for every worker
    recorder = Recorder(problem, study, method, budget, pareto, progress)
    recorders.append(recorder)
    try:
        with stop_on_sigint(recorder):
            status, message, jacobian = run_method(problem, method, recorder, settings, seed, workers)
    finally:
        recorder.close()
    recorder.trials.check_intact()   # a SQLite file deleted meanwhile took this run's trials with it
    recorder.refresh()
    return result_of(problem, method, status, message, recorder, pareto, jacobian)


def _name_metrics(study: optuna.Study, problem: Problem, pareto: bool) -> None:
    if study.metric_names is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            study.set_metric_names(metric_names(problem, pareto))
