"""Trial writes for stored studies: one transaction per step, a budget the storage enforces, and
heartbeats so that only trials whose owner is dead are retried.

Optuna's own RDB path writes a trial in many transactions (one per parameter, per attribute, plus
the state), ~25 ms per trial of the 17-parameter rig study on SQLite. :class:`RdbTrials` writes the
same rows into Optuna's schema (its SQLAlchemy tables, so the columns are those of the installed
Optuna) in one transaction per step:

- :meth:`RdbTrials.claim`: under the study-row lock (PostgreSQL ``SELECT ... FOR UPDATE``, SQLite
  ``BEGIN IMMEDIATE``) fail trials whose heartbeat is older than :func:`grace_period_s` (flagged
  ``interrupted``) and queue each failed trial that had parameters and no reason once again
  (``WAITING``, system attributes ``fixed_params`` and ``failed_trial`` as Optuna's
  ``RetryFailedTrialCallback``), then pop a waiting trial or start a new one, only if the stored
  count (complete + failed evaluations + running + waiting) is below the study's ``n_trials``. The
  claimed trial gets its first heartbeat in the same transaction, so a running trial without one was
  left by a process that died inside the claim.
- :meth:`RdbTrials.write_params` before the evaluation (a retry needs them), :meth:`RdbTrials.finish`
  after it (state, values and user attributes together; refused if someone failed the trial as
  stale meanwhile, so no trial is finished twice), :meth:`RdbTrials.add_finished` for methods outside
  Optuna's loop (one finished trial per evaluation, committed before the next evaluation starts:
  nothing is lost on SIGKILL).

:class:`Heartbeats` refreshes the heartbeat of every trial the process is evaluating every
:data:`HEARTBEAT_INTERVAL_S` (one UPDATE for all of them). Time is the database's (``now()``), so
clocks of the machines running workers do not matter.

:class:`MemoryTrials` is the same interface over Optuna's public API for studies outside a database
(``optuna.create_study()`` in tests and notebooks): one process, no heartbeats.
"""
from __future__ import annotations

import datetime
import json
import math
import threading
import time

import optuna
import sqlalchemy as sa
import sqlalchemy.orm  # noqa: F401  (sa.orm.Session)
from optuna.distributions import distribution_to_json
from optuna.storages import RDBStorage
from optuna.trial import TrialState

from calib.common import optuna_private

HEARTBEAT_INTERVAL_S = 2.0
GRACE_PERIOD_S = 20.0   # 10 heartbeats: a worker busy in a long C call still beats (threads run)


def grace_period_s() -> float:
    """Seconds without a heartbeat after which a running trial's owner counts as dead:
    ``$CALIB_GRACE_PERIOD`` (seconds, e.g. longer over a slow link) or :data:`GRACE_PERIOD_S`."""
    import os

    raw = os.environ.get("CALIB_GRACE_PERIOD")
    try:
        value = float(raw) if raw else GRACE_PERIOD_S
    except ValueError:
        value = GRACE_PERIOD_S
    return max(value, 2 * HEARTBEAT_INTERVAL_S)


def _utcnow() -> datetime.datetime:
    return datetime.datetime.now(datetime.timezone.utc).replace(tzinfo=None)   # Optuna stores naive UTC


def is_evaluation(trial) -> bool:
    """True for trials that count toward the budget: complete ones and failed evaluations (with a reason)."""
    return trial.state == TrialState.COMPLETE or (trial.state == TrialState.FAIL and "failure_reason" in trial.user_attrs)


def is_interrupted(trial) -> bool:
    """A trial stopped by a crash or Ctrl-C (FAIL without a failure reason): retried once."""
    return trial.state == TrialState.FAIL and "failure_reason" not in trial.user_attrs


def counts_toward_budget(trial) -> bool:
    """Evaluations, and trials a worker is running or will run (the budget reserves them)."""
    return is_evaluation(trial) or trial.state in (TrialState.RUNNING, TrialState.WAITING)


def rdb_backend(study: optuna.Study) -> RDBStorage | None:
    """The :class:`RDBStorage` under ``study`` (Optuna wraps it in a cache), or None for other storages."""
    backend = optuna_private.backend_of(optuna_private.storage_of(study))
    return backend if isinstance(backend, RDBStorage) else None


