"""What can go wrong with a study's storage, named in one line with its fix.

Every database error a command meets (opening the storage, a driver's claims and writes, a read
command) is classified here, once, into one of :data:`KINDS` and raised as a :class:`StorageFault`
(a :class:`~core.errors.CalibError`: one line on stderr, exit code 2, no traceback):

- ``corrupt``: the SQLite file is damaged or is not a database;
- ``full``: the disk (or the PostgreSQL server's) is full;
- ``locked``: another process held the SQLite write lock longer than the 30 s wait;
- ``readonly``: the SQLite file or its folder cannot be written;
- ``gone``: the SQLite file was deleted or replaced while this process used it, or the study was
  deleted (``calib study delete``) under a running driver;
- ``unreachable``: the PostgreSQL server refused, dropped or restarted the connection.

A driver stopped by a fault has committed every evaluation before it (one transaction per trial,
:mod:`calib.study.trial_store`); the message says how many of this run's are in the storage and how to
continue. Anything else from the database driver stays a ``database error`` with its first line.
"""
from __future__ import annotations

import errno
import logging
import sqlite3

from core.errors import CalibError



class _CleanupNoise(logging.Filter):
    """psycopg logs "error ignored terminating <psycopg.Pipeline [BAD]>: ..." when it closes a connection the
    server dropped; with no handler configured, Python's last-resort handler prints it on stderr beside the
    one line that names the fault (it once failed the one-line check of the server-gone test). Those are
    cleanups of a fault already reported: dropped; every other psycopg record passes."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("error ignored")


def quiet_driver_cleanup() -> None:
    """Install the :class:`_CleanupNoise` filter on psycopg's logger (once; idempotent)."""
    logger = logging.getLogger("psycopg")
    if not any(isinstance(f, _CleanupNoise) for f in logger.filters):
        logger.addFilter(_CleanupNoise())


KINDS = ("corrupt", "full", "locked", "readonly", "gone", "unreachable", "error")

_WHAT = {
    "corrupt": "the database file is damaged or not a SQLite database",
    "full": "the disk is full",
    "locked": "the database stayed locked by another process for more than 30 s",
    "readonly": "the database file or its folder is not writable",
    "gone": "the database file or the study was deleted or replaced while this process used it",
    "unreachable": "the database server cannot be reached or closed the connection",
    "error": "database error",
}
_FIX = {
    "corrupt": "move it away and restore a backup, or pass another --storage for a new study "
               "('sqlite3 FILE .recover' may save its trials)",
    "full": "free disk space, then 'calib study resume NAME' continues from the committed trials",
    "locked": "if no other calib process uses it, copy it to a local disk (network file systems break SQLite's locks)",
    "readonly": "make the file and its folder writable (SQLite writes FILE-wal and FILE-shm beside it) or pass another "
                "--storage",
    "gone": "what was written to it since is lost; run the study file again",
    "unreachable": "check that the server runs and the database exists (PostgreSQL: createdb DBNAME); 'calib study "
                   "resume NAME' continues a stopped study from its committed trials",
    "error": "check the storage URL and the database, or pass another --storage",
}

# words of the messages of SQLite, PostgreSQL and their Python drivers, lower case, by kind
_WORDS = (
    ("corrupt", ("file is not a database", "database disk image is malformed", "malformed database schema",
                 "file is encrypted or is not a database")),
    ("full", ("database or disk is full", "no space left on device", "could not extend file", "disk full")),
    ("locked", ("database is locked", "database table is locked")),
    ("gone", ("attempt to write a readonly database", "study was deleted")),   # SQLITE_READONLY_DBMOVED: see below
    ("readonly", ("readonly database", "read-only file system", "unable to open database file",
                  "permission denied")),
    ("unreachable", ("connection refused", "could not connect", "server closed the connection",
                     "terminating connection", "connection to server", "the database system is shutting down",
                     "the database system is starting up", "consuming input failed", "connection is closed",
                     "connection timeout", "timeout expired", "no route to host", "name or service not known",
                     "does not exist", "password authentication failed", "connection reset")),
)
_ERRNO = {errno.ENOSPC: "full", errno.EDQUOT: "full", errno.EROFS: "readonly", errno.EACCES: "readonly",
          errno.ENOENT: "gone", errno.EIO: "corrupt"}


