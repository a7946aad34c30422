"""CVODES (SUNDIALS, through casadi) for a :class:`~model.reference.system.LinearFrictionSystem` with a
smooth friction law: variable-order BDF, Newton with the Jacobian by casadi's automatic differentiation
of the same expression (exact, like the analytic one of the scipy path), outputs on the requested grid.

It needs the law (``law.mu``) and the drive (``system.force``, ``system.surface_velocity``) to accept a
casadi symbol; :func:`casadi_ode` says why not when they do not, so the caller can fall back to scipy.
A drive can also accept the symbol and still be wrong (``float()`` of a casadi symbol is nan, without
an error), so :func:`disagreement` compares the expression with the numpy right-hand side.
"""
from __future__ import annotations

import time

import numpy as np

from model.reference.system import LinearFrictionSystem, SolverRun


def casadi_ode(system: LinearFrictionSystem, law):
    """``({"x", "t", "ode"} casadi SX dict, "")`` for ``y = [x, v]``, or ``(None, reason)`` when the law
    or the drive cannot be written as a casadi expression."""
    import casadi as ca

    n = system.n_dof
    y, t = ca.SX.sym("y", 2 * n), ca.SX.sym("t")
    x, v = y[:n], y[n:]
    try:
        force = _column(system.force(t), n, ca)
        v_rel = ca.dot(ca.DM(system.w), v) + system.surface_velocity(t)
        friction = law.mu(v_rel) * system.normal_force
        if not isinstance(friction, ca.SX):
            raise TypeError(f"mu returned {type(friction).__name__}")
    except (TypeError, ValueError, RuntimeError, NotImplementedError) as exc:
        return None, f"the friction law or the drive is not a casadi expression ({exc})"
    Minv = np.linalg.inv(system.M)
    D = ca.DM
    a = ca.mtimes(D(Minv), force - ca.mtimes(D(system.K), x) - ca.mtimes(D(system.C), v) - D(system.w) * friction)
    return {"x": y, "t": t, "ode": ca.vertcat(v, a)}, ""


def disagreement(ode: dict, rhs, points) -> str:
    """"" when the casadi ``ode`` equals the numpy ``rhs(t, y)`` at every ``(t, y)`` in ``points`` (to 1e-9
    relative), else where and by how much they differ."""
    import casadi as ca

    f = ca.Function("ode", [ode["t"], ode["x"]], [ode["ode"]])
    for t, y in points:
        got, want = np.array(f(t, y)).ravel(), rhs(t, y)
        if not np.allclose(got, want, rtol=1e-9, atol=1e-9 * max(1.0, float(np.abs(want).max()))):
            return f"at t = {t:g} s the casadi right-hand side is {got.tolist()}, the numpy one {want.tolist()}"
    return ""


def _column(value, n, ca):
    """A drive force (numpy or casadi, (n,) N) as an (n, 1) casadi column."""
    if isinstance(value, (ca.SX, ca.MX, ca.DM)):
        column = ca.SX(value)
    else:
        column = ca.SX(ca.DM(np.asarray(value, dtype=float).reshape(-1)))
    if column.shape != (n, 1):
        raise ValueError(f"force returned shape {column.shape}, not ({n}, 1)")
    return column


def integrate(ode: dict, y0: np.ndarray, t_eval: np.ndarray, rtol: float, atol: float,
              max_step: float = np.inf) -> tuple[np.ndarray | None, SolverRun]:
    """Integrate ``ode`` from t = 0 with CVODES; return ``(Y (n_steps, 2 n_dof) [m, m/s] on t_eval or None,
    the run)``. A failure is the run's ``failure`` (the integrator's status and the time reached)."""
    import casadi as ca

    start = time.perf_counter()
    opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 10 ** 8}
    if np.isfinite(max_step):
        opts["max_step_size"] = float(max_step)
    at_start = t_eval <= 0.0
    grid = t_eval[~at_start]
    F = ca.integrator("reference", "cvodes", ode, 0.0, grid.tolist(), opts)
    failure, Y = "", None
    try:
        out = np.array(F(x0=y0)["xf"]).T if grid.size else np.empty((0, y0.size))
        Y = np.vstack([np.tile(y0, (int(at_start.sum()), 1)), out])
    except RuntimeError as exc:
        status = str(exc).splitlines()[-1].split('"')[1] if '"' in str(exc) else str(exc).splitlines()[-1]
        failure = f"{status} at t = {F.stats().get('tcur', float('nan')):.6g} s"
    stats = F.stats()
    run = SolverRun("cvodes", rtol, atol, int(stats.get("nfevals", 0)), time.perf_counter() - start, failure)
    return Y, run
