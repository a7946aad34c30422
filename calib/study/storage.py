"""Study persistence on Optuna storages (SQLite file by default, any SQLAlchemy URL).

A calibration study is one Optuna study named like the study file's ``[study] name``; its user
attributes hold the study file's path and text, the method, the budget and the parameter paths. Every
evaluation is one trial: parameters in SI (Optuna ``FloatDistribution`` over the bounds, ``log`` on a
log scale), value = chi-square cost (or one value per target group in Pareto mode), user attributes
``features`` (SI), ``residuals`` and, for a failed evaluation, ``failure_reason`` (trial state FAIL).
Trials are written by :mod:`calib.study.trial_store` (one transaction per step, the budget enforced by the
storage, heartbeats): a trial whose owner died is marked FAIL with ``interrupted = True`` and retried
once by whichever worker claims next. Every driver (run, resume, worker) records itself in a study
system attribute ``calib:driver:<id>``, from which :func:`reproducibility` says whether the trials
follow from the seed and the worker count alone.
"""
from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path

import numpy as np
import optuna
import sqlalchemy
from optuna.distributions import FloatDistribution
from optuna.trial import TrialState

from calib.common import optuna_private
from calib.optimize.optuna_methods import distributions, trial_values
from calib.problem.objective import Evaluation, Problem
from calib.study.trial_store import counts_toward_budget, is_evaluation, is_interrupted, trials_for  # noqa: F401
from core.errors import CalibError, InputError


DIALECTS = ("sqlite", "postgresql")
POSTGRES_DRIVER_FIX = "pip install -e '.[postgres]' (installs psycopg 3)"


def storage_engine_url(url: str) -> str:
    """``url`` with the PostgreSQL driver made explicit: ``postgresql://`` means psycopg 3 here (the
    ``postgres`` extra), where SQLAlchemy 2 alone would look for psycopg2. Other dialects than
    SQLite and PostgreSQL are refused: the coordination of workers (claims, leases) is written for those."""
    from sqlalchemy.engine import make_url

    parsed = make_url(url)
    backend, driver = parsed.get_backend_name(), parsed.get_driver_name()
    if backend not in DIALECTS:
        raise InputError("storage", f"must be a SQLite or PostgreSQL URL (dialects {list(DIALECTS)})", url,
                         'write "sqlite:///out/studies.db" or "postgresql://user@host/db"')
    if backend != "postgresql":
        return url
    wanted = {"psycopg2": "psycopg2", "psycopg": "psycopg"}.get(driver, driver)
    if "+" not in parsed.drivername:
        wanted = "psycopg"
    import importlib.util

    if importlib.util.find_spec(wanted) is None:
        raise InputError("storage", f"a PostgreSQL URL needs the database driver package '{wanted}'", url,
                         POSTGRES_DRIVER_FIX if wanted == "psycopg" else f"pip install {wanted}")
    return parsed.set(drivername=f"postgresql+{wanted}").render_as_string(hide_password=False)


def open_storage(url: str, create: bool = True):
    """An Optuna RDB storage for ``url``. ``create``: a new SQLite file (and its folder) may be made and
    a new database's tables created; without it (every command that only reads or continues a study)
    the SQLite file must exist and be a study database, and nothing is created.

    Every way this can fail for the user (no driver, a folder that cannot be made, a server that
    refuses, a damaged file) is a :class:`~core.errors.CalibError` of one line
    (:mod:`calib.study.storage_faults`)."""
    from calib.study.storage_faults import classify, quiet_driver_cleanup

    engine_url = storage_engine_url(url)
    if url.startswith("postgresql"):
        quiet_driver_cleanup()
    if url.startswith("sqlite:///") and url != "sqlite:///:memory:":
        path = Path(url[len("sqlite:///"):])
        if not create:
            _check_study_file(path, url)
        else:
            from core.outputs import ensure_folder

            ensure_folder(path.parent, f"storage '{url}'")
    kwargs = {"connect_args": {"timeout": 30}} if url.startswith("sqlite") else {"pool_pre_ping": True}
    for attempt in range(5):
        try:
            storage = optuna.storages.RDBStorage(engine_url, engine_kwargs=kwargs)
            break
        except Exception as exc:  # sqlalchemy raises many types for a bad server, database or file
            text = str(exc).lower()
            if attempt < 4 and any(w in text for w in ("already exists", "unique constraint", "duplicate key")):
                time.sleep(0.2 * (attempt + 1))   # two processes made a new database's schema at once
                continue
            raise classify(exc, url) from None
    if url.startswith("sqlite"):
        # WAL with synchronous=NORMAL: 4x fewer fsyncs per trial (measured 50 -> 12 ms per trial here) and
        # still durable when the process is killed (only a power cut can lose the last commits).
        sqlalchemy.event.listen(storage.engine, "connect", _sqlite_pragmas)
        storage.engine.dispose()
    return storage


