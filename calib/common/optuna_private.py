"""The one door to Optuna's private names: nothing else in the project names an underscore attribute
or module of Optuna (tests/calib/test_optuna_door.py greps for them).

Why private names at all: measured by bench/bench_storage.py (2 cores, load 2.3-3.6, Optuna 5.1.0),
Optuna's public trial writes (``ask``, one ``set_trial_param`` per parameter, one ``set_user_attr``
per attribute, ``tell``) take 57 ms per trial of the 3-DOF TPE study (56 % of its wall time) and
33 ms per trial of the 17-parameter rig study, against 15.5 ms (17 %) and 3.5 ms for the
one-transaction writes of :class:`calib.study.trial_store.RdbTrials`. Writing Optuna's own tables keeps
every stored study readable by Optuna and its tools. What this module relies on, by Optuna version (pinned in pyproject.toml):

- the schema: ``optuna.storages._rdb.models`` and the tables and columns in :data:`TABLES`;
- ``Study._storage`` (the study's storage, a ``_CachedStorage`` around an ``RDBStorage`` whose
  ``_backend`` it keeps), ``Study._study_id``, ``Study._thread_local.cached_all_trials`` (the trial
  list ``Study.ask`` clears before a sampler reads the storage anew);
- ``Trial._trial_id``, ``Trial._cached_frozen_trial`` (the trial as proposed), ``Trial.storage``,
  ``FrozenTrial._trial_id``.

:func:`check` names whichever of these the installed Optuna lacks; the test suite calls it, so an
Optuna release that changes one fails loudly, naming it, instead of corrupting stored studies.
"""
from __future__ import annotations

import copy

import optuna

# table model -> the columns calib.study.trial_store reads or writes
TABLES = {
    "StudyModel": ("study_id", "study_name"),
    "StudyDirectionModel": ("study_id", "objective", "direction"),
    "StudyUserAttributeModel": ("study_id", "key", "value_json"),
    "TrialModel": ("trial_id", "number", "study_id", "state", "datetime_start", "datetime_complete"),
    "TrialParamModel": ("trial_id", "param_name", "param_value", "distribution_json"),
    "TrialValueModel": ("trial_id", "objective", "value", "value_type"),
    "TrialUserAttributeModel": ("trial_id", "key", "value_json"),
    "TrialSystemAttributeModel": ("trial_id", "key", "value_json"),
    "TrialHeartbeatModel": ("trial_id", "heartbeat"),
}
STUDY_ATTRS = ("_storage", "_study_id", "_thread_local")
TRIAL_ATTRS = ("_trial_id", "_cached_frozen_trial", "storage")


def schema():
    """Optuna's SQLAlchemy models (the tables its RDB storage reads)."""
    from optuna.storages._rdb import models

    return models


def storage_of(study: optuna.Study):
    """The storage object ``study`` reads and writes (Optuna wraps an RDB storage in a cache)."""
    return study._storage


def backend_of(storage):
    """The storage under Optuna's cache wrapper (``_CachedStorage._backend``), else ``storage`` itself."""
    return getattr(storage, "_backend", storage)


def study_id(study: optuna.Study) -> int:
    return study._study_id


def trial_id(trial) -> int:
    """The storage id of an ``optuna.Trial`` or ``FrozenTrial`` (unique across studies, unlike ``number``)."""
    return trial._trial_id


def proposed(trial: optuna.Trial) -> optuna.trial.FrozenTrial:
    """A copy of ``trial`` as the sampler proposed it, without reading it back from the database."""
    return copy.copy(trial._cached_frozen_trial)


class _Claimed:
    """Stands in for the study's storage while Optuna builds the Trial of a trial this process just
    claimed: that trial is answered from memory, everything else goes to the real storage."""

    def __init__(self, storage, frozen):
        self._storage, self._frozen = storage, frozen

    def get_trial(self, tid):
        return self._frozen if tid == self._frozen._trial_id else self._storage.get_trial(tid)

    def __getattr__(self, name):
        return getattr(self._storage, name)


class _HeldParams:
    """Stands in for a trial's storage while the sampler suggests: parameter writes are collected
    (then stored by the caller in one transaction), everything else goes to the real storage."""

    def __init__(self, storage):
        self._storage, self.params = storage, {}

    def set_trial_param(self, tid, name, internal, distribution) -> None:
        self.params[name] = distribution.to_external_repr(internal)

    def __getattr__(self, name):
        return getattr(self._storage, name)


def propose(study: optuna.Study, frozen: optuna.trial.FrozenTrial, suggest) -> tuple[optuna.Trial, dict]:
    """The ``optuna.Trial`` of the claimed trial ``frozen`` (``study.sampler`` already its own) and the
    parameters ``suggest(trial)`` drew, held back from the storage: (trial, {name: external value}).
    The trial is built from ``frozen`` without reading it back."""
    study._thread_local.cached_all_trials = None   # what Study.ask does first: the sampler reads the storage anew
    real = study._storage
    study._storage = _Claimed(real, frozen)
    try:
        trial = optuna.Trial(study, frozen._trial_id)
    finally:
        study._storage = real
    held = _HeldParams(real)
    trial.storage = held
    try:
        suggest(trial)
    finally:
        trial.storage = real
    return trial, held.params


def check() -> list[str]:
    """What of the above the installed Optuna lacks (empty: all there), each named."""
    missing = []
    try:
        models = schema()
    except ImportError as exc:
        return [f"optuna.storages._rdb.models cannot be imported ({exc})"]
    for name, columns in TABLES.items():
        model = getattr(models, name, None)
        if model is None:
            missing.append(f"optuna.storages._rdb.models.{name}")
            continue
        have = set(model.__table__.columns.keys())
        missing += [f"column {model.__table__.name}.{c} ({name})" for c in columns if c not in have]
    if not callable(getattr(getattr(models, "TrialValueModel", None), "value_to_stored_repr", None)):
        missing.append("optuna.storages._rdb.models.TrialValueModel.value_to_stored_repr")
    study = optuna.create_study(storage=optuna.storages.RDBStorage("sqlite:///:memory:"))
    for attr in STUDY_ATTRS:
        if not hasattr(study, attr):
            missing.append(f"optuna.Study.{attr}")
    if hasattr(study, "_thread_local") and not hasattr(study._thread_local, "cached_all_trials"):
        missing.append("optuna.Study._thread_local.cached_all_trials")
    if hasattr(study, "_storage") and not hasattr(study._storage, "_backend"):
        missing.append("optuna.storages._CachedStorage._backend (the RDB storage under the cache)")
    trial = study.ask()
    for attr in TRIAL_ATTRS:
        if not hasattr(trial, attr):
            missing.append(f"optuna.Trial.{attr}")
    if not hasattr(study.get_trials(deepcopy=False)[0], "_trial_id"):
        missing.append("optuna.trial.FrozenTrial._trial_id")
    return missing
