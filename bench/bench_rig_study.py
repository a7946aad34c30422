"""Wall time of the main rig study (f_ss, modes A/B and mu_s together) against its 60 s target.

Runs ``studies/rig_4mms_8bar.toml`` (least_squares with the model's Jacobian, its budget or
``--n-trials``) into a temporary SQLite storage and prints, in the same run:

- the study's wall time against the target (<= 60 s on 2 cores) and the CPU time it used (the
  machine is shared: wall / CPU says how much of the wall time was waiting for a core);
- every target at the optimum: value, own uncertainty (an irregular run's rate), residual, met or not;
- how the Jacobian was obtained (the study result's ``jacobian`` record);
- baseline: the same points through ``calib.problem.objective.evaluate_point`` without optimizer or storage
  (ratio study / baseline = the service's overhead);
- one Jacobian from the model's hook against the same Jacobian by forward differences of the model
  (one evaluation per parameter, what scipy's differences cost), timed at the optimum;
- with ``--long-run S``: the optimum's stick-slip rate over a run of S s from rest (3 s transient
  dropped), against the feature the study used.

Usage: ``python bench/bench_rig_study.py [--n-trials N] [--long-run 30]``
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGET_WALL_S = 60.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-trials", type=int, default=None, help="budget (default: the study file's)")
    ap.add_argument("--long-run", type=float, default=0.0, help="seconds of a run from rest at the optimum (0: skip)")
    args = ap.parse_args(argv)

    import numpy as np
    import optuna

    from calib.models import build_model
    from calib.problem.objective import evaluate_point, residual_jacobian
    from calib.study.runner import run_study
    from calib.study.storage import stored_evaluations
    from calib.study.spec import read_study_file

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        t0, c0 = time.perf_counter(), time.process_time()
        spec = read_study_file(ROOT / "studies" / "rig_4mms_8bar.toml", n_trials=args.n_trials, storage=url)
        t_load = time.perf_counter() - t0
        t1 = time.perf_counter()
        study, result = run_study(spec)
        t_study, cpu = time.perf_counter() - t1, time.process_time() - c0
        points = [e.x for e in stored_evaluations(study, spec.problem)]

    total = t_load + t_study
    n = len(points)
    print(f"rig study {spec.name}: {result.status}, {result.n_evaluations_total} evaluations "
          f"({result.n_failed_total} failed), best chi-square {result.best_cost:.4g}")
    print(f"wall time, load + study: {total:7.2f} s  against the target {TARGET_WALL_S:.0f} s: "
          f"{total / TARGET_WALL_S:.2f} x ({'met' if total <= TARGET_WALL_S else 'NOT met'}); CPU {cpu:.2f} s "
          f"(wall / CPU {total / cpu:.2f}: the rest waited for a core)")
    print(f"  load + validate (builds the model, reference modes): {t_load:6.2f} s; study: {t_study:6.2f} s "
          f"({t_study / n * 1e3:.0f} ms per stored evaluation)")
    print(f"  machine: {os.cpu_count()} cores, load average (1 min) {load0:.1f} before the study, "
          f"{os.getloadavg()[0]:.1f} after")
    t = spec.problem.targets
    feats = result.best_features
    met = 0
    for name, f, y, s, r in zip(t.names, t.features, t.values, t.sigmas, result.best_residuals):
        own = feats.get(f"{f}_uncertainty")
        ok = abs(r) <= 1
        met += ok
        extra = "" if own is None else f" (own uncertainty {own:.3g}, periodic {feats.get('stick_slip_periodic'):.0f})"
        verdict = "met" if ok else "NOT met"
        print(f"  {name:22s} {feats[f]:10.5g}{extra} target {y:g} +- {s:g}: {r:+.2f} sigma {verdict}")
    print(f"targets met: {met} of {len(t.names)}")
    jac = result.jacobian
    print(f"Jacobian: {jac.get('source')}; {jac.get('n_jacobians', 0)} computed; exact for {jac.get('exact_targets')}, "
          f"partly {jac.get('partly_exact_targets')}, not for {jac.get('difference_targets')}")

    fresh = build_model(spec.model_name, "nominal", dict(_options(spec)))
    problem = spec.problem.__class__(fresh.at_nominal(spec.problem.space.nominal()), spec.problem.space,
                                     spec.problem.targets, spec.problem.prior)
    t0 = time.perf_counter()
    for x in points:
        evaluate_point(problem, x)
    t_base = time.perf_counter() - t0
    print(f"baseline: the same {n} points, evaluate_point, no optimizer or storage: {t_base:6.2f} s; "
          f"ratio study / baseline {t_study / t_base:.2f}")

    x = np.asarray(result.best_x)
    ev = evaluate_point(problem, x)
    t0 = time.perf_counter()
    residual_jacobian(problem, x, ev)
    t_hook = time.perf_counter() - t0
    t0 = time.perf_counter()
    for j in range(len(x)):
        e = np.zeros(len(x))
        e[j] = 1e-4
        evaluate_point(problem, x + e)
    t_fd = time.perf_counter() - t0
    print(f"one Jacobian at the optimum: model hook {t_hook:.2f} s, forward differences ({len(x)} evaluations) "
          f"{t_fd:.2f} s: {t_fd / t_hook:.1f} x")

    if args.long_run > 0:
        _long_run(problem, result.best_values, args.long_run, feats)
    return 0


def _options(spec):
    import tomllib

    return tomllib.loads(spec.text).get("model", {}).get("options", {})


def _long_run(problem, values, seconds, feats):
    """The optimum's mean rate of gross slip onsets over a long run from rest, in 6 s windows."""
    import numpy as np
    from threadpoolctl import threadpool_limits

    from calib.models.rig_orbit import orbit_point
    from model.solve.event_driven import STICK
    from model.solve.switch_exact import Engine, simulate_exact

    m = problem.model
    with threadpool_limits(1):
        c = m.compiled(values)
        point, _ = orbit_point(c, m.law(c, "switch"), m.orbit_search)
        eng = Engine(point.system, point.law)
        run = simulate_exact(eng.system, eng.law, np.array([0.0, seconds]), engine=eng)
    on = np.array([ev.t for ev in run.events if ev.kind == "slip" and all(md == STICK for md in ev.modes_minus)])
    late = on[on >= 3.0]
    windows = []
    for a in np.arange(3.0, seconds - 1e-9, 6.0):
        d = np.diff(on[(on >= a) & (on < a + 6.0)])
        if d.size:
            windows.append(1.0 / d.mean())
    rate = (late.size - 1) / (late[-1] - late[0]) if late.size > 1 else math.nan
    print(f"long run at the optimum ({seconds:g} s from rest, 3 s dropped): {rate:.4f} Hz over {late.size - 1} cycles; "
          f"6 s windows {np.round(windows, 3).tolist()}; the study's feature "
          f"{feats.get('stick_slip_frequency', math.nan):.4f} "
          f"+- {feats.get('stick_slip_frequency_uncertainty', 0):.3g} Hz")


if __name__ == "__main__":
    raise SystemExit(main())
