"""Study persistence on Optuna storages (SQLite file by default, any SQLAlchemy URL).

A calibration study is one Optuna study named like the study file's ``[study] name``; its user
attributes hold the study file's path and text, the method, the budget and the parameter paths. Every
evaluation is one trial: parameters in SI (Optuna ``FloatDistribution`` over the bounds, ``log`` on a
log scale), value = chi-square cost (or one value per target group in Pareto mode), user attributes
``features`` (SI), ``residuals`` and, for a failed evaluation, ``failure_reason`` (trial state FAIL).
A trial left RUNNING by a crash is marked FAIL with ``interrupted = True`` on resume and retried.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import optuna
import sqlalchemy
from optuna.distributions import FloatDistribution
from optuna.trial import TrialState, create_trial

from calib.objective import Evaluation, Problem
from core.errors import CalibError, InputError


def open_storage(url: str, create: bool = True):
    """An Optuna RDB storage for ``url``; for a SQLite file, its folder is created only if ``create``."""
    if url.startswith("sqlite:///") and url != "sqlite:///:memory:":
        path = Path(url[len("sqlite:///"):])
        if not path.exists() and not create:
            raise CalibError(f"storage '{url}': no such database file; run a study first or pass --storage")
        if create:
            path.parent.mkdir(parents=True, exist_ok=True)
    try:
        storage = optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 30}}
                                             if url.startswith("sqlite") else {})
    except Exception as exc:  # sqlalchemy raises many types for a bad server or driver
        raise CalibError(f"storage '{url}': cannot open ({type(exc).__name__}: {exc})") from None
    if url.startswith("sqlite"):
        # WAL with synchronous=NORMAL: 4x fewer fsyncs per trial (measured 50 -> 12 ms per trial here) and
        # still durable when the process is killed (only a power cut can lose the last commits).
        sqlalchemy.event.listen(storage.engine, "connect", _sqlite_pragmas)
        storage.engine.dispose()
    return storage


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.close()


def distributions(problem: Problem) -> dict[str, FloatDistribution]:
    return {p.path: FloatDistribution(p.lower, p.upper, log=p.scale == "log") for p in problem.space.parameters}


def directions(problem: Problem, pareto: bool) -> list[str]:
    return ["minimize"] * (len(problem.targets.group_names) if pareto else 1)


def trial_values(evaluation: Evaluation, problem: Problem, pareto: bool) -> list[float]:
    if pareto:
        return [evaluation.group_costs[g] for g in problem.targets.group_names]
    return [evaluation.cost]


def evaluation_attrs(evaluation: Evaluation, method: str) -> dict:
    """User attributes of one evaluation: a single ``evaluation`` record (one storage row per trial:
    Optuna writes one row per attribute) and, for a failure, ``failure_reason``."""
    if not evaluation.ok:
        return {"failure_reason": evaluation.failure,
                "evaluation": {"method": method, "x_internal": [float(v) for v in evaluation.x]}}
    return {"evaluation": {"method": method, "x_internal": [float(v) for v in evaluation.x],
                           "features": evaluation.features, "residuals": list(evaluation.residuals),
                           "prior_residuals": list(evaluation.prior_residuals), "cost": evaluation.cost}}


def clipped_params(evaluation: Evaluation, problem: Problem) -> dict[str, float]:
    out = {}
    for p in problem.space.parameters:
        out[p.path] = float(min(max(evaluation.values[p.path], p.lower), p.upper))
    return out


def add_evaluation(study: optuna.Study, evaluation: Evaluation, problem: Problem, pareto: bool, method: str) -> None:
    """Record an evaluation made outside Optuna's ask/tell loop as a finished trial."""
    attrs = evaluation_attrs(evaluation, method)
    if evaluation.ok:
        trial = create_trial(params=clipped_params(evaluation, problem), distributions=distributions(problem),
                             values=trial_values(evaluation, problem, pareto), user_attrs=attrs)
    else:
        trial = create_trial(params=clipped_params(evaluation, problem), distributions=distributions(problem),
                             state=TrialState.FAIL, user_attrs=attrs)
    study.add_trial(trial)


def is_evaluation(trial) -> bool:
    """True for trials that count toward the budget: complete ones and failed evaluations (with a reason)."""
    return trial.state == TrialState.COMPLETE or (trial.state == TrialState.FAIL and "failure_reason" in trial.user_attrs)


def count_evaluations(study: optuna.Study) -> int:
    return sum(1 for t in study.get_trials(deepcopy=False) if is_evaluation(t))


