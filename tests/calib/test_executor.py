"""The one engine of independent jobs (calib/common/executor.py): the same results in this process, in a local
pool and on a dask LocalCluster (2 worker processes, one thread each); a lost worker costs its jobs, not
the run; the scheduler comes from --scheduler or $CALIB_SCHEDULER."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from calib.common.executor import Engine, scheduler_address
from core.errors import EvaluationFailure, InputError
from tests.calib.conftest import ROOT, cli_command


def slow_square(x):
    time.sleep(0.3)
    return x * x


def dies_once(args):
    """Kills its own worker the first time it sees x == 3 (a marker file remembers), then squares."""
    x, marker = args
    if x == 3 and not Path(marker).exists():
        Path(marker).write_text("died once")
        os.kill(os.getpid(), signal.SIGKILL)
    return x * x


def always_dies(x):
    os.kill(os.getpid(), signal.SIGKILL)


def plus(shared, x):
    return shared["offset"] + x


def session(_):
    return os.getsid(0)


def test_this_process_and_a_local_pool_give_the_results_in_order():
    seen = []
    with Engine(1) as inproc, Engine(2) as pool:
        a = inproc.map(slow_square, range(6))
        b = pool.map(slow_square, range(6), chunksize=2, on_result=lambda i, r: seen.append(i))
        assert (inproc.kind, pool.kind) == ("in-process", "processes")
    assert a == b == [x * x for x in range(6)]
    assert sorted(seen) == list(range(6))
    with Engine(2) as pool:
        assert os.getsid(0) not in pool.map(session, range(4))


def test_shared_objects_reach_every_job_inherited_or_pickled():
    for start in ("fork", "spawn"):
        with Engine(2, shared={"offset": 10}, start=start) as engine:
            assert engine.map(plus, [1, 2, 3]) == [11, 12, 13]


def test_a_local_worker_killed_mid_run_costs_its_jobs_not_the_run(tmp_path):
    items = [(x, str(tmp_path / "marker")) for x in range(8)]
    with Engine(2) as engine:
        assert engine.map(dies_once, items) == [x * x for x in range(8)]
        assert engine.pool_restarts == 1


def test_a_job_that_kills_every_worker_stops_after_the_retries():
    with Engine(2, retries=1) as engine, pytest.raises(EvaluationFailure, match="died 2 times"):
        engine.map(always_dies, [1, 2])


def test_the_scheduler_comes_from_the_option_then_the_variable(monkeypatch):
    monkeypatch.delenv("CALIB_SCHEDULER", raising=False)
    assert scheduler_address(None) is None
    monkeypatch.setenv("CALIB_SCHEDULER", "tcp://10.1.2.3:8786")
    assert scheduler_address(None) == "tcp://10.1.2.3:8786"
    assert scheduler_address("tcp://127.0.0.1:9999") == "tcp://127.0.0.1:9999"
    assert scheduler_address("local") is None           # forces the local engine over the variable
    assert Engine(3, "local").kind == "processes"
    with pytest.raises(InputError, match="scheduler address"):
        scheduler_address("tcp://a b")


def test_no_scheduler_at_the_address_is_one_clear_error(monkeypatch):
    import calib.common.executor as ex

    monkeypatch.setattr(ex, "CONNECT_TIMEOUT_S", 2)
    with Engine(scheduler="tcp://127.0.0.1:1") as engine, pytest.raises(InputError, match="no dask scheduler answers"):
        engine.map(slow_square, [1])


def test_dask_gives_the_same_results_and_one_blas_thread_in_its_workers(dask_scheduler):
    from tests.calib.blas_probe import probed_job, small_job

    with Engine(scheduler=dask_scheduler, shared={"offset": 5}) as engine:
        assert engine.kind == "dask" and "2 workers" in engine.describe()
        assert engine.map(plus, range(7), chunksize=3) == [5 + x for x in range(7)]
    with Engine(scheduler=dask_scheduler) as engine:
        ((failure, seen),) = engine.map(probed_job, [small_job()])
        # each worker in its own session (autogroup: a CPU share of its own, as the local workers)
        assert os.getsid(0) not in engine.map(session, range(4))
    # the workers were started with OPENBLAS_NUM_THREADS=2: the engine's plugin gave them one thread
    assert failure is None and seen and all(n == 1 for _, n in seen), seen


def test_a_dask_worker_killed_mid_run_still_completes_the_run():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster.scheduler_address, set_as_default=False) as spy:
        pids = list(spy.run(os.getpid).values())
        killed = []

        def kill_one(i, result):
            if not killed:      # the first result: the other jobs are queued or running
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        with Engine(scheduler=cluster.scheduler_address) as engine:
            out = engine.map(slow_square, range(12), on_result=kill_one)
        assert killed and out == [x * x for x in range(12)]


def _json_of(*args, env=None):
    run = subprocess.run(cli_command(*args), capture_output=True, text=True, timeout=900, cwd=ROOT,
                         env={**os.environ, **(env or {})})
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout)


def test_calib_sensitivity_prints_the_same_document_from_the_local_pool_and_from_dask(dask_scheduler):
    study = str(ROOT / "studies" / "three_dof_recovery.toml")
    args = ("sensitivity", study, "--method", "morris", "--samples", "6", "--seed", "3", "--json")
    local = _json_of(*args, "--workers", "2", env={"CALIB_SCHEDULER": ""})
    remote = _json_of(*args, env={"CALIB_SCHEDULER": dask_scheduler})      # the variable, not the option
    assert local["n_evaluations"] == 6 * 7 and local["n_failed"] == 0
    assert remote == local
