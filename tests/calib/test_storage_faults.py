"""A damaged, full, deleted or unreachable storage is named in one line with its fix (calib/study/storage_faults.py);
a driver stops with what it committed, and a read command never creates or re-initialises a database."""
from __future__ import annotations

import os
import shlex
import shutil
import sqlite3
import subprocess
import time
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from calib.study.runner import run_study
from calib.study.storage import count_evaluations, open_storage
from calib.study.spec import read_study_file
from tests.calib.conftest import cli_command, small_study

MODES = ["stick_mode_1_frequency", "stick_mode_2_frequency", "slip_drivetrain_frequency", "slip_brake_frequency"]
CORRUPT = "the database file is damaged or not a SQLite database"


@pytest.fixture(autouse=True)
def _quiet():
    optuna.logging.set_verbosity(optuna.logging.WARNING)


def _stored(tmp_path, name="faults", n_trials=6) -> Path:
    db = tmp_path / "good.db"
    run_study(read_study_file(small_study(tmp_path, name=name, method="optuna-random", n_trials=n_trials, use=MODES),
                              storage=f"sqlite:///{db}"))
    return db


def _one_line(code, err, *words):
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)


def test_a_truncated_or_foreign_file_is_named_damaged_by_every_read_command(tmp_path, cli):
    good = _stored(tmp_path)
    data = good.read_bytes()
    cases = {"truncated.db": (data[: len(data) // 2], "database disk image is malformed"),
             "garbage.db": (b"not a database " * 500, "file is not a database"),
             "empty.db": (b"", "an empty file")}
    for name, (content, words) in cases.items():
        (tmp_path / name).write_bytes(content)
        url = f"sqlite:///{tmp_path / name}"
        for argv in (["study", "list"], ["study", "status"], ["study", "resume", "faults", "--no-progress"],
                     ["study", "worker", "faults", "--no-progress"], ["compare", "faults"]):
            code, _, err = cli(*argv, "--storage", url)
            _one_line(code, err, f"storage '{url}': {CORRUPT} ({words})")
        assert (tmp_path / name).read_bytes() == content   # never re-initialised as an empty storage


def test_read_commands_never_create_a_database(tmp_path, cli):
    url = f"sqlite:///{tmp_path / 'none' / 'x.db'}"
    for argv in (["study", "list"], ["study", "status"], ["study", "resume", "x"], ["study", "delete", "x"],
                 ["study", "export", "x", "--out", str(tmp_path / "x.toml")]):
        code, _, err = cli(*argv, "--storage", url)
        _one_line(code, err, f"storage '{url}': no such database file")
    assert list(tmp_path.iterdir()) == []


def _unshare_available() -> bool:
    if shutil.which("unshare") is None:
        return False
    probe = subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c",
                            "mount -t tmpfs -o size=64k tmpfs /mnt && umount /mnt"], capture_output=True)
    return probe.returncode == 0


@pytest.mark.skipif(not _unshare_available(), reason="no user namespaces here to mount a tiny tmpfs "
                                                     "(test_a_full_disk_met_by_a_driver_is_one_line covers the path)")
def test_a_real_full_disk_stops_the_driver_with_one_line(tmp_path):
    """A 1 MB tmpfs (mounted in a user namespace of the test's own) fills up mid-run: the driver stops
    with one line naming the full disk and what it committed; the committed trials read back."""
    path = small_study(tmp_path, name="full", method="optuna-random", n_trials=100_000, use=MODES)
    disk = tmp_path / "disk"
    disk.mkdir()
    url = f"sqlite:///{disk / 's.db'}"
    run = shlex.join(cli_command("study", "run", str(path), "--storage", url, "--no-progress"))
    status = shlex.join(cli_command("study", "status", "full", "--storage", url, "--json"))
    script = f"mount -t tmpfs -o size=1000k tmpfs {disk} && cd {tmp_path} && {run} 2> err; echo $? > code; {status} > status.json"
    subprocess.run(["unshare", "--user", "--map-root-user", "--mount", "sh", "-c", script], timeout=300, check=True)
    code, err = int((tmp_path / "code").read_text()), (tmp_path / "err").read_text()
    _one_line(code, err, f"storage '{url}': the disk is full (database or disk is full); the run of study 'full' "
                         "stopped; its ", "evaluation(s) before are committed; free disk space, then 'calib study "
                                         "resume full' continues from the committed trials")
    import json
    import re

    committed = int(re.search(r"its (\d+) evaluation", err).group(1))
    stored = json.loads((tmp_path / "status.json").read_text())["studies"][0]
    assert committed > 5 and stored["n_evaluations"] == committed


