"""Independent jobs of the gap suite on a dask cluster: 2 workers against 1, and the same results (issue 19).

The jobs are the suite's baseline runs (:mod:`bench.gap_suite`: 6 s of the thesis rig at its four
training conditions and the held-out one, switch law, 12.5 kHz, through the sensor chain and the
feature extraction: :class:`calib.gap.jobs.SimJob`), ``--replicates`` each. A dask LocalCluster
(processes, one thread per worker) with 1 worker and one with 2 workers run the same list; each
cluster first runs one job per worker untimed (imports, the rig file's cache). Printed per repeat:
the wall time of each, the ratio 1 worker / 2 workers and the load average; then the best and the
median ratio, and whether the 2-worker results equal the 1-worker ones (and the local pool's, run
once). Acceptance of issue 19: >= 1.7x on 2 cores; on a shared machine the load decides how much
of the second core there is (say it). Run: ``nice python bench/bench_engine.py [--repeats 3]``.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.gap_suite import DURATION, HOLDOUT, TRAIN  # noqa: E402


def jobs(replicates: int) -> list:
    from calib.data.features import FeatureSettings
    from calib.gap.jobs import SimJob

    return [SimJob("thesis", "thesis-calibrated", "switch", (), (), p, v, DURATION, 12_500.0, r, 1 + r, FeatureSettings())
            for p, v in TRAIN + HOLDOUT for r in range(replicates)]


def _values(results) -> list:
    return [None if r.features is None else [(f.key, f.value, f.sigma) for f in r.features.features] for r in results]


def timed(engine, todo) -> tuple[float, list]:
    from calib.gap.jobs import run_job

    t0 = time.perf_counter()
    out = engine.map(run_job, todo)
    return time.perf_counter() - t0, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--replicates", type=int, default=2, help="runs per condition (default 2: 10 jobs)")
    args = ap.parse_args(argv)
    from distributed import LocalCluster

    from calib.common.executor import Engine
    from calib.gap.jobs import run_job

    todo = jobs(args.replicates)
    print(f"{len(todo)} jobs; load before {os.getloadavg()}", flush=True)
    ratios, same = [], True
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as one, \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as two, \
            Engine(scheduler=one.scheduler_address) as e1, Engine(scheduler=two.scheduler_address) as e2:
        e1.map(run_job, todo[:1])
        e2.map(run_job, todo[:2])
        for r in range(args.repeats):
            load0 = os.getloadavg()[0]
            t1, out1 = timed(e1, todo)
            t2, out2 = timed(e2, todo)
            same &= _values(out1) == _values(out2)
            ratios.append(t1 / t2)
            print(f"repeat {r + 1}: 1 worker {t1:.1f} s, 2 workers {t2:.1f} s, ratio {t1 / t2:.2f} "
                  f"(load {load0:.1f} -> {os.getloadavg()[0]:.1f})", flush=True)
    with Engine(2, "local") as local:
        same &= _values(local.map(run_job, todo)) == _values(out2)
    print(f"2 dask workers / 1 dask worker: best {max(ratios):.2f}x, median {statistics.median(ratios):.2f}x "
          f"over {len(ratios)} repeats (target >= 1.7x on 2 cores); results identical across 1 worker, 2 workers "
          f"and the local pool: {same}; load after {os.getloadavg()}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
