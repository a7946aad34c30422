"""Benchmark: wall time and accuracy of the reference-model solvers, as ratios against baselines run
in the same process.

Run: ``python bench/bench_reference.py`` (from the repository root). Three tables:

1. every solver against scipy's BDF with a finite-difference Jacobian (what one gets without this
   project). Accuracy: SDOF stick-slip frequency against its closed form (Coulomb mu_s 0.5 -> 0.4
   for the switch law; mu_s = the regularized curve's peak for the smooth law), 3-DOF the largest state
   error against a Radau rtol 1e-10 run (the issue's reference; it was rtol 1e-12 before; the run's
   last line compares it with CVODES at rtol 1e-11 as a check of the reference itself).
2. the 3-DOF Appendix B run, today's path (before the validated default: LSODA at rtol 1e-7, Radau
   if LSODA gives up, no check) against the new default ("auto": CVODES checked against a 10x
   tighter run) at equal accuracy: today's path is tightened until its error is no larger than the
   new default's, and the ratio is taken there.
3. the SDOF with beta*eps = 1e6, where today's path returns a wrong frequency without complaint: both
   paths' time and frequency error against Radau rtol 1e-9 in the same run (the issue measured 5.0206
   Hz) and the switch model's closed form with mu_s = the curve's peak (5.0209 Hz).

Octave's ode15s took 2.46 s for the 3-DOF run on a machine like this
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

from core.errors import EvaluationFailure  # noqa: E402
from signals.stickslip import analyze_relative_velocity  # noqa: E402
from model.friction import ExponentialLaw  # noqa: E402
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


def todays_path(system, law, t_end, t_eval, rtol=1e-7, atol=1e-10, stick_tolerance=1e-3):
    """The automatic choice as it was before validation: LSODA, Radau if LSODA gives up, no check."""
    try:
        return simulate_regularized(system, law, t_end, t_eval=t_eval, rtol=rtol, atol=atol, method="LSODA",
                                    check=False, stick_tolerance=stick_tolerance)
    except EvaluationFailure:
        return simulate_regularized(system, law, t_end, t_eval=t_eval, rtol=rtol, atol=atol, method="Radau",
                                    check=False, stick_tolerance=stick_tolerance)


def state_errors(trajectory, truth):
    """Largest |x - x_ref| m and |v - v_ref| m/s over the grid and the coordinates."""
    return np.abs(trajectory.x - truth.x).max(), np.abs(trajectory.v - truth.v).max()


def stick_frequency(trajectory):
    """Hz from the mean interval between stick onsets, the first (end of the initial stick) left out."""
    sticks = np.array([t for t, kind in trajectory.events if kind == "stick"])
    return 1.0 / np.mean(np.diff(sticks[1:])) if sticks.size > 2 else float("nan")


def three_dof_equal_accuracy(sys3, truth, t_eval) -> None:
    print("\n3-DOF Appendix B, 1 s, 10 000 outputs: today's path vs the new default against Radau rtol 1e-10")
    # best of 7: the new default takes tens of ms, where a shared machine's noise is largest
    wall_new, new = best_of(lambda: simulate_regularized(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval=t_eval), repeat=7)
    dx_new, dv_new = state_errors(new, truth)
    print(f"  {'path':44} {'wall s':>8} {'max |dx| m':>11} {'max |dv| m/s':>13}  n_rhs")
    print(f"  {'new default ' + new.solver:44} {wall_new:8.3f} {dx_new:11.1e} {dv_new:13.1e}  {new.n_rhs}"
          f"   ({new.check.summary()}; its error estimate {new.check.error:.1e} of the range)")
    equal = None
    for rtol in (1e-7, 1e-8, 1e-9, 1e-10):
        wall, old = best_of(lambda: todays_path(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval, rtol=rtol, atol=rtol * 1e-3))
        dx, dv = state_errors(old, truth)
        print(f"  {f'today {old.solver} rtol {rtol:.0e}':44} {wall:8.3f} {dx:11.1e} {dv:13.1e}  {old.n_rhs}")
        if rtol == 1e-7:
            at_default = wall
        if equal is None and dx <= dx_new and dv <= dv_new:
            equal = (rtol, wall)
    print(f"  ratio today / new at the default tolerances (rtol 1e-7): {at_default / wall_new:.1f}x")
    if equal is None:
        print("  today's path did not reach the new default's accuracy down to rtol 1e-10")
    else:
        print(f"  ratio today / new at equal accuracy (today at rtol {equal[0]:.0e}): {equal[1] / wall_new:.1f}x")
    tight = simulate_regularized(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval=t_eval, rtol=1e-11, atol=1e-14,
                                 method="cvodes")
    print("  reference self-check: CVODES at rtol 1e-11 differs from it by "
          "max |dx| %.1e m, |dv| %.1e m/s" % state_errors(tight, truth))


def narrow_sdof_validation(closed_form) -> None:
    print("\nSDOF, beta*eps = 1e6, 2 s on the default grid: today's path vs the new default (frequency errors "
          "against Radau rtol 1e-9 of this run and the closed form)")
    for label, law in (("alfa 0.5, beta 10, eps 1e5", ExponentialLaw(mag=0.4, fr=1.25, alfa=0.5, beta=10, epsi=1e5)),
                       ("alfa 50, beta 1000, eps 1e3", ExponentialLaw(mag=0.4, fr=1.25, alfa=50, beta=1000, epsi=1e3))):
        sdof, tol = sdof_system(), 0.5e-5  # stick band 0.5/(beta*eps/10) m/s, as the test suite's convergence test
        radau = simulate_regularized(sdof, law, 2.0, rtol=1e-9, atol=1e-12, method="Radau", stick_tolerance=tol)
        f_ref, f_cf = stick_frequency(radau), closed_form(law.peak()[1], 0.4)
        wall_old, old = best_of(lambda: todays_path(sdof, law, 2.0, None, stick_tolerance=tol))
        wall_new, new = best_of(lambda: simulate_regularized(sdof, law, 2.0, stick_tolerance=tol))
        print(f"  {label}: Radau rtol 1e-9 {f_ref:.5f} Hz, closed form {f_cf:.5f} Hz")
        for name, wall, tr in (("today " + solver_name(old), wall_old, old),
                               ("new default " + solver_name(new), wall_new, new)):
            f = stick_frequency(tr)
            checked = f"  [{tr.check.summary()}]" if tr.check else "  [no check]"
            print(f"    {name:34} {wall:7.3f} s  {f:.5f} Hz  err vs Radau {(f - f_ref) / f_ref:+.1e}, "
                  f"vs closed form {(f - f_cf) / f_cf:+.1e}{checked}")
        print(f"    ratio new / today: {wall_new / wall_old:.2f} (wall time; the new default made "
              f"{len(new.check.runs)} runs)")


def solver_name(trajectory):
    return trajectory.solver.split("/")[-1]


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
    rows.append(("SDOF", f"{tr.solver} (default, checked), exact Jacobian", wall, wall / base,
                 f"f err {abs(f - f_smooth) / f_smooth:.1e} (vs mu_s = peak 0.4747)"))
    wall, tr = best_of(lambda: simulate_switch(sdof, SDOF_CASE_A_SWITCH, 2.0, t_eval=t_eval))
    sticks = np.array([t for t, kind in tr.events if kind == "stick"])
    f = 1 / np.mean(np.diff(sticks))
    rows.append(("SDOF", f"switch law, {tr.solver}", wall, wall / base,
                 f"f err {abs(f - f_switch) / f_switch:.1e} (vs closed form, mu_s 0.5)"))
    # 3-DOF, 1 s
    sys3 = three_dof_system()
    t_eval = np.linspace(0, 1, 10_000)
    truth = simulate_regularized(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval=t_eval, rtol=1e-10, atol=1e-13, method="Radau")
    ref = np.hstack([truth.x, truth.v])
    base, (x, v) = best_of(lambda: plain_bdf(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval), repeat=1)
    rows.append(("3-DOF", "scipy BDF, FD Jacobian (baseline)", base, 1.0,
                 f"max |dx| {np.abs(x - truth.x).max():.1e} m, |dv| {np.abs(v - truth.v).max():.1e} m/s"))
    for method in ("cvodes", "LSODA", "BDF", "Radau"):
        wall, tr = best_of(lambda: simulate_regularized(sys3, THESIS_3DOF_FRICTION, 1.0, t_eval=t_eval, method=method,
                                                        check=False))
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
    three_dof_equal_accuracy(sys3, truth, t_eval)
    narrow_sdof_validation(closed_form_frequency)


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):   # baselines and project code alike: one BLAS thread
        main()