def test_a_full_disk_met_by_a_driver_is_one_line(tmp_path, cli, monkeypatch):
    """The same path without a tiny disk: SQLite's own error for a full disk, raised by the trial
    writer at the sixth trial (the layer the real one reaches)."""
    import sqlalchemy

    from calib.study.trial_store import RdbTrials

    path = small_study(tmp_path, name="full", method="optuna-random", n_trials=50, use=MODES)
    url = f"sqlite:///{tmp_path / 'f.db'}"
    real, calls = RdbTrials.finish, []

    def finish(self, *args):
        calls.append(1)
        if len(calls) > 5:
            raise sqlalchemy.exc.OperationalError("UPDATE trials ...", {}, sqlite3.OperationalError("database or disk is full"))
        return real(self, *args)

    monkeypatch.setattr(RdbTrials, "finish", finish)
    monkeypatch.setenv("CALIB_GRACE_PERIOD", "4")   # the trial the full disk left running is retried sooner
    code, _, err = cli("study", "run", str(path), "--storage", url, "--no-progress")
    _one_line(code, err, f"storage '{url}': the disk is full (database or disk is full); the run of study 'full' "
                         "stopped; its 5 evaluation(s) before are committed; free disk space, then 'calib study resume "
                         "full' continues")
    monkeypatch.setattr(RdbTrials, "finish", real)
    study = optuna.load_study(study_name="full", storage=open_storage(url, create=False))
    assert count_evaluations(study) == 5
    code, _, err = cli("study", "resume", "full", "--storage", url, "--no-progress")
    assert code == 0, err
    assert count_evaluations(study) == 50


