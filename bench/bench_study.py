"""Wall time of a small stored study against plain objective evaluations (no storage, no optimizer).

Runs the README main job's problem (studies/three_dof_recovery.toml) three ways in this process:
1. baseline: the same number of ``evaluate_point`` calls at Latin-hypercube points, nothing stored;
2. least_squares study on a fresh SQLite file (every evaluation stored as an Optuna trial);
3. optuna-tpe study of 100 trials on a fresh SQLite file.
Prints wall times, per-evaluation cost and the ratio against the baseline.

    /work/main/.venv/bin/python bench/bench_study.py
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import optuna  # noqa: E402
from scipy.stats import qmc  # noqa: E402

from calib.problem.objective import evaluate_point  # noqa: E402
from calib.study.calibrate import calibrate  # noqa: E402
from calib.study.storage import open_storage  # noqa: E402
from calib.study.spec import read_study_file  # noqa: E402


def main() -> None:
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    spec = read_study_file(ROOT / "studies/three_dof_recovery.toml")
    pb = spec.problem
    with tempfile.TemporaryDirectory() as tmp:
        storage = open_storage(f"sqlite:///{tmp}/bench.db")
        t0 = time.perf_counter()
        ls_study = optuna.create_study(storage=storage, study_name="ls")
        ls = calibrate(pb, "least_squares", study=ls_study, budget=spec.n_trials, seed=spec.seed, settings=spec.settings)
        t_ls = time.perf_counter() - t0
        n = ls.n_evaluations_total

        lo, hi = pb.space.bounds()
        X = qmc.scale(qmc.LatinHypercube(d=len(lo), seed=np.random.default_rng(0)).random(n), lo, hi)
        t0 = time.perf_counter()
        for x in X:
            evaluate_point(pb, x)
        t_base = time.perf_counter() - t0

        t0 = time.perf_counter()
        tpe_study = optuna.create_study(storage=storage, study_name="tpe")
        calibrate(pb, "optuna-tpe", study=tpe_study, budget=100, seed=1)
        t_tpe = time.perf_counter() - t0
        t0 = time.perf_counter()
        for x in X[:100]:
            evaluate_point(pb, x)
        t_base100 = time.perf_counter() - t0

    print(f"problem: {spec.name}, {len(pb.space)} parameters, {len(pb.targets.names)} targets")
    print(f"baseline  {n:4d} plain evaluations      : {t_base:7.3f} s  ({1e3 * t_base / n:6.2f} ms/eval)")
    print(f"least_squares study, {n:4d} stored evals: {t_ls:7.3f} s  ({1e3 * t_ls / n:6.2f} ms/eval)  "
          f"ratio {t_ls / t_base:6.1f}x  status {ls.status}, cost {ls.best_cost:.3g}")
    print(f"optuna-tpe study, 100 stored trials     : {t_tpe:7.3f} s  ({1e3 * t_tpe / 100:6.2f} ms/trial) "
          f"ratio {t_tpe / t_base100:6.1f}x against 100 plain evaluations")


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):   # baselines and project code alike: one BLAS thread
        main()