def storage_name(study) -> str:
    """The URL of the storage of ``study`` as the user wrote it (password hidden), or "in-memory storage"."""
    backend = rdb_backend(study)
    if backend is None:
        return "in-memory storage"
    url = backend.engine.url
    if url.get_backend_name() == "postgresql":
        url = url.set(drivername="postgresql")
    return url.render_as_string(hide_password=True)


def trials_for(study: optuna.Study) -> "RdbTrials | MemoryTrials":
    backend = rdb_backend(study)
    return RdbTrials(study, backend) if backend is not None else MemoryTrials(study)


def live_trials(study: optuna.Study) -> list[int]:
    """Numbers of the trials of ``study`` being evaluated by a live process (heartbeat within
    :func:`grace_period_s`); a running trial without a live heartbeat is one a dead process left."""
    return trials_for(study).live()


def create_study_rows(storage, name: str, directions, user_attrs: dict) -> None:
    """Create study ``name`` with its ``directions`` and ``user_attrs`` in one transaction, so that a
    process killed while creating it leaves either no study or a complete one (Optuna's own
    ``create_study`` commits the row first, then one transaction per attribute). Other storages than
    an RDB one (in memory: one process) go through Optuna's public API.

    Raises
    ------
    optuna.exceptions.DuplicatedStudyError
        a study of that name exists."""
    from optuna.study import StudyDirection

    backend = optuna_private.backend_of(storage)
    wanted = [StudyDirection.MINIMIZE if d == "minimize" else StudyDirection.MAXIMIZE for d in directions]
    if not isinstance(backend, RDBStorage):
        study = optuna.create_study(storage=storage, study_name=name, directions=list(directions))
        for key, value in user_attrs.items():
            study.set_user_attr(key, value)
        return
    m = optuna_private.schema()
    try:
        with sa.orm.Session(backend.engine) as session, session.begin():
            row = m.StudyModel(study_name=name)
            session.add(row)
            session.flush()
            session.add_all([m.StudyDirectionModel(study_id=row.study_id, objective=i, direction=d)
                             for i, d in enumerate(wanted)])
            session.add_all([m.StudyUserAttributeModel(study_id=row.study_id, key=k, value_json=json.dumps(v))
                             for k, v in user_attrs.items()])
    except sa.exc.IntegrityError:
        raise optuna.exceptions.DuplicatedStudyError(name) from None


_ENGINES: dict[str, sa.engine.Engine] = {}


def _sqlite_file(engine: sa.engine.Engine) -> tuple[str, tuple[int, int]] | None:
    """(real path, (st_dev, st_ino)) of the SQLite file behind ``engine``, None for other databases."""
    import os

    database = engine.url.database
    if engine.dialect.name != "sqlite" or database in (None, "", ":memory:"):
        return None
    path = os.path.realpath(database)
    try:
        st = os.stat(path)
    except OSError:
        return None
    return path, (st.st_dev, st.st_ino)


def _writer_engine(backend: RDBStorage) -> sa.engine.Engine:
    """The engine for claims and writes: Optuna's own for PostgreSQL; for SQLite a second one whose
    transactions begin IMMEDIATE (the write lock first), so a claim's count and insert are one step
    (a deferred transaction that reads first fails to upgrade when another process wrote meanwhile)."""
    engine = backend.engine
    if engine.dialect.name != "sqlite":
        return engine
    url = engine.url.render_as_string(hide_password=False)
    if url not in _ENGINES:
        own = sa.create_engine(url, connect_args={"timeout": 30})

        @sa.event.listens_for(own, "connect")
        def _connect(dbapi_connection, _record):
            dbapi_connection.isolation_level = None   # SQLAlchemy emits BEGIN, as below
            cursor = dbapi_connection.cursor()
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA synchronous=NORMAL")
            cursor.close()

        @sa.event.listens_for(own, "begin")
        def _begin(connection):
            connection.exec_driver_sql("BEGIN IMMEDIATE")

        _ENGINES[url] = own
    return _ENGINES[url]


