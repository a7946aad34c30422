"""Benchmark: wall time and accuracy of the reference-model solvers, as ratios against scipy's BDF.

Run: ``python bench/bench_reference.py`` (from the repository root). The baseline is scipy's BDF on
the same problem with a finite-difference Jacobian (what one gets without this project), run in the
same process. Accuracy: SDOF stick-slip frequency against its closed form (Coulomb mu_s 0.5 -> 0.4
for the switch law; mu_s = the regularized curve's peak for the smooth law), 3-DOF the largest state
error against a rtol 1e-12 run. Octave's ode15s took 2.46 s for the 3-DOF run on a machine like this
(tests/data/octave_3dof/octave_summary.txt).
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from signals.stickslip import analyze_relative_velocity  # noqa: E402
from model.reference import SDOF_CASE_A_FRICTION, SDOF_CASE_A_SWITCH, THESIS_3DOF_FRICTION  # noqa: E402
from model.reference import sdof_system, three_dof_system  # noqa: E402
from model.solve import simulate_regularized, simulate_switch  # noqa: E402
from model.solve.regularized import _state_space  # noqa: E402


def closed_form_frequency(mu_s, mu_k, m=2.0, k=1e4, N=1e4, v=1.0):
    D, w = (mu_s - mu_k) * N / k, math.sqrt(k / m)
    return 1 / (2 * D / v + (2 * math.pi - 2 * math.atan(D * w / v)) / w)


def best_of(fn, repeat=3):
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return min(times), out


def plain_bdf(system, law, t_end, t_eval):
    rhs, _, _ = _state_space(system, law)
    y0 = np.concatenate((system.x0, system.v0))
    sol = solve_ivp(rhs, (0, t_end), y0, method="BDF", t_eval=t_eval, rtol=1e-7, atol=1e-10)
    n = system.n_dof
    return sol.y[:n].T, sol.y[n:].T


def main() -> None:
    rows = []
    # SDOF, 2 s
    sdof = sdof_system()
    t_eval = np.linspace(0, 2, 20_001)
    f_smooth = closed_form_frequency(SDOF_CASE_A_FRICTION.peak()[1], 0.4)
    f_switch = closed_form_frequency(0.5, 0.4)
    base, (x, v) = best_of(lambda: plain_bdf(sdof, SDOF_CASE_A_FRICTION, 2.0, t_eval))
    f = analyze_relative_velocity(t_eval, sdof.relative_velocity(t_eval, v), 1e-3).frequency_hz
    rows.append(("SDOF", "scipy BDF, FD Jacobian (baseline)", base, 1.0, f"f err {abs(f - f_smooth) / f_smooth:.1e}"))
    wall, tr = best_of(lambda: simulate_regularized(sdof, SDOF_CASE_A_FRICTION, 2.0, t_eval=t_eval))
    f = analyze_relative_velocity(tr.t, tr.v_rel, 1e-3).frequency_hz
    rows.append(("SDOF", f"regularized {tr.solver}, exact Jacobian", wall, wall / base,
                 f"f err {abs(f - f_smooth) / f_smooth:.1e} (vs mu_s = peak 0.4747)"))
    wall, tr = best_of(lambda: simulate_switch(sdof, SDOF_CASE_A_SWITCH, 2.0, t_eval=t_eval))
    sticks = np.array([t for t, kind in tr.events if kind == "stick"])
    f = 1 / np.mean(np.diff(sticks))
    rows.append(("SDOF", f"switch law, {tr.solver}", wall, wall / base,
                 f"f err {abs(f - f_switch) / f_switch:.1e} (vs closed form, mu_s 0.5)"))
    # 3-DOF, 1 s
    sys3 = three_dof_system()
    t_eval = np.linspace(0, 1, 10_000)
    truth = simulate_regularized(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval=t_eval, rtol=1e-12, atol=1e-14, method="Radau")
    ref = np.hstack([truth.x, truth.v])
    base, (x, v) = best_of(lambda: plain_bdf(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval), repeat=1)
    rows.append(("3-DOF", "scipy BDF, FD Jacobian (baseline)", base, 1.0,
                 f"max |dx| {np.abs(x - truth.x).max():.1e} m, |dv| {np.abs(v - truth.v).max():.1e} m/s"))
    for method in ("LSODA", "BDF", "Radau"):
        wall, tr = best_of(lambda: simulate_regularized(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval=t_eval, method=method))
        err = np.abs(np.hstack([tr.x, tr.v]) - ref)
        rows.append(("3-DOF", f"regularized {method}, exact Jacobian", wall, wall / base,
                     f"max |dx| {err[:, :3].max():.1e} m, |dv| {err[:, 3:].max():.1e} m/s"))
    wall, tr = best_of(lambda: simulate_switch(sys3, SDOF_CASE_A_SWITCH.__class__(mu_s=0.5025, mu_k=0.402), 1.0,
                                               t_eval=t_eval))
    rows.append(("3-DOF", f"switch law (mu_s 0.5025, mu_k 0.402), {tr.solver}", wall, wall / base,
                 f"{len(tr.events)} transitions (a different law: no state comparison)"))
    print(f"{'model':6} {'solver':52} {'wall s':>8} {'ratio':>7}  accuracy")
    for model, name, wall, ratio, acc in rows:
        print(f"{model:6} {name:52} {wall:8.3f} {ratio:7.3f}  {acc}")
    print("Octave ode15s on the 3-DOF (reference folder): 2.463 s")


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):   # baselines and project code alike: one BLAS thread
        main()
