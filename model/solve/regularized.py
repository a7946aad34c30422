"""Regularized friction: the whole run is one stiff ODE, integrated implicitly with an exact Jacobian.

The automatic choice does not trust a single run: a stiff integrator can finish without complaint and
still be wrong on a narrow regularization. Measured on the SDOF with beta*eps = 1e6 (1 to 3 s runs):
LSODA at rtol 1e-7 returned stick-slip frequencies 0.04 % to 18 % off Radau's 5.0206 Hz, CVODES at
rtol 1e-7 one 1.4 % off, neither reporting a failure, while Radau's runs at rtol 1e-7 and 1e-8 agreed
to 1e-6 of the range. Every automatic answer is therefore the tighter of two runs that agree (see
:func:`simulate_regularized`).
"""
from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.integrate import solve_ivp

from core.errors import EvaluationFailure, InputError
from model.reference.system import LinearFrictionSystem, SolverCheck, SolverRun, Trajectory
from model.solve.cvodes import casadi_ode, disagreement, integrate

METHODS = ("auto", "cvodes", "LSODA", "Radau", "BDF")
# The accepted estimated error, as a fraction of each state's range over the run. Why 1e-3: the known
# wrong answers above differ from a 10x tighter run by 0.18 to 0.64 of the range (a stick-slip cycle
# out of phase); good runs at rtol 1e-7 differ by ~1e-6 (Radau), 1.1e-4 (CVODES, Appendix B 3-DOF,
# the brake velocity v3) and up to 7e-4 (CVODES and LSODA, SDOF: the slip onset's 375 m/s^2 turns a
# small phase error into a large velocity difference). 1e-3 is above every good run measured and 180x
# below the smallest wrong one. On the SDOF it holds the stick-slip frequency to about 1e-5 (a state
# difference of 1.2e-2 was measured with 6.6e-5 in frequency), below what a calibration target
# resolves, and it is a tenth of a percent of what a plot shows.
ERROR_BOUND = 1e-3
CHECK_FACTOR = 0.1     # the check run's tolerances (rtol and atol) relative to the run it checks
RTOL_FLOOR = 1e-13     # no run below this rtol (scipy's integrators raise anything under 2.2e-14)
# The automatic choice (see :func:`_auto_stages`): CVODES first (on the Appendix B run one CVODES run
# is 17x faster than LSODA, the checked pair 9x, bench/bench_reference.py), Radau last (slowest, and
# the one that stayed consistent on narrow regularizations); LSODA takes CVODES's place when casadi
# cannot express the law or the drive.
TIGHTEST_FIRST_STAGE = 1e-9   # the first stage tightens to at least this rtol before it hands over
RADAU_START = 1e-7            # Radau starts here at the loosest (at 1e-4 vs 1e-5 it differed by > the range, SDOF A)
QUANTITY = "state on the output grid, max |difference| / range"


def _auto_stages(rtol: float, first: str) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """The runs of the automatic choice as (method, tolerance factors relative to the requested ones).

    ``first`` at x1, x0.1, x0.01 and on down to rtol :data:`TIGHTEST_FIRST_STAGE` if the requested rtol
    is loose; then Radau at two levels starting at :data:`RADAU_START` (or the requested rtol if tighter).
    """
    lowest = max(min(rtol * 1e-2, TIGHTEST_FIRST_STAGE), RTOL_FLOOR)
    levels = int(np.floor(np.log10(rtol / lowest) + 1e-9)) + 1
    radau = min(1.0, RADAU_START / rtol)
    return (first, tuple(10.0 ** -k for k in range(max(levels, 1)))), ("Radau", (radau, radau * CHECK_FACTOR))


def _state_space(system: LinearFrictionSystem, law):
    """Right-hand side and Jacobian of ``y = [x, v]``; both count their calls in ``calls``."""
    n = system.n_dof
    Minv = np.linalg.inv(system.M)
    MinvK, MinvC, Minvw = Minv @ system.K, Minv @ system.C, Minv @ system.w
    N, w = system.normal_force, system.w
    J = np.zeros((2 * n, 2 * n))
    J[:n, n:] = np.eye(n)
    J[n:, :n] = -MinvK
    calls = [0]

    def rhs(t, y):
        calls[0] += 1
        x, v = y[:n], y[n:]
        v_rel = w @ v + system.surface_velocity(t)
        F = float(law.mu(v_rel)) * N
        a = Minv @ system.force(t) - MinvK @ x - MinvC @ v - Minvw * F
        return np.concatenate((v, a))

    def jac(t, y):
        v_rel = w @ y[n:] + system.surface_velocity(t)
        J[n:, n:] = -MinvC - N * float(law.dmu_dv(v_rel)) * np.outer(Minvw, w)
        return J.copy()

    return rhs, jac, calls


