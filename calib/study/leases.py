"""One driver per study for the sequential methods (least_squares, casadi, gp).

A sequential method is one optimizer path: two processes driving it would evaluate the same points
twice (each has its own cache) and interleave two searches. :func:`driver_lease` takes a lock that
the operating system or the database releases when the holder dies, so no grace period is needed
and a crash never leaves the study locked:

- PostgreSQL: a session advisory lock ``pg_try_advisory_lock(NAMESPACE, study_id)`` on a connection
  held for the run (the server drops it when the connection closes, including on SIGKILL);
- SQLite: ``flock`` on ``<database file>.study-<study_id>.lock`` next to the database file, named
  after the file's real path (:func:`lock_file`; the kernel drops it when the process exits); an
  in-memory database needs none (one process).
"""
from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

import sqlalchemy as sa

from calib.common import optuna_private
from calib.optimize import POPULATION_HINT
from calib.study.trial_store import rdb_backend
from core.errors import InputError

NAMESPACE = 0x63616C   # "cal": the first key of the advisory lock, the study id is the second



def _refused(study, method: str) -> InputError:
    from calib.study.storage import drivers

    recs = drivers(study)
    holder = (f"{recs[-1]['kind']} pid {recs[-1]['pid']} on {recs[-1]['host']} since {recs[-1]['started_utc']}"
              if recs else "another process")
    return InputError(f"study '{study.study_name}'", f"method {method} is sequential: one driver at a time, and "
                      "another process is driving this study now", holder,
                      f"wait for it (calib study status {study.study_name}) or stop it; {POPULATION_HINT}")


class LeaseHeld(Exception):
    """Another process holds the study's lease."""


@contextlib.contextmanager
def driver_lease(study, method: str):
    """Hold the study's driver lock for the block; :class:`InputError` if another process holds it."""
    try:
        with study_lease(study):
            yield
    except LeaseHeld:
        raise _refused(study, method) from None


def lock_file(database: str, study_id: int) -> Path:
    """The lock file of study ``study_id`` in the SQLite file ``database``: named after the file itself
    (its real path, symbolic links and relative paths resolved), so every path that reaches the same
    file reaches the same lock (a symlinked path once bypassed it). Two hard links of one file in
    different folders would still be two locks: do not hard-link study databases."""
    real = Path(os.path.realpath(database))
    return real.with_name(f"{real.name}.study-{study_id}.lock")


@contextlib.contextmanager
def study_lease(study):
    """Hold the study's lease (module docstring) for the block; :class:`LeaseHeld` if another process
    holds it. Sequential drivers hold it while they run; ``calib study delete`` while it deletes."""
    backend = rdb_backend(study)
    if backend is None or backend.engine.url.database in (None, "", ":memory:"):
        yield
        return
    engine = backend.engine
    if engine.dialect.name == "postgresql":
        with engine.connect() as conn:
            got = conn.execute(sa.text("SELECT pg_try_advisory_lock(:a, :b)"),
                               {"a": NAMESPACE, "b": optuna_private.study_id(study)}).scalar()
            conn.commit()
            if not got:
                raise LeaseHeld()
            try:
                yield
            finally:
                conn.execute(sa.text("SELECT pg_advisory_unlock(:a, :b)"), {"a": NAMESPACE, "b": optuna_private.study_id(study)})
                conn.commit()
        return
    fd = os.open(lock_file(engine.url.database, optuna_private.study_id(study)), os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise LeaseHeld() from None
        yield
    finally:
        os.close(fd)   # closing the descriptor releases the lock