class StorageFault(CalibError):
    """A classified storage error (:data:`KINDS`): ``kind``, the storage ``url``, the driver's first
    line ``detail`` and, for a driver that stopped, what it had committed (``committed``)."""

    def __init__(self, kind: str, url: str, detail: str, committed: str = "", fix: str | None = None):
        self.kind, self.url, self.detail, self.committed = kind, url, detail, committed
        self.fix = fix or _FIX[kind]
        lead = f"storage '{url}': {_WHAT[kind]}" + (f" ({detail})" if detail else "")
        super().__init__(lead + (f"; {committed}" if committed else "") + f"; {self.fix}")

    def __reduce__(self):
        return (type(self), (self.kind, self.url, self.detail, self.committed, self.fix))

    def stopped(self, study_name: str, n_committed: int) -> "StorageFault":
        """The same fault met by a driver of study ``study_name`` that had committed ``n_committed``
        evaluations of its run: says so, and names the study in the fix."""
        if self.kind == "gone":
            committed = f"the run of study '{study_name}' stopped after {n_committed} evaluation(s)"
        else:
            committed = (f"the run of study '{study_name}' stopped; its {n_committed} evaluation(s) before are "
                         "committed")
        return StorageFault(self.kind, self.url, self.detail, committed, self.fix.replace("NAME", study_name))


def first_line(exc: BaseException) -> str:
    """The first lines of a database error, joined (drivers print multi-line messages with hints)."""
    orig = getattr(exc, "orig", None) or exc
    text = " ".join(line.strip() for line in str(orig).splitlines()
                    if line.strip() and not line.strip().startswith(("(", "[SQL", "HINT", "DETAIL", "Is the server")))
    return text[:240] or type(orig).__name__


def is_storage_error(exc: BaseException) -> bool:
    """True for an error raised by the database or its driver (not by the program's own logic)."""
    import sqlalchemy

    if isinstance(exc, StorageFault):
        return True
    if isinstance(exc, (sqlalchemy.exc.SQLAlchemyError, sqlite3.Error)):
        return not isinstance(exc, (sqlalchemy.exc.ArgumentError, sqlalchemy.exc.NoSuchModuleError))
    if isinstance(exc, OSError) and exc.errno in _ERRNO:
        return True
    try:
        import psycopg
    except ImportError:
        return False
    return isinstance(exc, psycopg.Error)


def classify(exc: BaseException, url: str) -> StorageFault:
    """The :class:`StorageFault` of database error ``exc`` met on the storage ``url``."""
    if isinstance(exc, StorageFault):
        return exc
    detail = first_line(exc)
    orig = getattr(exc, "orig", None) or exc
    text = f"{detail} {orig!r}".lower()
    kind = "error"
    sqlstate = getattr(orig, "sqlstate", None) or getattr(orig, "pgcode", None)
    if isinstance(orig, OSError) and orig.errno in _ERRNO:
        kind = _ERRNO[orig.errno]
    elif sqlstate == "53100":
        kind = "full"
    elif sqlstate and sqlstate.startswith(("08", "57P")):
        kind = "unreachable"
    else:
        kind = next((k for k, words in _WORDS if any(w in text for w in words)), "error")
    if kind == "gone" and url.startswith("sqlite:///") and sqlite_file_intact(url):
        kind = "readonly"   # SQLite says "readonly database" both for a moved file and a read-only one
    if kind == "unreachable" and url.startswith("sqlite"):
        kind = "readonly" if "unable to open" in text else "error"
    return StorageFault(kind, url, detail)


def sqlite_file_intact(url: str, identity: tuple | None = None) -> bool:
    """True while the SQLite file of ``url`` exists (and, given its ``identity``, is still that file)."""
    import os

    path = url[len("sqlite:///"):]
    try:
        st = os.stat(path)
    except OSError:
        return False
    return identity is None or (st.st_dev, st.st_ino) == identity
