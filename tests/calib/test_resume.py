"""Stored studies survive SIGKILL, Ctrl-C and budget splits: nothing lost, nothing duplicated."""
from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import time

import optuna
import pytest
from optuna.trial import TrialState

from calib.common import optuna_private
from calib.problem.objective import Problem
from calib.study.calibrate import calibrate
from calib.study.runner import resume_study, run_study
from calib.optimize.optuna_methods import distributions
from calib.study.storage import count_evaluations, open_storage
from calib.study.trial_store import trials_for
from calib.study.spec import read_study_file
from tests.calib.conftest import cli_command, small_study

MODES = ["stick_mode_1_frequency", "stick_mode_2_frequency", "slip_drivetrain_frequency", "slip_brake_frequency"]


@pytest.fixture(autouse=True)
def _quiet():
    optuna.logging.set_verbosity(optuna.logging.WARNING)


def _snapshot(study):
    return {t.number: (t.params, t.values) for t in study.get_trials(states=(TrialState.COMPLETE,))}


def test_sigkill_mid_run_then_resume_keeps_every_trial(tmp_path):
    budget = 150
    path = small_study(tmp_path, name="killed", method="optuna-tpe", n_trials=budget, use=MODES)
    url = f"sqlite:///{tmp_path / 'kill.db'}"
    proc = subprocess.Popen(cli_command("study", "run", str(path), "--storage", url, "--no-progress"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            try:  # read-only peek with plain sqlite3: never takes part in the schema set-up of the run
                with sqlite3.connect(f"file:{tmp_path / 'kill.db'}?mode=ro", uri=True, timeout=1) as db:
                    n = db.execute("SELECT count(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]
            except sqlite3.Error:
                continue
            if n >= 10:
                break
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        _, err = proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL, f"the run must have been killed mid-way: {err}"
    study = optuna.load_study(study_name="killed", storage=open_storage(url, create=False))
    before = _snapshot(study)
    assert 10 <= len(before) < budget
    running = [t.params for t in study.get_trials(states=(TrialState.RUNNING,)) if t.params]

    resumed, result = resume_study("killed", url)
    after = _snapshot(resumed)
    for number, record in before.items():
        assert after[number] == record  # kept unchanged
    assert count_evaluations(resumed) == budget
    complete = [tuple(sorted(p.items())) for p, _ in after.values()]
    assert len(complete) == len(set(complete)), "no trial duplicated"
    assert len(after) == budget  # no failed evaluations in this problem: every evaluation complete
    for params in running:  # a trial the kill interrupted is failed, flagged and run again
        assert tuple(sorted(params.items())) in set(complete)
    assert result.status == "budget_exhausted"


def test_only_trials_whose_owner_died_are_retried(tmp_path):
    import sqlalchemy as sa

    spec = read_study_file(small_study(tmp_path, name="stale", method="optuna-random", n_trials=12, use=MODES),
                           storage=f"sqlite:///{tmp_path / 's.db'}")
    study, _ = run_study(spec)
    assert count_evaluations(study) == 12
    study.set_user_attr("n_trials", 14)   # room for two more trials
    trials, dists = trials_for(study), distributions(spec.problem)
    live = trials.claim()   # a live worker's trial: claimed with a fresh heartbeat
    trials.write_params(live, {p: d.low for p, d in dists.items()}, dists)
    dead = study.ask(dists)   # RUNNING without a heartbeat: its owner died inside a claim
    retry = trials.claim()    # fails the dead trial, queues its parameters once and takes that retry
    by_id = {optuna_private.trial_id(t): t for t in study.get_trials()}
    assert by_id[live].state == TrialState.RUNNING   # the live worker's trial is left alone (the bug was here)
    assert by_id[optuna_private.trial_id(dead)].state == TrialState.FAIL and by_id[optuna_private.trial_id(dead)].user_attrs["interrupted"] is True
    assert by_id[retry].system_attrs["fixed_params"] == dead.params
    assert by_id[retry].system_attrs["failed_trial"] == dead.number
    assert trials.claim() is None   # 12 evaluations + 2 running = the budget: nothing more starts
    # the live worker dies: its heartbeat ages past the grace period, and the next claim retries its trial
    with trials.engine.begin() as conn:
        conn.execute(sa.update(trials.H).where(trials.H.c.trial_id == live)
                     .values(heartbeat=sa.func.datetime("now", "-1 hour")))
    again = trials.claim()
    by_id = {optuna_private.trial_id(t): t for t in study.get_trials()}
    assert by_id[live].state == TrialState.FAIL and by_id[again].system_attrs["failed_trial"] == by_id[live].number
    assert trials.claim() is None


def test_least_squares_split_budget_equals_one_run(tmp_path):
    url = f"sqlite:///{tmp_path / 'ls.db'}"
    path = small_study(tmp_path, name="split", n_trials=25, parameters=("k1", "k3", "m3"), use=MODES)
    study, first = run_study(read_study_file(path, storage=url))
    assert first.status == "budget_exhausted" and count_evaluations(study) == 25
    study, second = resume_study("split", url, n_trials=200)
    # deterministic trf path replayed from the cache: the 25 stored points are not evaluated again
    params = [tuple(sorted(t.params.items())) for t in study.trials]
    assert len(params) == len(set(params)) == second.n_evaluations_total
    reference = read_study_file(small_study(tmp_path, name="whole", n_trials=200, parameters=("k1", "k3", "m3"), use=MODES),
                           storage=url)
    _, whole = run_study(reference)
    assert second.n_evaluations_total == whole.n_evaluations_total
    assert second.best_cost == pytest.approx(whole.best_cost, abs=1e-12)


def test_ctrl_c_stops_cleanly_and_resume_finishes(tmp_path):
    spec = read_study_file(small_study(tmp_path, name="ctrlc", method="optuna-tpe", n_trials=30, use=MODES),
                      storage=f"sqlite:///{tmp_path / 'c.db'}")

    class Interrupting:
        name, parameters, features = spec.problem.model.name, spec.problem.model.parameters, spec.problem.model.features
        calls = 0

        def evaluate(self, values):
            Interrupting.calls += 1
            if Interrupting.calls == 8:
                raise KeyboardInterrupt
            return spec.problem.model.evaluate(values)

    study = optuna.create_study(storage=open_storage(spec.storage), study_name="ctrlc")
    pb = Problem(Interrupting(), spec.problem.space, spec.problem.targets)
    result = calibrate(pb, "optuna-tpe", study=study, budget=30, seed=1)
    assert result.status == "interrupted" and count_evaluations(study) == 7
    result = calibrate(spec.problem, "optuna-tpe", study=study, budget=30, seed=1)
    assert count_evaluations(study) == 30 and result.status == "budget_exhausted"
    hit = study.trials[7]   # the trial Ctrl-C hit: failed without a reason, retried once
    assert hit.state == TrialState.FAIL and "failure_reason" not in hit.user_attrs
    assert [t.system_attrs.get("failed_trial") for t in study.trials].count(7) == 1


def test_resume_refuses_a_changed_study_file(tmp_path, cli):
    url = f"sqlite:///{tmp_path / 'r.db'}"
    path = small_study(tmp_path, name="changed", n_trials=5, use=MODES)
    run_study(read_study_file(path, storage=url))
    path.write_text(path.read_text().replace("seed = 5", "seed = 6"))
    code, _, err = cli("study", "resume", "changed", "--storage", url, "--no-progress")
    assert code == 2 and "changed since the study began" in err


def test_run_refuses_an_existing_study_name(tmp_path, cli):
    url = f"sqlite:///{tmp_path / 'e.db'}"
    path = small_study(tmp_path, name="twice", n_trials=5, use=MODES)
    assert cli("study", "run", str(path), "--storage", url, "--no-progress")[0] == 0
    code, _, err = cli("study", "run", str(path), "--storage", url, "--no-progress")
    assert code == 2 and "calib study resume twice" in err


@pytest.mark.parametrize("method,settings", [("optuna-random", ""),
                                             ("least_squares", "settings = { multi_start = 30 }")])
def test_ctrl_c_in_a_subprocess_exits_130_and_resumes(tmp_path, method, settings):
    budget = 150
    path = small_study(tmp_path, name="sigint", method=method, n_trials=budget, use=MODES, settings=settings)
    url = f"sqlite:///{tmp_path / 'i.db'}"
    proc = subprocess.Popen(cli_command("study", "run", str(path), "--storage", url, "--no-progress", "--json"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        try:
            with sqlite3.connect(f"file:{tmp_path / 'i.db'}?mode=ro", uri=True, timeout=1) as db:
                if db.execute("SELECT count(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0] >= 10:
                    break
        except sqlite3.Error:
            continue
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert '"status": "interrupted"' in out  # the result is still printed, as data
    before = _snapshot(optuna.load_study(study_name="sigint", storage=open_storage(url, create=False)))
    study, result = resume_study("sigint", url)
    after = _snapshot(study)
    assert all(after[n] == rec for n, rec in before.items())
    if method == "least_squares":  # deterministic starts: stops when the 30 starts are done or at the budget
        params = [tuple(sorted(t.params.items())) for t in study.trials]
        assert len(params) == len(set(params))
    else:
        assert count_evaluations(study) == budget


def test_every_trial_draws_from_its_own_stream():
    """A proposal's randomness is seeded by (study seed, trial number): distinct for every pair, so a
    resumed run or a second driver never replays another trial's stream (``seed + number`` gave study
    seed 5's trial 1 the stream of seed 6's trial 0)."""
    from calib.optimize.optuna_methods import trial_seed

    seeds = {trial_seed(seed, number) for seed in range(5) for number in range(2000)}
    assert len(seeds) == 5 * 2000   # deterministic (SeedSequence): none of these 1e4 32-bit seeds collide
    assert trial_seed(5, 1) != trial_seed(6, 0) and trial_seed(5, 7) == trial_seed(5, 7)