def _check_study_file(path: Path, url: str) -> None:
    """The SQLite file ``path`` exists and holds Optuna's tables (read only: an empty or foreign file is
    refused, never initialised as a new storage)."""
    import sqlite3
    from urllib.parse import quote

    from calib.study.storage_faults import StorageFault, classify

    if not path.is_file():
        raise CalibError(f"storage '{url}': no such database file; run a study first or pass --storage")
    # without a -wal file everything is in the main file: read it as immutable, so that not even the -shm
    # file SQLite makes for a read of a WAL database is left beside a file that turns out to be damaged
    mode = "mode=ro" if Path(f"{path}-wal").exists() else "immutable=1"
    try:
        with contextlib.closing(sqlite3.connect(f"file:{quote(str(path))}?{mode}", uri=True, timeout=30)) as db:
            tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    except sqlite3.Error as exc:
        raise classify(exc, url) from None
    if "studies" not in tables:
        raise StorageFault("corrupt", url, "an empty file" if path.stat().st_size == 0 else "no study tables in it",
                           fix="it holds no studies: pass the --storage of your studies, or 'calib study run' a study "
                               "file to start a new database")


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.close()


def directions(problem: Problem, pareto: bool) -> list[str]:
    return ["minimize"] * (len(problem.targets.group_names) if pareto else 1)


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


def add_evaluation(study: optuna.Study, evaluation: Evaluation, problem: Problem, pareto: bool, method: str,
                   trials=None) -> None:
    """Record an evaluation made outside Optuna's ask/tell loop as a finished trial (one transaction)."""
    trials = trials or trials_for(study)
    state = TrialState.COMPLETE if evaluation.ok else TrialState.FAIL
    trials.add_finished(clipped_params(evaluation, problem), distributions(problem), state,
                        trial_values(evaluation, problem, pareto) if evaluation.ok else None,
                        evaluation_attrs(evaluation, method))


def count_evaluations(study: optuna.Study) -> int:
    return sum(1 for t in study.get_trials(deepcopy=False) if is_evaluation(t))