def state_difference(a: np.ndarray, b: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    """Per state, ``max_t |a - b|`` over the state's range ``max_t |b|`` (floored at ``atol / rtol``,
    the size below which the integrator controls the absolute error): a, b : (n_steps, 2 n_dof)."""
    scale = np.maximum(np.abs(b).max(axis=0), atol / rtol)
    return np.abs(a - b).max(axis=0) / scale


def _scipy_run(name, system, law, y0, t_end, t_eval, rtol, atol, max_step):
    rhs, jac, calls = _state_space(system, law)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # LSODA's own chatter; failure is checked below
        sol = solve_ivp(rhs, (0.0, t_end), y0, method=name, t_eval=t_eval, rtol=rtol, atol=atol, jac=jac,
                        max_step=max_step)
    failure = "" if sol.status == 0 else f"failed at t = {sol.t[-1]:.6g} s: {sol.message}"
    run = SolverRun(name, rtol, atol, calls[0], time.perf_counter() - start, failure)
    return (sol.y.T if sol.status == 0 else None), run


def _check_grid(t_eval, t_end):
    t_eval = np.asarray(t_eval, dtype=float)
    if t_eval.ndim != 1 or t_eval.size == 0 or not np.all(np.isfinite(t_eval)):
        raise InputError("t_eval", "must be a non-empty 1-D array of finite times", t_eval.shape,
                         "give output times in s")
    if t_eval[0] < 0 or t_eval[-1] > t_end or np.any(np.diff(t_eval) <= 0):
        raise InputError("t_eval", f"must increase strictly within [0, {t_end:g}] s",
                         f"{t_eval[0]:g} .. {t_eval[-1]:g} s", "give increasing output times inside the run")
    return t_eval


def simulate_regularized(system: LinearFrictionSystem, law, t_end: float, t_eval=None, rtol: float = 1e-7,
                         atol: float = 1e-10, method: str = "auto", stick_tolerance: float = 1e-3,
                         max_step: float = np.inf, check: bool | None = None,
                         error_bound: float = ERROR_BOUND) -> Trajectory:
    """Integrate ``system`` with the smooth friction ``law`` from 0 to ``t_end`` s.

    Parameters
    ----------
    law : object with ``mu(v)`` and ``dmu_dv(v)`` (e.g. :class:`~model.friction.ExponentialLaw`)
    t_eval : (n_steps,) s output times; default 100 per ms of the run capped at 100 001 points
    rtol, atol : tolerances of the first run (atol in m and m/s)
    method : "auto" (validated, see below), or one integrator: "cvodes" (casadi's CVODES, BDF with an
        AD Jacobian; needs a law and a drive written for casadi, as the thesis's are), "LSODA",
        "Radau" or "BDF" (scipy, analytic Jacobian). Measured on the Appendix B 3-DOF run, one BLAS
        thread, rtol 1e-7, 10 000 outputs (bench/bench_reference.py): CVODES 0.019 s, LSODA 0.33 s,
        BDF 0.94 s, Radau 2.3 s; "auto" 0.036 s (two CVODES runs) and more accurate than LSODA.
    stick_tolerance : m/s, ``|v_rel|`` below which the trajectory's ``stick`` flag is set
    check : for an explicit ``method``, also run it at 10x tighter tolerances and record the
        difference in ``Trajectory.check`` (no escalation; the tighter run is returned). Default: on
        for "cvodes" (it costs milliseconds), off for the scipy methods (it costs a second, longer run).
        "auto" always checks.
    error_bound : the largest accepted estimated error, as a fraction of each state's range over the
        run (default :data:`ERROR_BOUND`, why it is 1e-3 is written there)

    The automatic choice ("auto") runs CVODES (LSODA if the law or drive is not casadi-able) at the
    given tolerances and at 10x tighter ones and compares the state on the output grid: each state's
    largest difference over its range. Within ``error_bound`` the tighter run is returned, and the
    difference (to first order the looser run's error, so an upper estimate of the returned one's) is
    ``Trajectory.check.error``. Otherwise it escalates: 10x tighter again (down to rtol 1e-9 at least),
    then Radau at two levels (:func:`_auto_stages`); ``Trajectory.check.runs`` lists every run made,
    ``wall_time_s`` and ``n_rhs`` count them all.

    Raises
    ------
    InputError
        for an unknown method, a non-positive duration or bound, a bad output grid, or "cvodes" with a
        law or drive that casadi cannot express.
    EvaluationFailure
        when the integrator gives up (explicit method: its message is the reason), or when "auto" finds
        no two runs that agree within ``error_bound`` (the reason lists the runs and the best estimate).
    """
    if method not in METHODS:
        raise InputError("integrator", f"must be one of {METHODS}", method, "choose a stiff method")
    if not t_end > 0:
        raise InputError("duration", "must be > 0 s", t_end, "give a positive end time")
    if not error_bound > 0:
        raise InputError("error_bound", "must be > 0 (a fraction of each state's range)", error_bound,
                         f"use e.g. {ERROR_BOUND:g}")
    if t_eval is None:
        t_eval = np.linspace(0.0, t_end, int(min(100_001, max(1001, t_end * 1e5))))
    t_eval = _check_grid(t_eval, t_end)
    y0 = np.concatenate((system.x0, system.v0)).astype(float)
    start = time.perf_counter()
    ode, why_not = casadi_ode(system, law) if method in ("auto", "cvodes") else (None, "")
    if ode is not None:
        rhs, _, _ = _state_space(system, law)
        offset = np.linspace(1.0, 2.0, y0.size) * 1e-4  # off the initial state, so that v_rel != 0
        why_not = disagreement(ode, rhs, [(0.0, y0), (0.37 * t_end, y0 + offset), (t_end, y0 - offset)])
        ode = None if why_not else ode
    if method == "cvodes" and ode is None:
        raise InputError("integrator 'cvodes'", "needs a law and a drive that accept casadi symbols", why_not,
                         "use method='auto' or a scipy method")
    if method == "auto":
        stages = _auto_stages(rtol, "cvodes" if ode is not None else "LSODA")
    else:
        stages = ((method, (1.0, CHECK_FACTOR) if (method == "cvodes" if check is None else check) else (1.0,)),)

    def run(name, factor):
        r, a = max(rtol * factor, RTOL_FLOOR), atol * factor
        if name == "cvodes":
            return integrate(ode, y0, t_eval, r, a, max_step)
        return _scipy_run(name, system, law, y0, t_end, t_eval, r, a, max_step)

    runs, states, answer, compared, error = [], [], None, None, None
    for name, factors in stages:
        previous = None
        for factor in factors:
            if previous is not None and max(rtol * factor, RTOL_FLOOR) == runs[previous].rtol:
                continue  # at the floor: a second identical run would agree with itself and prove nothing
            Y, r = run(name, factor)
            runs.append(r)
            states.append(Y)
            if Y is None:
                continue
            if previous is not None:
                per_state = state_difference(states[previous], Y, r.rtol, r.atol)
                if error is None or per_state.max() < error.max() or method != "auto":
                    compared, error = (previous, len(runs) - 1), per_state
                if per_state.max() <= error_bound:
                    answer = len(runs) - 1
                    break
            previous = len(runs) - 1
        if answer is not None:
            break
    wall = time.perf_counter() - start
    if method == "auto" and answer is None:
        best = f"closest pair {error.max():.1e} of the range" if error is not None else "no two runs finished"
        raise EvaluationFailure(f"no two runs agreed within {error_bound:g} of the range ({best}): "
                                + "; ".join(_describe(r) for r in runs))
    if answer is None:  # explicit method: the tighter run if it finished, else the requested one
        finished = [i for i, Y in enumerate(states) if Y is not None]
        if not finished:
            failures = "; ".join(f"rtol {r.rtol:.0e}: {r.failure}" for r in runs)
            raise EvaluationFailure(f"{method} integrator {failures}")
        answer = finished[-1]
    solver_check = None
    if len(runs) > 1:
        n_states = 2 * system.n_dof
        solver_check = SolverCheck(
            quantity=QUANTITY, runs=tuple(runs), compared=compared,
            error=float(error.max()) if error is not None else float("nan"),
            error_by_coordinate=error if error is not None else np.full(n_states, np.nan), bound=error_bound,
            passed=bool(error is not None and error.max() <= error_bound))
    return _trajectory(system, law, t_eval, states[answer], runs[answer].method, stick_tolerance, wall,
                       sum(r.n_rhs for r in runs), solver_check)


def _describe(run: SolverRun) -> str:
    return f"{run.method} rtol {run.rtol:.0e} " + (run.failure if run.failure else "finished")


def _trajectory(system, law, t, Y, method, stick_tolerance, wall, n_rhs, check) -> Trajectory:
    n = system.n_dof
    x, v = Y[:, :n], Y[:, n:]
    v_rel = system.relative_velocity(t, v)
    F = np.asarray(law.mu(v_rel), dtype=float) * system.normal_force
    stick = np.abs(v_rel) < stick_tolerance
    change = np.flatnonzero(np.diff(stick.astype(int)))
    events = [(float(t[i + 1]), "stick" if stick[i + 1] else "slip") for i in change]
    return Trajectory(t=t, x=x, v=v, v_rel=v_rel, friction_force=F, stick=stick, dof_names=system.dof_names,
                      events=events, solver=f"regularized/{method}", wall_time_s=wall, n_rhs=n_rhs,
                      stick_tolerance=stick_tolerance, check=check)