class RdbTrials:
    """Claims and one-transaction writes of trials of ``study`` in its RDB storage (module docstring)."""

    def __init__(self, study: optuna.Study, backend: RDBStorage):
        m = optuna_private.schema()
        self.study, self.backend, self.study_id = study, backend, optuna_private.study_id(study)
        self.engine = _writer_engine(backend)
        self.T, self.P = m.TrialModel.__table__, m.TrialParamModel.__table__
        self.V, self.U = m.TrialValueModel.__table__, m.TrialUserAttributeModel.__table__
        self.S, self.H = m.TrialSystemAttributeModel.__table__, m.TrialHeartbeatModel.__table__
        self.SU, self.ST = m.StudyUserAttributeModel.__table__, m.StudyModel.__table__
        self._value_repr = m.TrialValueModel.value_to_stored_repr
        self._maintained = -math.inf   # when this process last looked for dead trials (monotonic s)
        self._claimed: dict[int, optuna.trial.FrozenTrial] = {}
        self._file = _sqlite_file(backend.engine)   # (path, (st_dev, st_ino)) of a SQLite file, else None

    # -- the file and the study still there ----------------------------------------------------------
    def check_intact(self) -> None:
        """:class:`~calib.study.storage_faults.StorageFault` ``gone`` if the SQLite file this process writes
        was deleted or replaced (SQLite goes on writing into the unlinked file without an error)."""
        if self._file is None:
            return
        import os

        from calib.study.storage_faults import StorageFault

        path, identity = self._file
        try:
            st = os.stat(path)
        except OSError:
            st = None
        if st is None or (st.st_dev, st.st_ino) != identity:
            raise StorageFault("gone", storage_name(self.study), f"{path} {'deleted' if st is None else 'replaced'}")

    def _study_gone(self) -> Exception:
        from calib.study.storage_faults import StorageFault

        return StorageFault("gone", storage_name(self.study), f"study '{self.study.study_name}' was deleted",
                            fix="its trials are gone with it; run the study file again to start it anew")

    # -- the study lock and counts ----------------------------------------------------------------
    def _lock(self, conn) -> None:
        if conn.dialect.name != "sqlite":   # SQLite: BEGIN IMMEDIATE already holds the write lock
            conn.execute(sa.select(self.ST.c.study_id).where(self.ST.c.study_id == self.study_id).with_for_update())

    def _state(self, conn) -> tuple[int | None, int, int | None, int]:
        """(budget, counted, first waiting trial id, number of trials) in one statement; the study
        deleted meanwhile is a :class:`~calib.study.storage_faults.StorageFault`."""
        T, SU, ST = self.T, self.SU, self.ST
        mine = T.c.study_id == self.study_id
        live = T.c.state.in_([TrialState.COMPLETE, TrialState.RUNNING, TrialState.WAITING])
        row = conn.execute(sa.select(
            sa.select(sa.func.count()).select_from(ST).where(ST.c.study_id == self.study_id).scalar_subquery(),
            sa.select(SU.c.value_json).where((SU.c.study_id == self.study_id) & (SU.c.key == "n_trials"))
            .scalar_subquery(),
            sa.select(sa.func.count()).select_from(T).where(
                mine & (live | ((T.c.state == TrialState.FAIL) & self._has_reason()))).scalar_subquery(),
            sa.select(T.c.trial_id).where(mine & (T.c.state == TrialState.WAITING)).order_by(T.c.number).limit(1)
            .scalar_subquery(),
            sa.select(sa.func.count()).select_from(T).where(mine).scalar_subquery())).one()
        if row[0] == 0:
            raise self._study_gone()
        return (None if row[1] is None else int(json.loads(row[1])), row[2], row[3], row[4])

    def _has_reason(self):
        U = self.U
        return sa.exists().where((U.c.trial_id == self.T.c.trial_id) & (U.c.key == "failure_reason"))

    def _next_number(self, conn) -> int:
        T = self.T
        return conn.execute(sa.select(sa.func.count()).select_from(T).where(T.c.study_id == self.study_id)).scalar()

    def _insert_trial(self, conn, state, system_attrs=None, start=None, complete=None, number=None) -> int:
        trial_id = conn.execute(sa.insert(self.T).values(
            number=self._next_number(conn) if number is None else number, study_id=self.study_id, state=state,
            datetime_start=start, datetime_complete=complete)).inserted_primary_key[0]
        if system_attrs:
            conn.execute(sa.insert(self.S), [{"trial_id": trial_id, "key": k, "value_json": json.dumps(v)}
                                             for k, v in system_attrs.items()])
        return trial_id

    # -- stale and interrupted trials --------------------------------------------------------------
    def _params_of(self, conn, trial_id) -> dict:
        rows = conn.execute(sa.select(self.P.c.param_name, self.P.c.param_value, self.P.c.distribution_json)
                            .where(self.P.c.trial_id == trial_id)).all()
        out = {}
        for name, value, dist_json in rows:
            dist = optuna.distributions.json_to_distribution(dist_json)
            out[name] = dist.to_external_repr(value)
        return out

    def _running(self, conn) -> list[tuple[int, int, bool]]:
        """(trial id, number, live) of every running trial: live while its heartbeat is at most
        :func:`grace_period_s` old by the database's clock (the one definition of a live trial)."""
        T, H = self.T, self.H
        now = conn.execute(sa.select(sa.func.now())).scalar()
        now = now.replace(tzinfo=None) if isinstance(now, datetime.datetime) else datetime.datetime.fromisoformat(str(now))
        rows = conn.execute(sa.select(T.c.trial_id, T.c.number, H.c.heartbeat)
                            .select_from(T.outerjoin(H, H.c.trial_id == T.c.trial_id))
                            .where((T.c.study_id == self.study_id) & (T.c.state == TrialState.RUNNING))).all()
        grace = grace_period_s()
        return [(trial_id, number, beat is not None and (now - beat.replace(tzinfo=None)).total_seconds() <= grace)
                for trial_id, number, beat in rows]

    def live(self) -> list[int]:
        """Numbers of the running trials whose owner is alive (:meth:`_running`)."""
        with self.backend.engine.connect() as conn:
            return [number for _, number, live in self._running(conn) if live]

    def _fail_stale(self, conn) -> None:
        T = self.T
        for trial_id, _, live in self._running(conn):
            if live:
                continue   # its owner is alive
            conn.execute(sa.update(T).where(T.c.trial_id == trial_id).values(state=TrialState.FAIL,
                                                                             datetime_complete=_utcnow()))
            conn.execute(sa.insert(self.U).values(trial_id=trial_id, key="interrupted", value_json="true"))

    def _retry_failed(self, conn, room: int | None) -> None:
        """Queue once more (at most ``room``) failed trials that have parameters, no failure reason and no retry yet."""
        T, S = self.T, self.S
        retried = sa.select(S.c.value_json).join(T, T.c.trial_id == S.c.trial_id).where(
            (T.c.study_id == self.study_id) & (S.c.key == "failed_trial"))
        done = {int(v) for v in conn.execute(retried).scalars()}
        legacy = conn.execute(sa.select(self.SU.c.value_json).where(   # studies retried before heartbeats
            (self.SU.c.study_id == self.study_id) & (self.SU.c.key == "retried_trial_numbers"))).scalar()
        done |= set(json.loads(legacy)) if legacy else set()
        rows = conn.execute(sa.select(T.c.trial_id, T.c.number).where(
            (T.c.study_id == self.study_id) & (T.c.state == TrialState.FAIL) & ~self._has_reason())
            .order_by(T.c.number)).all()
        for trial_id, number in rows:
            if room is not None and room <= 0:
                return
            if number in done:
                continue
            params = self._params_of(conn, trial_id)
            if params:
                self._insert_trial(conn, TrialState.WAITING, {"fixed_params": params, "failed_trial": number,
                                                              "retry_history": [number]})
                room = None if room is None else room - 1

    # -- the steps of one trial ----------------------------------------------------------------------
    def claim(self) -> int | None:
        """Start a trial if the stored count allows it (module docstring); its id, or None.

        Dead trials are looked for at most once per heartbeat interval, and always before saying no."""
        self.check_intact()
        with self.engine.begin() as conn:
            self._lock(conn)
            due = time.monotonic() - self._maintained >= HEARTBEAT_INTERVAL_S
            trial_id = self._claim(conn, maintain=due)
            if trial_id is None and not due:
                trial_id = self._claim(conn, maintain=True)
            if trial_id is not None:
                conn.execute(sa.insert(self.H).values(trial_id=trial_id, heartbeat=sa.func.now()))
        return trial_id

    def _claim(self, conn, maintain: bool) -> int | None:
        T = self.T
        if maintain:
            self._maintained = time.monotonic()
            self._fail_stale(conn)
        budget, counted, waiting, number = self._state(conn)
        room = None if budget is None else budget - counted
        if maintain and (room is None or room > 0):
            self._retry_failed(conn, room)
            budget, counted, waiting, number = self._state(conn)
            room = None if budget is None else budget - counted
        if waiting is not None:
            conn.execute(sa.update(T).where(T.c.trial_id == waiting).values(state=TrialState.RUNNING,
                                                                            datetime_start=_utcnow()))
            number = conn.execute(sa.select(T.c.number).where(T.c.trial_id == waiting)).scalar()
            attrs = {k: json.loads(v) for k, v in conn.execute(
                sa.select(self.S.c.key, self.S.c.value_json).where(self.S.c.trial_id == waiting)).all()}
            self._remember(waiting, number, attrs)
            return waiting
        if room is not None and room <= 0:
            return None
        trial_id = self._insert_trial(conn, TrialState.RUNNING, start=_utcnow(), number=number)
        self._remember(trial_id, number, {})
        return trial_id

    def _remember(self, trial_id: int, number: int, system_attrs: dict) -> None:
        self._claimed[trial_id] = optuna.trial.FrozenTrial(
            number, TrialState.RUNNING, None, datetime.datetime.now(), None, {}, {}, {}, system_attrs, {}, trial_id)

    def claimed(self, trial_id: int) -> optuna.trial.FrozenTrial:
        """The trial this process just claimed, as Optuna would read it back (no parameters yet), without
        reading it back (a ~6 ms ORM query on PostgreSQL)."""
        return self._claimed.pop(trial_id)

    def unfinished(self) -> int:
        """Running and waiting trials of the study (any process)."""
        T = self.T
        with self.engine.begin() as conn:
            return conn.execute(sa.select(sa.func.count()).select_from(T).where(
                (T.c.study_id == self.study_id) & T.c.state.in_([TrialState.RUNNING, TrialState.WAITING]))).scalar()

    def _param_rows(self, trial_id, params: dict, dists: dict) -> list[dict]:
        return [{"trial_id": trial_id, "param_name": k, "param_value": dists[k].to_internal_repr(v),
                 "distribution_json": distribution_to_json(dists[k])} for k, v in params.items()]

    def write_params(self, trial_id: int, params: dict, dists: dict) -> None:
        with self.engine.begin() as conn:
            conn.execute(sa.insert(self.P), self._param_rows(trial_id, params, dists))

    def _finish_rows(self, conn, trial_id, values, user_attrs) -> None:
        if values:
            rows = []
            for i, v in enumerate(values):
                stored, kind = self._value_repr(float(v))
                rows.append({"trial_id": trial_id, "objective": i, "value": stored, "value_type": kind})
            conn.execute(sa.insert(self.V), rows)
        if user_attrs:
            conn.execute(sa.insert(self.U), [{"trial_id": trial_id, "key": k, "value_json": json.dumps(v)}
                                             for k, v in user_attrs.items()])

    def finish(self, trial_id: int, state: TrialState, values, user_attrs: dict) -> bool:
        """Finish a claimed trial; False (nothing written) if it is no longer running (failed as stale)."""
        T = self.T
        with self.engine.begin() as conn:
            done = conn.execute(sa.update(T).where((T.c.trial_id == trial_id) & (T.c.state == TrialState.RUNNING))
                                .values(state=state, datetime_complete=_utcnow()))
            if done.rowcount != 1:
                return False
            self._finish_rows(conn, trial_id, values if state == TrialState.COMPLETE else None, user_attrs)
        return True

    def add_finished(self, params: dict, dists: dict, state: TrialState, values, user_attrs: dict) -> None:
        """Store an evaluation made outside Optuna's loop as one finished trial, in one transaction."""
        self.check_intact()
        now = _utcnow()
        with self.engine.begin() as conn:
            self._lock(conn)
            if conn.execute(sa.select(self.ST.c.study_id).where(self.ST.c.study_id == self.study_id)).first() is None:
                raise self._study_gone()
            trial_id = self._insert_trial(conn, state, start=now, complete=now)
            conn.execute(sa.insert(self.P), self._param_rows(trial_id, params, dists))
            self._finish_rows(conn, trial_id, values if state == TrialState.COMPLETE else None, user_attrs)

    def beat(self, trial_ids) -> None:
        if trial_ids:
            with self.engine.begin() as conn:
                conn.execute(sa.update(self.H).where(self.H.c.trial_id.in_(list(trial_ids)))
                             .values(heartbeat=sa.func.now()))


