"""Share of study time spent writing trials: Optuna's own writes (today's path before the slim writer)
against :class:`calib.study.trial_store.RdbTrials` (one transaction per step), measured in the same run.

Two studies, each run twice into fresh SQLite files (WAL, synchronous=NORMAL, as every stored study):

1. the README's main study ``studies/rig_4mms_8bar.toml`` (least_squares, 17 parameters, ~0.1 s per
   evaluation), ``--rig-trials`` evaluations;
2. a 3-DOF TPE study on ``studies/three_dof_recovery.toml``'s problem, ``--tpe-trials`` trials.

"optuna" writes through Optuna's public API (``study.add_trial``; ``ask``, one ``set_trial_param`` per
parameter, one ``set_user_attr`` per attribute, ``tell``: :class:`calib.study.trial_store.MemoryTrials`),
"slim" through :class:`calib.study.trial_store.RdbTrials`. The time inside the writer's methods is the
storage time; it is printed per trial and as a share of the study's wall time, with the ratio.

    .venv/bin/python bench/bench_storage.py [--rig-trials 40] [--tpe-trials 100]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

WRITES = ("claim", "write_params", "finish", "add_finished", "unfinished", "beat")


class Timed:
    """A trial writer whose write methods add their wall time to ``seconds``."""

    def __init__(self, inner):
        self.inner, self.seconds = inner, 0.0

    def __getattr__(self, name):
        attr = getattr(self.inner, name)
        if name not in WRITES:
            return attr

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return attr(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0
        return timed


def run_once(spec_path, method, n_trials, writer, folder, settings=None):
    import optuna

    import calib.study.trial_store as ts
    from calib.study.calibrate import calibrate
    from calib.study.storage import open_storage
    from calib.study.spec import read_study_file

    spec = read_study_file(spec_path, n_trials=n_trials)
    storage = open_storage(f"sqlite:///{folder / (writer + '.db')}")
    study = optuna.create_study(storage=storage, study_name=f"{spec.name}-{writer}")
    timed = []

    def make(study_):
        inner = ts.RdbTrials(study_, ts.rdb_backend(study_)) if writer == "slim" else ts.MemoryTrials(study_)
        timed.append(Timed(inner))
        return timed[-1]

    original = ts.trials_for
    ts.trials_for = make
    try:
        t0 = time.perf_counter()
        result = calibrate(spec.problem, method, study=study, budget=n_trials, seed=spec.seed,
                           settings=spec.settings if settings is None else settings)
        wall = time.perf_counter() - t0
    finally:
        ts.trials_for = original
    return wall, sum(t.seconds for t in timed), result.n_evaluations_total


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rig-trials", type=int, default=40)
    ap.add_argument("--tpe-trials", type=int, default=100)
    args = ap.parse_args(argv)
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    cases = [("main study rig_4mms_8bar, least_squares", ROOT / "studies/rig_4mms_8bar.toml", "least_squares",
              args.rig_trials, None),
             ("3-DOF study (three_dof_recovery problem), optuna-tpe", ROOT / "studies/three_dof_recovery.toml",
              "optuna-tpe", args.tpe_trials, {})]
    with tempfile.TemporaryDirectory() as tmp:
        for label, path, method, n, settings in cases:
            rows = {}
            for writer in ("optuna", "slim"):
                folder = Path(tmp) / f"{method}-{writer}"
                folder.mkdir()
                rows[writer] = run_once(path, method, n, writer, folder, settings)
            print(label)
            for writer, (wall, store, count) in rows.items():
                print(f"  {writer:6s}: study {wall:7.2f} s for {count} trials, storage {store:6.2f} s "
                      f"= {1e3 * store / count:6.2f} ms/trial, {100 * store / wall:5.1f} % of the study")
            (w0, s0, n0), (w1, s1, n1) = rows["optuna"], rows["slim"]
            print(f"  storage per trial: optuna / slim = {(s0 / n0) / (s1 / n1):5.1f}x; "
                  f"study wall time optuna / slim = {w0 / w1:4.2f}x")
    return 0


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        raise SystemExit(main())
