"""Many drivers on one study: the budget is the storage's, a live worker's trial is never taken from it,
a sequential method refuses a second driver, and the same seed and worker count give the same trials.
Run on SQLite and on a real PostgreSQL server (tests/pgserver.py, started by .ci/run)."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from collections import Counter

import optuna
import pytest
from optuna.trial import TrialState

from calib.study.runner import join_study, run_study
from calib.study.storage import count_evaluations, open_storage, reproducibility
from calib.study.spec import read_study_file
from core.errors import InputError
from tests.calib.conftest import cli_command, small_study

MODES = ["stick_mode_1_frequency", "stick_mode_2_frequency", "slip_drivetrain_frequency", "slip_brake_frequency"]


@pytest.fixture(autouse=True)
def _quiet():
    optuna.logging.set_verbosity(optuna.logging.WARNING)


@pytest.fixture(params=["sqlite", "postgresql"])
def url(request, tmp_path):
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'c.db'}"
    return request.getfixturevalue("postgresql_url")


@pytest.fixture
def postgresql_url(postgres_url):
    return postgres_url


def _trials(url, name):
    return optuna.load_study(study_name=name, storage=open_storage(url, create=False)).get_trials()


def _wait_for(url, name, n, proc, timeout=120):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if sum(t.state == TrialState.COMPLETE for t in _trials(url, name)) >= n:
                return
        except Exception:   # the study may not exist yet
            pass
        time.sleep(0.2)


def _check_complete(trials, budget):
    """The budget met exactly: no completed trial duplicated, none left running or waiting."""
    states = Counter(t.state for t in trials)
    complete = [tuple(sorted(t.params.items())) for t in trials if t.state == TrialState.COMPLETE]
    assert len(complete) == budget, states
    assert len(set(complete)) == budget, "a completed trial was duplicated"
    assert states[TrialState.RUNNING] == states[TrialState.WAITING] == 0, states


def test_a_run_and_a_worker_share_one_budget(url, tmp_path):
    budget = 120
    path = small_study(tmp_path, name="shared", method="optuna-tpe", n_trials=budget, use=MODES)
    run = subprocess.Popen(cli_command("study", "run", str(path), "--storage", url, "--no-progress", "--json"),
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for(url, "shared", 5, run)
    worker = subprocess.run(cli_command("study", "worker", "shared", "--storage", url, "--no-progress", "--json"),
                            capture_output=True, text=True, timeout=300)
    out, err = run.communicate(timeout=300)
    assert run.returncode == 0 and worker.returncode == 0, (err, worker.stderr)
    import json

    a, b = json.loads(out), json.loads(worker.stdout)
    # each reports its own evaluations; together they are the budget, and both see the same total
    assert a["n_evaluations_run"] + b["n_evaluations_run"] == budget
    assert a["n_evaluations_total"] == b["n_evaluations_total"] == budget
    _check_complete(_trials(url, "shared"), budget)
    assert b["study"]["reproducible"] is False and "2 drivers" in b["study"]["reproducibility"]


def test_a_sequential_method_refuses_a_second_driver(url, tmp_path, cli):
    # a budget far beyond the test's life (400 evaluations take ~2.5 s here and finished before the second
    # driver asked on a faster CI machine): the first driver is stopped by SIGINT below, never by its budget
    path = small_study(tmp_path, name="seq", n_trials=200_000, use=MODES, settings="settings = { multi_start = 20000 }")
    run = subprocess.Popen(cli_command("study", "run", str(path), "--storage", url, "--no-progress"),
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(url, "seq", 3, run)
        assert run.poll() is None, "the first driver must still run for this test"
        for argv in (["resume", "--n-trials", "1000"], ["worker"]):
            code, _, err = cli("study", argv[0], "seq", *argv[1:], "--storage", url, "--no-progress")
            assert code == 2 and err.count("\n") == 1, err
            assert "method least_squares is sequential: one driver at a time" in err
            assert "use a population method" in err and f"pid {run.pid}" in err
        # the refused resume changed nothing: the budget is still the running driver's
        stored = optuna.load_study(study_name="seq", storage=open_storage(url, create=False)).user_attrs["n_trials"]
        assert stored == 200_000
    finally:
        run.send_signal(signal.SIGINT)
        run.communicate(timeout=120)
    trials = _trials(url, "seq")
    params = [tuple(sorted(t.params.items())) for t in trials]
    assert len(params) == len(set(params)), "no evaluation stored twice"


def test_the_sqlite_lease_is_the_files_whatever_path_reaches_it(tmp_path):
    """A symbolic link, a relative path and the file's own path are one database: one lease."""
    from calib.study.leases import driver_lease

    db = tmp_path / "real" / "l.db"
    db.parent.mkdir()
    (tmp_path / "link.db").symlink_to(db)
    url = f"sqlite:///{db}"
    spec = read_study_file(small_study(tmp_path, name="lease", n_trials=2, use=MODES), storage=url)
    run_study(spec)
    others = [f"sqlite:///{tmp_path / 'link.db'}", f"sqlite:///{os.path.relpath(db)}",
              f"sqlite:///{tmp_path / 'real' / '..' / 'real' / 'l.db'}"]
    first = optuna.load_study(study_name="lease", storage=open_storage(url, create=False))
    with driver_lease(first, "least_squares"):
        for other in others:
            second = optuna.load_study(study_name="lease", storage=open_storage(other, create=False))
            with pytest.raises(InputError, match="method least_squares is sequential: one driver at a time"):
                with driver_lease(second, "least_squares"):
                    pass
    with driver_lease(optuna.load_study(study_name="lease", storage=open_storage(others[0], create=False)),
                      "least_squares"):
        pass   # released with the first holder


