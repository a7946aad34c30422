"""Benchmark: a 3 s driven rig simulation against a plain scipy BDF integration of the same model.

Fast path: :func:`model.rig.sim.simulate.simulate_rig` (modes below 400 Hz + static correction, casadi
CVODES with the AD Jacobian). Baseline: the same equations on the FULL free coordinates (no modal
truncation) integrated by ``scipy.integrate.solve_ivp(method="BDF")`` without a Jacobian (finite
differences), as one would write it first. The baseline is too slow for 3 s, so both are also timed
over the same short span (``--span``, default 0.1 s) and the ratio is taken there; the rod forces
of the two runs over that span are compared as an accuracy check.

Also printed: scipy LSODA with the analytic Jacobian on the same reduced model (the integrator
choice of :mod:`model.rig.sim.simulate`).

Run: ``python bench/bench_rig_simulate.py [--span 0.1]``
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from model.rig.compile import compile_rig  # noqa: E402
from model.rig.spec.load import load_rig  # noqa: E402
from model.rig.sim.analysis import stick_slip  # noqa: E402
from model.rig.sim.reduce import reduce_rig  # noqa: E402
from model.rig.sim.smooth import SmoothEquations  # noqa: E402
from model.rig.sim.simulate import simulate_rig  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--span", type=float, default=0.1, help="s, span of the baseline comparison")
    ap.add_argument("--duration", type=float, default=3.0, help="s, the fast driven run")
    args = ap.parse_args()
    model = compile_rig(load_rig("thesis", "thesis-calibrated"))
    t0 = time.perf_counter()
    traj = simulate_rig(model, args.duration)
    wall_fast = time.perf_counter() - t0
    ss = stick_slip(traj)
    print(f"fast: {args.duration:g} s simulated in {wall_fast:.2f} s wall ({traj.rig.m} reduced coordinates, "
          f"{traj.solver}, {traj.n_rhs} rhs); stick-slip {ss.force.frequency_hz} Hz, {ss.force.n_cycles} cycles")
    t0 = time.perf_counter()
    short = simulate_rig(model, args.span)
    wall_short = time.perf_counter() - t0
    t0 = time.perf_counter()
    lsoda = simulate_rig(model, args.span, solver="LSODA", reduced=short.rig)
    wall_lsoda = time.perf_counter() - t0
    print(f"span {args.span:g} s, same reduced model: casadi CVODES (AD Jacobian) {wall_short:.2f} s, "
          f"scipy LSODA (analytic Jacobian) {wall_lsoda:.2f} s; rod force max difference "
          f"{np.max(np.abs(lsoda.wire_tension - short.wire_tension)):.3g} N")
    full = reduce_rig(model, None)
    eq = SmoothEquations(full, model.friction_law)
    grid = short.t
    t0 = time.perf_counter()
    sol = solve_ivp(eq.rhs, (0.0, grid[-1]), np.zeros(2 * full.m), method="BDF", t_eval=grid, rtol=1e-6, atol=1e-9)
    wall_bdf = time.perf_counter() - t0
    if sol.status != 0:
        print(f"baseline BDF failed: {sol.message}")
        return
    q, qd = sol.y[:full.m].T, sol.y[full.m:].T
    tension = eq.tension(sol.t, q, qd)
    diff = np.max(np.abs(tension - short.wire_tension))
    print(f"span {args.span:g} s: fast {wall_short:.2f} s, scipy BDF full model ({full.m} coordinates, no Jacobian) "
          f"{wall_bdf:.2f} s, {eq.calls} rhs  ->  speed-up {wall_bdf / wall_short:.1f}x")
    print(f"rod force max |fast - BDF full| over the span: {diff:.3g} N (of {np.ptp(tension):.3g} N range)")
    print(f"3 s estimate for the baseline at its span rate: {wall_bdf * args.duration / args.span:.0f} s "
          f"(ratio to the fast 3 s run {wall_bdf * args.duration / args.span / wall_fast:.0f}x)")


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):   # baselines and project code alike: one BLAS thread
        main()