def record_driver(study: optuna.Study, kind: str, workers: int, method: str) -> str:
    """Note a driver of ``study`` (``kind`` run | resume | worker, its worker count): its own system
    attribute, so drivers starting together never overwrite each other's record."""
    import datetime
    import os
    import socket
    import uuid

    key = f"calib:driver:{uuid.uuid4().hex[:12]}"
    optuna_private.storage_of(study).set_study_system_attr(optuna_private.study_id(study), key, {
        "kind": kind, "workers": int(workers), "method": method, "host": socket.gethostname(), "pid": os.getpid(),
        "evaluations_at_start": count_evaluations(study),
        "started_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="microseconds")})
    return key


def drivers(study: optuna.Study) -> list[dict]:
    """Every driver recorded by :func:`record_driver`, oldest first."""
    recs = [v for k, v in optuna_private.storage_of(study).get_study_system_attrs(optuna_private.study_id(study)).items()
            if k.startswith("calib:driver:")]
    return sorted(recs, key=lambda r: r["started_utc"])


SEQUENTIAL_REPLAY = ("least_squares", "casadi")   # deterministic from nominal; a resumed run replays the cache


def reproducibility(study: optuna.Study) -> tuple[bool, str]:
    """Whether the stored trials follow from the study file's seed and the worker count alone, and why."""
    recs = drivers(study)
    method = study.user_attrs.get("method")
    if not recs:
        return False, "no driver recorded (a study from before drivers were recorded)"
    first = recs[0]
    if len(recs) == 1:
        return True, (f"one driver ({first['kind']}, --workers {first['workers']}): the same seed and worker count "
                      "give the same trials")
    if method in SEQUENTIAL_REPLAY:
        return True, (f"{len(recs)} drivers, one at a time ({method} is sequential and replays its stored "
                      "evaluations): the same seed gives the same trials")
    kinds = "; ".join(f"{r['kind']} --workers {r['workers']} on {r['host']} at {r['evaluations_at_start']} evaluations"
                      for r in recs)
    return False, f"not reproducible: {len(recs)} drivers ({kinds}); the trials depend on when each started"


def create_study(storage, spec, problem: Problem, pareto: bool) -> optuna.Study:
    """Create the Optuna study for ``spec`` with its definition, in one transaction (an existing one of
    that name is an error: use resume, or delete it)."""
    from calib.study.trial_store import create_study_rows

    exists = InputError(f"study '{spec.name}'", "already exists in the storage", spec.storage,
                        f"run 'calib study resume {spec.name}', delete it (calib study delete {spec.name}) or "
                        "rename the study")
    if spec.name in {s.study_name for s in optuna.get_all_study_summaries(storage, include_best_trial=False)}:
        raise exists
    attrs = {"spec_path": spec.path, "spec_text": spec.text, "targets_path": spec.targets_path,
             "targets_text": spec.targets_text, "method": spec.method, "n_trials": spec.n_trials, "seed": spec.seed,
             "parameter_paths": list(problem.space.paths),
             "parameter_units": {p.path: p.unit for p in problem.space.parameters},
             "target_names": list(problem.targets.names),
             "groups": list(problem.targets.group_names), "pareto": pareto,
             "regularization_weight": problem.prior.weight}
    try:
        create_study_rows(storage, spec.name, directions(problem, pareto), attrs)
    except optuna.exceptions.DuplicatedStudyError:   # another process created it meanwhile
        raise exists from None
    return optuna.load_study(study_name=spec.name, storage=storage)


# what a study holds once created (create_study writes them in the transaction that makes the study)
DEFINITION_ATTRS = ("spec_path", "spec_text", "targets_path", "targets_text", "method", "n_trials", "seed")


def open_stored_study(storage, name: str, url: str, complete: bool = True) -> optuna.Study:
    """The Optuna study ``name`` stored in ``storage`` (opened from ``url``, named in the error);
    ``complete``: it must hold its definition (:func:`is_complete`), else the error says how to delete it."""
    try:
        study = optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        raise InputError(f"study '{name}'", "must exist in the storage", url,
                         "check 'calib study list' or pass --storage") from None
    if complete and not is_complete(study):
        raise half_created(study, url)
    return study


def is_complete(study: optuna.Study) -> bool:
    """True when the study holds its definition (a study made by an older version, or a run killed
    between Optuna creating the row and the attributes being written, may not)."""
    attrs = study.user_attrs
    return all(k in attrs for k in DEFINITION_ATTRS) and isinstance(attrs["spec_text"], str)


def half_created(study: optuna.Study, url: str) -> InputError:
    name = study.study_name
    return InputError(f"study '{name}'", "has no stored definition (its creation was interrupted before the study "
                      "file was stored), so it cannot be resumed, joined, exported or reported", url,
                      f"delete it (calib study delete {name} --storage {url}) and run its study file again")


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
                     "interrupted": is_interrupted(t),
                     "retry_of": t.system_attrs.get("failed_trial"),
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
    reproducible, why = reproducibility(study)
    best = best_trial(study)
    return {"study": study.study_name, "method": study.user_attrs.get("method"),
            "budget_n_trials": study.user_attrs.get("n_trials"),
            "n_evaluations": sum(1 for t in trials if is_evaluation(t)),
            "n_complete": sum(1 for t in trials if t.state == TrialState.COMPLETE),
            "n_failed_evaluations": sum(1 for t in trials if t.state == TrialState.FAIL and "failure_reason" in t.user_attrs),
            "n_interrupted": sum(1 for t in trials if is_interrupted(t)),
            "n_running": sum(1 for t in trials if t.state == TrialState.RUNNING),
            "best_cost": float(np.sum(best.values)) if best else None,
            "best_values_si": dict(best.params) if best else None,
            "units_si": study.user_attrs.get("parameter_units"),   # None for a study stored before it was kept
            "spec_path": study.user_attrs.get("spec_path"),
            "reproducible": reproducible, "reproducibility": why, "drivers": drivers(study)}