def test_a_joining_worker_never_writes_back_the_budget_it_read(url, tmp_path, monkeypatch):
    """The budget is changed (resume --n-trials) after a worker read the stored study and before it
    drives: the worker keeps to the new budget and leaves it as it is (it once wrote its old one back,
    41/40 evaluations)."""
    import calib.study.runner as runner

    spec = read_study_file(small_study(tmp_path, name="budget", method="optuna-random", n_trials=4, use=MODES),
                           storage=url)
    study, _ = run_study(spec)
    study.set_user_attr("n_trials", 10)
    read = runner.stored_spec

    def read_then_lowered(stored, where):
        spec = read(stored, where)
        stored.set_user_attr("n_trials", 7)   # another shell: calib study resume budget --n-trials 7
        return spec

    monkeypatch.setattr(runner, "stored_spec", read_then_lowered)
    _, result = join_study("budget", url)
    assert (result.n_evaluations_run, count_evaluations(study)) == (3, 7)
    assert optuna.load_study(study_name="budget", storage=open_storage(url)).user_attrs["n_trials"] == 7


def test_workers_other_than_one_are_refused_for_a_sequential_method(tmp_path, cli):
    db = tmp_path / "w.db"
    path = small_study(tmp_path, name="seqw", n_trials=5, use=MODES)
    code, _, err = cli("study", "run", str(path), "--storage", f"sqlite:///{db}", "--workers", "2", "--no-progress")
    assert code == 2 and "--workers: must be 1 for the sequential method least_squares, got 2" in err
    assert not db.exists()   # refused before the storage is opened


def test_same_seed_and_worker_count_give_the_same_trials(tmp_path):
    url = f"sqlite:///{tmp_path / 'd.db'}"

    def run(name, workers):
        spec = read_study_file(small_study(tmp_path, name=name, method="optuna-tpe", n_trials=24, use=MODES),
                               storage=url)
        study, _ = run_study(spec, workers=workers)
        return [(t.number, tuple(sorted(t.params.items()))) for t in study.get_trials()], study

    two_a, study_a = run("two_a", 2)
    two_b, _ = run("two_b", 2)
    one, _ = run("one", 1)
    # the seed lives in the study file (small_study: seed = 5), the same for all three
    assert two_a == two_b, "the same seed and worker count must give the same trials"
    assert one != two_a   # batches of two see less history: other trials, and the study says which count made them
    assert reproducibility(study_a) == (True, "one driver (run, --workers 2): the same seed and worker count give "
                                              "the same trials")


def test_a_joined_worker_makes_the_study_say_it_is_not_reproducible(tmp_path):
    url = f"sqlite:///{tmp_path / 'j.db'}"
    spec = read_study_file(small_study(tmp_path, name="joined", method="optuna-random", n_trials=10, use=MODES),
                           storage=url)
    study, _ = run_study(spec)
    study.set_user_attr("n_trials", 14)
    _, result = join_study("joined", url)
    assert result.n_evaluations_run == 4 and count_evaluations(study) == 14
    ok, why = reproducibility(study)
    assert not ok and why.startswith("not reproducible: 2 drivers (run --workers 1")


