"""Wall time of the rig calibration study, against plain model evaluations in the same run.

Runs ``studies/rig_4mms_8bar.toml`` (least_squares, its budget or ``--n-trials``) into a temporary
SQLite storage, then re-evaluates the very points the study evaluated:

- baseline: ``calib.objective.evaluate_point`` on a fresh adapter (structure cache, one BLAS thread),
  no optimizer, no storage - the ratio study / baseline is the service's overhead;
- naive: ``compile_rig`` + ``modes`` per point without the adapter's reused structure (first
  ``--naive`` points), per evaluation - what the reuse saves (both run with one BLAS thread: the model
  layer's entry points limit it themselves, core/threads.py).

Usage: ``python bench/bench_rig_study.py [--n-trials N] [--naive 10]``
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-trials", type=int, default=None, help="budget (default: the study file's)")
    ap.add_argument("--naive", type=int, default=10, help="points for the baseline without the reused structure")
    args = ap.parse_args(argv)

    import optuna

    from calib.models import build_model
    from calib.objective import evaluate_point
    from calib.runner import run_study
    from calib.storage import stored_evaluations
    from calib.study_spec import read_study_file
    from model.rig.compile import compile_rig
    from model.rig.modes import modes

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        t0 = time.perf_counter()
        spec = read_study_file(ROOT / "studies" / "rig_4mms_8bar.toml", n_trials=args.n_trials, storage=url)
        t_load = time.perf_counter() - t0
        t0 = time.perf_counter()
        study, result = run_study(spec)
        t_study = time.perf_counter() - t0
        points = [e.x for e in stored_evaluations(study, spec.problem)]

    fresh = build_model("rig", "nominal")
    problem = spec.problem.__class__(fresh, spec.problem.space, spec.problem.targets, spec.problem.prior)
    t0 = time.perf_counter()
    for x in points:
        evaluate_point(problem, x)
    t_base = time.perf_counter() - t0

    naive = points[: args.naive]
    t0 = time.perf_counter()
    for x in naive:
        values = spec.problem.space.with_values(x)
        modes(compile_rig(fresh.spec, values))
    t_naive = (time.perf_counter() - t0) / max(1, len(naive))

    n = len(points)
    print(f"rig study {spec.name}: {result.status}, {result.n_evaluations_total} evaluations "
          f"({result.n_failed_total} failed), best chi-square {result.best_cost:.4g}")
    for k, v in result.best_features.items():
        print(f"  {k} = {v:.5g}")
    print(f"load + validate study (builds the model, reference modes): {t_load:8.2f} s")
    print(f"study wall time (least_squares + SQLite storage):           {t_study:8.2f} s  ({t_study / n * 1e3:.1f} ms/evaluation)")
    print(f"baseline: same {n} points, evaluate_point, no storage:        {t_base:8.2f} s  ({t_base / n * 1e3:.1f} ms/evaluation)")
    print(f"ratio study / baseline:                                       {t_study / t_base:8.2f}")
    print(f"naive evaluation (compile_rig + modes, no reused structure):  {t_naive * 1e3:8.1f} ms/evaluation "
          f"= {t_naive / (t_base / n):.1f} x the adapter's")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