class MemoryTrials:
    """:class:`RdbTrials`' interface over Optuna's public API, for a study in memory (one process)."""

    def __init__(self, study: optuna.Study):
        self.study = study

    def _budget(self):
        return self.study.user_attrs.get("n_trials")

    def claim(self) -> int | None:
        trials = self.study.get_trials(deepcopy=False)
        done = {t.system_attrs["failed_trial"] for t in trials if "failed_trial" in t.system_attrs}
        budget = self._budget()
        room = None if budget is None else budget - sum(1 for t in trials if counts_toward_budget(t))
        for t in trials:
            if room is not None and room <= 0:
                break
            if t.state == TrialState.FAIL and "failure_reason" not in t.user_attrs and t.params and t.number not in done:
                room = None if room is None else room - 1
                self.study.enqueue_trial(dict(t.params))
                queued = self.study.get_trials(deepcopy=False, states=(TrialState.WAITING,))[-1]
                optuna_private.storage_of(self.study).set_trial_system_attr(optuna_private.trial_id(queued), "failed_trial",
                                                                          t.number)
        waiting = self.study.get_trials(deepcopy=False, states=(TrialState.WAITING,))
        if not waiting and budget is not None and sum(
                1 for t in self.study.get_trials(deepcopy=False) if counts_toward_budget(t)) >= budget:
            return None
        return optuna_private.trial_id(self.study.ask())

    def unfinished(self) -> int:
        return len(self.study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)))

    def check_intact(self) -> None:
        pass

    def live(self) -> list[int]:
        """Running trials (one process: they are this one's)."""
        return [t.number for t in self.study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))]

    def claimed(self, trial_id: int) -> optuna.trial.FrozenTrial:
        return optuna_private.storage_of(self.study).get_trial(trial_id)

    def write_params(self, trial_id, params, dists) -> None:
        storage = optuna_private.storage_of(self.study)
        for k, v in params.items():
            storage.set_trial_param(trial_id, k, dists[k].to_internal_repr(v), dists[k])

    def finish(self, trial_id, state, values, user_attrs) -> bool:
        storage = optuna_private.storage_of(self.study)
        for k, v in user_attrs.items():
            storage.set_trial_user_attr(trial_id, k, v)
        return storage.set_trial_state_values(trial_id, state, list(values) if state == TrialState.COMPLETE else None)

    def add_finished(self, params, dists, state, values, user_attrs) -> None:
        from optuna.trial import create_trial

        self.study.add_trial(create_trial(params=params, distributions=dists, state=state, user_attrs=user_attrs,
                                          values=list(values) if state == TrialState.COMPLETE else None))

    def beat(self, trial_ids) -> None:
        pass


class Heartbeats:
    """A thread refreshing the heartbeats of the trials this process evaluates (``add``/``discard``)."""

    def __init__(self, trials, interval: float = HEARTBEAT_INTERVAL_S):
        self.trials, self.interval = trials, interval
        self.ids: set[int] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="calib-heartbeat", daemon=True)

    def __enter__(self) -> "Heartbeats":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    def add(self, trial_id: int) -> None:
        with self._lock:
            self.ids.add(trial_id)

    def discard(self, trial_id: int) -> None:
        with self._lock:
            self.ids.discard(trial_id)

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            with self._lock:
                ids = set(self.ids)
            try:
                self.trials.beat(ids)
            except sa.exc.SQLAlchemyError:   # the database is briefly away: the next beat may reach it
                continue
