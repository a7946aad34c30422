"""Sobol indices of the main rig study: the default run's wall time against 5 min, and convergence.

Default: ``calib.sensitivity.sobol.analyze`` on ``studies/rig_4mms_8bar.toml`` with its default base
sample (DEFAULT_N_BASE) and ``--workers`` processes. Printed in the same run: the wall time against
the 5 min target, the mean time per evaluation and what the old default (256 base samples, 4608
evaluations) would take at that rate, the total indices with their bootstrap 95 % half-widths, and
the largest change of ST between the first half of the sample and all of it.

``--n-max N``: one Saltelli sample of N base samples (nested: its first n (n_p + 2) rows are the
n-sample), evaluated once (``--rows FILE`` keeps the feature rows, one JSON line each, and resumes
from them), then the indices at n = 4, 8, ..., N from the prefixes: how the indices converge.

Usage: ``python bench/bench_sobol.py [--workers 2] [--n-max 64 --rows rows.jsonl]``
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_S = 300.0
OLD_N_BASE = 256


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--n-max", type=int, default=0, help="convergence study with this many base samples (0: off)")
    ap.add_argument("--rows", default=None, help="JSON-lines file of evaluated rows (convergence study)")
    args = ap.parse_args(argv)


    from calib.sensitivity import sobol
    from calib.study.spec import read_study_file

    spec = read_study_file(ROOT / "studies" / "rig_4mms_8bar.toml", storage="sqlite:///:memory:")
    problem = spec.problem
    n_p = len(problem.space)
    if args.n_max:
        return _convergence(problem, args.n_max, args.rows, args.workers)
    res = sobol.analyze(problem, seed=0, workers=args.workers)
    per_eval = res.wall_s * args.workers / res.n_evaluations
    old = OLD_N_BASE * (n_p + 2)
    print(f"Sobol, main study: {res.n_base} base samples, {res.n_evaluations} evaluations ({res.n_failed} failed; "
          f"{res.n_blocks_used} complete blocks used), "
          f"{args.workers} worker(s): {res.wall_s:.0f} s against the target {TARGET_S:.0f} s: "
          f"{res.wall_s / TARGET_S:.2f} x ({'met' if res.wall_s <= TARGET_S else 'NOT met'})")
    old_s = old * per_eval / args.workers
    print(f"  {per_eval:.2f} worker-seconds per evaluation; the old default ({OLD_N_BASE} base samples, "
          f"{old} evaluations) at this rate: {old_s / 60:.0f} min ({old_s / res.wall_s:.0f} x)")
    _table(problem, res.ST, res.ST_conf, res.convergence, res.n_base)
    return 0


def _table(problem, ST, conf, change, n):

    paths = problem.space.paths
    short = [p.replace("bushing.", "").replace("friction.", "").replace("contact_law.", "cl.") for p in paths]
    print(f"  total indices ST (+- bootstrap 95 %), n_base {n}:")
    print("  " + " " * 22 + "".join(f"{s:>13s}" for s in short))
    for name, row, c, ch in zip(problem.targets.names, ST, conf, change):
        print(f"  {name:22s}" + "".join(f"{v:6.2f}+-{e:4.2f} " for v, e in zip(row, c))
              + f"  max change from n/2: {ch:.2f}")


def _convergence(problem, n_max, rows_file, workers):
    import numpy as np
    from SALib.sample import sobol as sobol_sample

    from calib.sensitivity._sampling import feature_rows, salib_problem
    from calib.sensitivity.sobol import complete_blocks, indices

    sp = salib_problem(problem)
    X = sobol_sample.sample(sp, n_max, calc_second_order=False, seed=0)
    nf = len(problem.targets.features)
    rows = {}
    if rows_file and Path(rows_file).exists():
        for line in Path(rows_file).read_text().splitlines():
            r = json.loads(line)
            rows[r["i"]] = [r["features"].get(f) for f in problem.targets.features] if r["ok"] else None
    todo = [i for i in range(len(X)) if i not in rows]
    t0 = time.perf_counter()
    if todo:
        new = feature_rows(problem, X[todo], workers)
        with open(rows_file, "a") if rows_file else open("/dev/null", "w") as out:
            for i, y in zip(todo, new):
                rows[i] = y
                out.write(json.dumps({"i": i, "ok": y is not None,
                                      "features": dict(zip(problem.targets.features, y or []))}) + "\n")
    wall = time.perf_counter() - t0
    Y = np.array([r if r is not None else [np.nan] * nf for r in (rows[i] for i in range(len(X)))], dtype=float)
    failed = np.isnan(Y[:, 0])
    print(f"convergence study: {n_max} base samples, {len(X)} rows ({int(failed.sum())} failed: their blocks dropped), "
          f"{wall:.0f} s evaluating {len(todo)} new rows")
    last = None
    n = 4
    while n <= n_max:
        Yn = Y[: n * (len(problem.space) + 2)]
        n_p = len(problem.space)
        print(f"  n_base {n}: {len(complete_blocks(Yn, n_p)) // (n_p + 2)} complete blocks")
        S1, ST, S1c, STc = indices(sp, Yn, 0)
        change = np.max(np.abs(ST - last), axis=1) if last is not None else np.full(nf, np.nan)
        _table(problem, ST, STc, change, n)
        last = ST
        n *= 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