def _driver_of_every_study(barrier, names, url) -> None:
    """A driver in a forked child: for each study of ``names``, waits at ``barrier`` for the other
    driver, then joins the study (exit code 0 if every join ran)."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        for name in names:
            barrier.wait(60)
            join_study(name, url)
    except BaseException as exc:   # noqa: BLE001 - the parent sees the exit code and the message
        print(f"driver failed: {exc!r}", flush=True)
        os._exit(1)
    os._exit(0)


def test_two_drivers_starting_at_the_same_count_never_propose_the_same_point(url, tmp_path, monkeypatch):
    """20 repeats: a study is created empty, then two drivers released at the same moment share its
    budget. Their proposals are seeded by the trial number the storage gave them, so no point is drawn
    twice (with the sampler seeded ``seed + evaluations at start`` both drew the same sequence)."""
    import multiprocessing

    from calib.optimize import optuna_methods
    from calib.study.storage import create_study

    monkeypatch.setattr(optuna_methods, "POLL_S", 0.05)   # the forked drivers wait less for each other's last trial
    budget, names = 8, [f"same{repeat}" for repeat in range(20)]
    storage = open_storage(url)
    for name in names:
        spec = read_study_file(small_study(tmp_path, name=name, method="optuna-random", n_trials=budget, use=MODES),
                               storage=url)
        create_study(storage, spec, spec.problem, False)
    ctx = multiprocessing.get_context("fork")
    barrier = ctx.Barrier(2)
    drivers = [ctx.Process(target=_driver_of_every_study, args=(barrier, names, url)) for _ in range(2)]
    for d in drivers:
        d.start()
    for d in drivers:
        d.join(600)
        assert d.exitcode == 0, "a driver failed"
    per_repeat = []
    for name in names:
        complete = [tuple(sorted(t.params.items())) for t in _trials(url, name) if t.state == TrialState.COMPLETE]
        assert len(complete) == budget, (name, len(complete))
        per_repeat.append(len(complete) - len(set(complete)))
    assert sum(per_repeat) == 0, f"{sum(per_repeat)} duplicated proposals over 20 repeats: {per_repeat}"


@pytest.mark.slow
def test_sigkill_of_workers_then_restart_loses_and_duplicates_nothing(postgres_url, tmp_path):
    budget = 200
    path = small_study(tmp_path, name="killed", method="optuna-tpe", n_trials=budget, use=MODES)
    env = {**os.environ, "CALIB_GRACE_PERIOD": "4"}   # dead owners are noticed after 4 s (default 20 s)
    run = subprocess.Popen(cli_command("study", "run", str(path), "--storage", postgres_url, "--no-progress"),
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    _wait_for(postgres_url, "killed", 5, run)
    workers = [subprocess.Popen(cli_command("study", "worker", "killed", "--storage", postgres_url, "--no-progress"),
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env) for _ in range(2)]
    time.sleep(1.0)
    for p in (workers[0], run):
        p.kill()
        p.wait()
    again = subprocess.run(cli_command("study", "worker", "killed", "--storage", postgres_url, "--no-progress"),
                           capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0, again.stderr
    workers[1].communicate(timeout=300)
    _check_complete(_trials(postgres_url, "killed"), budget)


def test_postgresql_errors_are_one_line_naming_the_fix(postgres_base_url, tmp_path, cli, monkeypatch):
    import importlib.util

    path = small_study(tmp_path, name="pgerr", n_trials=5, use=MODES)
    for url, words in ((f"{postgres_base_url}/no_such_db", 'database "no_such_db" does not exist'),
                       ("postgresql://calib@127.0.0.1:1/x", "Connection refused")):
        code, _, err = cli("study", "run", str(path), "--storage", url, "--no-progress")
        assert code == 2 and err.count("\n") == 1 and words in err, err
        assert "check that the server runs and the database exists" in err
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "psycopg" else real(name, *a))
    code, _, err = cli("study", "run", str(path), "--storage", f"{postgres_base_url}/x", "--no-progress")
    assert code == 2 and err.count("\n") == 1
    assert "a PostgreSQL URL needs the database driver package 'psycopg'" in err
    assert "pip install -e '.[postgres]' (installs psycopg 3)" in err


def test_a_trial_written_in_one_transaction_reads_back_as_optunas_own(url):
    """The slim writer's rows are the ones Optuna writes: the same FrozenTrial, read by Optuna."""
    from optuna.distributions import FloatDistribution
    from optuna.trial import create_trial

    from calib.study.trial_store import RdbTrials, rdb_backend

    storage = open_storage(url)
    dists = {"k1": FloatDistribution(1.0, 10.0, log=True), "c": FloatDistribution(-1.0, 1.0)}
    params, attrs = {"k1": 2.5, "c": -0.25}, {"evaluation": {"cost": 1.5, "x": [1.0, float("nan")]}, "note": "x"}
    own = optuna.create_study(storage=storage, study_name="own", directions=["minimize", "minimize"])
    own.add_trial(create_trial(params=params, distributions=dists, values=[1.5, float("inf")], user_attrs=attrs))
    slim = optuna.create_study(storage=storage, study_name="slim", directions=["minimize", "minimize"])
    RdbTrials(slim, rdb_backend(slim)).add_finished(params, dists, TrialState.COMPLETE, [1.5, float("inf")], attrs)
    a, b = own.trials[0], slim.trials[0]
    for field in ("number", "state", "values", "params", "distributions", "system_attrs", "intermediate_values"):
        assert getattr(a, field) == getattr(b, field), field
    assert a.user_attrs["note"] == b.user_attrs["note"] and a.user_attrs.keys() == b.user_attrs.keys()
    assert repr(a.user_attrs["evaluation"]) == repr(b.user_attrs["evaluation"])   # NaN compares unequal to itself
