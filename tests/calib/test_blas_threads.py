"""One BLAS thread wherever features are extracted or the rig simulated (issue 19): in the main process
(the measured datasets' features; a one-worker diagnosis) and in pool workers, whatever the caller's
thread settings. The thread count is read inside the work (tests/calib/blas_probe.py)."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

MAIN = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {root!r})
    import numpy, scipy.linalg                      # both BLAS libraries loaded
    from threadpoolctl import threadpool_limits
    threadpool_limits(2, user_api="blas")            # a host process (notebook, service) with 2 threads
    from tests.calib import blas_probe as probe
    probe.install()
    outside = probe.blas_threads()
    from calib.data.features import extract_features
    from calib.data.synthetic import generate_synthetic
    from calib.gap.jobs import Runner
    extract_features(generate_synthetic(duration=4.0, seed=3)[0])     # as diagnose does for measured data
    with Runner(1, progress=False) as runner:                          # a one-worker diagnosis: in this process
        failure = runner.run([probe.small_job()], "job")[0].failure
    print(json.dumps({{"outside": outside, "after": probe.blas_threads(), "seen": probe.SEEN, "failure": failure}}))
""")


def test_the_main_process_extracts_features_and_simulates_with_one_blas_thread():
    run = subprocess.run([sys.executable, "-c", MAIN.format(root=str(ROOT))], capture_output=True, text=True,
                         timeout=600, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-3000:]
    doc = json.loads(run.stdout.strip().splitlines()[-1])
    assert doc["failure"] is None
    assert doc["outside"] == 2     # the precondition: the process itself runs BLAS on 2 threads
    names = {name for name, _ in doc["seen"]}
    assert names == {"free_decay_poles", "simulate_rig"}
    assert all(n == 1 for _, n in doc["seen"]), doc["seen"]
    assert doc["after"] == 2       # a library call restores the caller's setting


def test_pool_workers_run_blas_with_one_thread_whatever_the_environment_says(monkeypatch):
    from calib.common.executor import Engine
    from tests.calib.blas_probe import probed_job, small_job

    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "2")     # inherited by the spawned workers
    with Engine(2) as engine:
        results = engine.map(probed_job, [small_job(1), small_job(2)])
    for failure, seen in results:
        assert failure is None
        assert {name for name, _ in seen} == {"free_decay_poles", "simulate_rig"}
        assert all(n == 1 for _, n in seen), seen