def mark_interrupted(study: optuna.Study) -> list[dict]:
    """Trials a crash left RUNNING become FAIL (flagged ``interrupted``); those and trials failed by
    Ctrl-C (FAIL without a ``failure_reason``) are returned once, to retry them. Their numbers are kept
    in the study attribute ``retried_trial_numbers`` (a finished trial's attributes cannot change)."""
    retry = []
    done = set(study.user_attrs.get("retried_trial_numbers", []))
    storage = study._storage  # Optuna has no public API to fail a stale trial of another process
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.FAIL)):
        if "failure_reason" in t.user_attrs or t.number in done:
            continue
        if t.state == TrialState.RUNNING:
            storage.set_trial_user_attr(t._trial_id, "interrupted", True)
            storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
        done.add(t.number)
        if t.params:
            retry.append(dict(t.params))
    study.set_user_attr("retried_trial_numbers", sorted(done))
    return retry


def create_study(storage, spec, problem: Problem, pareto: bool) -> optuna.Study:
    """Create the Optuna study for ``spec`` (an existing one of that name is an error: use resume)."""
    names = {s.study_name for s in optuna.get_all_study_summaries(storage, include_best_trial=False)}
    if spec.name in names:
        raise InputError(f"study '{spec.name}'", "already exists in the storage", spec.storage,
                         f"run 'calib study resume {spec.name}' or rename the study")
    study = optuna.create_study(storage=storage, study_name=spec.name, directions=directions(problem, pareto))
    study.set_user_attr("spec_path", spec.path)
    study.set_user_attr("spec_text", spec.text)
    study.set_user_attr("targets_path", spec.targets_path)
    study.set_user_attr("targets_text", Path(spec.targets_path).read_text(encoding="utf-8"))
    study.set_user_attr("method", spec.method)
    study.set_user_attr("n_trials", spec.n_trials)
    study.set_user_attr("seed", spec.seed)
    study.set_user_attr("parameter_paths", list(problem.space.paths))
    study.set_user_attr("target_names", list(problem.targets.names))
    study.set_user_attr("groups", list(problem.targets.group_names))
    study.set_user_attr("pareto", pareto)
    study.set_user_attr("regularization_weight", problem.prior.weight)
    return study


def open_stored_study(storage, name: str, url: str) -> optuna.Study:
    """The Optuna study ``name`` stored in ``storage`` (opened from ``url``, named in the error)."""
    try:
        return optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        raise InputError(f"study '{name}'", "must exist in the storage", url,
                         "check 'calib study list' or pass --storage") from None


def stored_evaluations(study: optuna.Study, problem: Problem) -> list[Evaluation]:
    """Evaluations stored in ``study`` (to prefill the cache on resume)."""
    out = []
    for t in study.get_trials(deepcopy=False):
        if not is_evaluation(t) or any(p not in t.params for p in problem.space.paths):
            continue
        ua = t.user_attrs.get("evaluation", {})
        x = ua.get("x_internal") or problem.space.as_vector(problem.space.expand(t.params))
        if t.state == TrialState.COMPLETE:
            groups = dict(zip(problem.targets.group_names, t.values)) if len(t.values) > 1 else {}
            out.append(Evaluation(tuple(x), problem.space.expand(t.params), ua.get("features", {}),
                                  tuple(ua.get("residuals", [])), tuple(ua.get("prior_residuals", [])),
                                  float(ua.get("cost", t.values[0])), groups))
        else:
            out.append(Evaluation(tuple(x), problem.space.expand(t.params), {}, (), (), math.nan, {},
                                  failure=t.user_attrs["failure_reason"]))
    return out


def trials_table(study: optuna.Study) -> list[dict]:
    """Every trial as a JSON-ready row."""
    rows = []
    for t in study.get_trials(deepcopy=False):
        rows.append({"number": t.number, "state": t.state.name, "values": t.values, "params": t.params,
                     "failure_reason": t.user_attrs.get("failure_reason"),
                     "interrupted": t.number in set(study.user_attrs.get("retried_trial_numbers", [])),
                     "method": t.user_attrs.get("evaluation", {}).get("method")})
    return rows


def best_trial(study: optuna.Study):
    """Lowest-cost complete trial (for Pareto studies: lowest total of the objectives), or None."""
    done = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))]
    if not done:
        return None
    return min(done, key=lambda t: float(np.sum(t.values)))


def summary(study: optuna.Study) -> dict:
    trials = study.get_trials(deepcopy=False)
    best = best_trial(study)
    return {"study": study.study_name, "method": study.user_attrs.get("method"),
            "budget_n_trials": study.user_attrs.get("n_trials"),
            "n_evaluations": sum(1 for t in trials if is_evaluation(t)),
            "n_complete": sum(1 for t in trials if t.state == TrialState.COMPLETE),
            "n_failed_evaluations": sum(1 for t in trials if t.state == TrialState.FAIL and "failure_reason" in t.user_attrs),
            "n_interrupted": len(study.user_attrs.get("retried_trial_numbers", [])),
            "n_running": sum(1 for t in trials if t.state == TrialState.RUNNING),
            "best_cost": float(np.sum(best.values)) if best else None,
            "best_params_si": dict(best.params) if best else None,
            "spec_path": study.user_attrs.get("spec_path")}