def test_a_database_deleted_mid_run_is_reported_not_stored(tmp_path):
    """SQLite goes on writing into a deleted file without an error; the driver notices at its next
    claim that its file is gone and says so (it once printed 'stored in ...' and exited 0)."""
    path = small_study(tmp_path, name="deleted", method="optuna-random", n_trials=100_000, use=MODES)
    db = tmp_path / "d.db"
    proc = subprocess.Popen(cli_command("study", "run", str(path), "--storage", f"sqlite:///{db}", "--no-progress"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
        try:
            with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1) as con:
                if con.execute("SELECT count(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0] >= 5:
                    break
        except sqlite3.Error:
            continue
    for suffix in ("", "-wal", "-shm"):
        Path(f"{db}{suffix}").unlink(missing_ok=True)
    out, err = proc.communicate(timeout=120)
    _one_line(proc.returncode, err, f"storage 'sqlite:///{db}': the database file or the study was deleted or "
                                    f"replaced while this process used it ({db} deleted); the run of study 'deleted' "
                                    "stopped after", "run the study file again")
    assert "stored in" not in out


def test_a_postgresql_server_gone_mid_run_stops_the_driver_then_resume_completes(tmp_path):
    """The server stops under a running driver: one line naming it, the committed trials kept; once the
    server is back, resume meets the budget exactly with nothing duplicated."""
    from tests.pgserver import binaries, postgres_server

    if binaries() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) are not on this machine")
    budget = 60
    path = small_study(tmp_path, name="pgdown", method="optuna-random", n_trials=budget, use=MODES)
    with postgres_server() as server:
        url = server.create_database("down")
        proc = subprocess.Popen(cli_command("study", "run", str(path), "--storage", url, "--no-progress"),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                study = optuna.load_study(study_name="pgdown", storage=open_storage(url, create=False))
                if sum(t.state == TrialState.COMPLETE for t in study.get_trials()) >= 5:
                    break
            except Exception:   # the study may not exist yet
                pass
            time.sleep(0.2)
        server.stop()
        out, err = proc.communicate(timeout=120)
        _one_line(proc.returncode, err, f"storage '{url}': the database server cannot be reached",
                  "the run of study 'pgdown' stopped; its", "'calib study resume pgdown' continues")
        server.start_again()
        resumed = subprocess.run(cli_command("study", "resume", "pgdown", "--storage", url, "--no-progress"),
                                 capture_output=True, text=True, timeout=300,
                                 env={**os.environ, "CALIB_GRACE_PERIOD": "4"})   # its dead trial is retried soon
        assert resumed.returncode == 0, resumed.stderr
        trials = optuna.load_study(study_name="pgdown", storage=open_storage(url, create=False)).get_trials()
        complete = [tuple(sorted(t.params.items())) for t in trials if t.state == TrialState.COMPLETE]
        assert len(complete) == budget and len(set(complete)) == budget


@pytest.mark.parametrize("message, kind", [
    ("database disk image is malformed", "corrupt"), ("file is not a database", "corrupt"),
    ("database or disk is full", "full"), ("database is locked", "locked"),
    ("attempt to write a readonly database", "readonly"),   # the file is still there: read-only, not moved
    ("unable to open database file", "readonly"), ("disk I/O error", "error"),
])
def test_sqlite_messages_are_classified(tmp_path, message, kind):
    """The words SQLite uses (sqlite3.OperationalError / DatabaseError, wrapped by SQLAlchemy)."""
    import sqlalchemy

    from calib.study.storage_faults import classify

    db = tmp_path / "x.db"
    db.write_bytes(b"")
    fault = classify(sqlalchemy.exc.OperationalError("SELECT 1", {}, sqlite3.OperationalError(message)),
                     f"sqlite:///{db}")
    assert fault.kind == kind and str(fault).count("\n") == 0
    assert str(fault).startswith(f"storage 'sqlite:///{db}': ") and f"({message})" in str(fault)


def test_postgresql_states_are_classified():
    """By SQLSTATE where the server gives one (53100 disk full, class 08 connection, 57P admin shutdown)."""
    import psycopg.errors as pg

    from calib.study.storage_faults import classify

    url = "postgresql://calib@db/x"
    assert classify(pg.DiskFull("could not extend file"), url).kind == "full"
    assert classify(pg.AdminShutdown("terminating connection due to administrator command"), url).kind == "unreachable"
    assert classify(pg.ConnectionFailure("server closed the connection unexpectedly"), url).kind == "unreachable"
    assert classify(psycopg_operational("connection refused"), url).kind == "unreachable"
    assert classify(OSError(28, "No space left on device"), url).kind == "full"


def psycopg_operational(text):
    import psycopg

    return psycopg.OperationalError(text)


def test_psycopg_cleanup_noise_is_dropped_and_its_other_records_pass():
    """The filter open_storage installs for PostgreSQL: psycopg's "error ignored ..." of a dropped
    connection (printed beside the fault's one line otherwise) is dropped, anything else it logs passes."""
    import logging

    from calib.study.storage_faults import quiet_driver_cleanup

    quiet_driver_cleanup()
    quiet_driver_cleanup()   # idempotent: one filter
    logger = logging.getLogger("psycopg")
    assert sum(type(f).__name__ == "_CleanupNoise" for f in logger.filters) == 1
    noise = logger.makeRecord("psycopg", logging.WARNING, __file__, 0, "error ignored terminating %r: %s",
                              ("<psycopg.Pipeline [BAD]>", "server closed the connection"), None)
    other = logger.makeRecord("psycopg", logging.WARNING, __file__, 0, "unknown PostgreSQL timezone: %r", ("X",), None)
    assert not logger.filter(noise) and logger.filter(other)
