"""Regularized friction: the whole run is one stiff ODE, integrated implicitly with an exact Jacobian."""
from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.integrate import solve_ivp

from core.errors import EvaluationFailure, InputError
from model.reference.system import LinearFrictionSystem, Trajectory

METHODS = ("auto", "LSODA", "Radau", "BDF")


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


def simulate_regularized(system: LinearFrictionSystem, law, t_end: float, t_eval=None, rtol: float = 1e-7,
                         atol: float = 1e-10, method: str = "auto", stick_tolerance: float = 1e-3,
                         max_step: float = np.inf) -> Trajectory:
    """Integrate ``system`` with the smooth friction ``law`` from 0 to ``t_end`` s.

    Parameters
    ----------
    law : object with ``mu(v)`` and ``dmu_dv(v)`` (e.g. :class:`~model.friction.ExponentialLaw`)
    t_eval : (n_steps,) s output times; default 100 per ms of the run capped at 100 001 points
    method : "auto" (LSODA, and Radau if LSODA gives up), "LSODA", "Radau" or "BDF". Measured on the
        Appendix B run (bench/bench_reference.py): LSODA 0.33 s, BDF 1.2 s, Radau 2.8 s (Octave's
        ode15s 2.46 s); LSODA fails for very narrow regularizations (beta*eps >= 1e5 on the SDOF)
        where Radau still converges.
    stick_tolerance : m/s, ``|v_rel|`` below which the trajectory's ``stick`` flag is set

    Raises
    ------
    EvaluationFailure
        when the integrator gives up (its message is the reason).
    """
    if method not in METHODS:
        raise InputError("integrator", f"must be one of {METHODS}", method, "choose a stiff method")
    if not t_end > 0:
        raise InputError("duration", "must be > 0 s", t_end, "give a positive end time")
    if t_eval is None:
        t_eval = np.linspace(0.0, t_end, int(min(100_001, max(1001, t_end * 1e5))))
    rhs, jac, calls = _state_space(system, law)
    y0 = np.concatenate((system.x0, system.v0))
    start = time.perf_counter()
    for name in (("LSODA", "Radau") if method == "auto" else (method,)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # LSODA's own chatter; failure is checked below
            sol = solve_ivp(rhs, (0.0, t_end), y0, method=name, t_eval=t_eval, rtol=rtol, atol=atol, jac=jac,
                            max_step=max_step)
        if sol.status == 0:
            break
    method = name
    wall = time.perf_counter() - start
    if sol.status != 0:
        raise EvaluationFailure(f"{method} integrator failed at t = {sol.t[-1]:.6g} s: {sol.message}")
    n = system.n_dof
    x, v = sol.y[:n].T, sol.y[n:].T
    v_rel = system.relative_velocity(sol.t, v)
    F = np.asarray(law.mu(v_rel), dtype=float) * system.normal_force
    stick = np.abs(v_rel) < stick_tolerance
    change = np.flatnonzero(np.diff(stick.astype(int)))
    events = [(float(sol.t[i + 1]), "stick" if stick[i + 1] else "slip") for i in change]
    return Trajectory(t=sol.t, x=x, v=v, v_rel=v_rel, friction_force=F, stick=stick, dof_names=system.dof_names,
                      events=events, solver=f"regularized/{method}", wall_time_s=wall, n_rhs=calls[0],
                      stick_tolerance=stick_tolerance)
