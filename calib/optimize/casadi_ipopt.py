"""IPOPT (through casadi) on the residuals a model can express symbolically: exact derivatives.

The model's ``symbolic_features(values)`` gives casadi expressions of its features in the parameter
symbols (the 3-DOF: closed-form stick and slip natural frequencies and modal damping ratios).
The decision variables are the internal coordinates (``ln p`` on a log scale), so bounds and scale
match the other methods. Every IPOPT iterate is evaluated with the model's numeric ``evaluate`` and
stored as a trial, so the stored history is the same kind of record as for the other methods.
"""
from __future__ import annotations

import math

import casadi
import numpy as np

from calib.optimize.protocol import BudgetExhausted


def symbolic_names(problem) -> set:
    probe = {p.path: casadi.SX.sym(p.path.replace(".", "_")) for p in problem.space.parameters}
    return set(problem.model.symbolic_features(problem.space.expand(probe)))


def _residual_expr(problem, x):
    space = problem.space
    free = {p.path: (casadi.exp(x[i]) if p.scale == "log" else x[i]) for i, p in enumerate(space.parameters)}
    feats = problem.model.symbolic_features(space.expand(free))
    t = problem.targets
    res = [math.sqrt(w) * (feats[f] - y) / s for f, y, s, w in zip(t.features, t.values, t.sigmas, t.weights) if w > 0]
    if problem.prior.weight > 0:
        lam = math.sqrt(problem.prior.weight)
        for i, p in enumerate(space.parameters):
            width = (math.log1p(problem.prior.relative_sigma) if p.scale == "log"
                     else problem.prior.relative_sigma * (abs(p.nominal) or (p.upper - p.lower)))
            res.append(lam * (x[i] - p.to_internal(p.nominal)) / width)
    return casadi.vertcat(*res)


class _Iterates(casadi.Callback):
    """IPOPT iteration callback collecting the iterates x (n_free,)."""

    def __init__(self, nx: int):
        casadi.Callback.__init__(self)
        self.nx, self.xs = nx, []
        self.construct("iterates", {})

    def get_n_in(self):
        return casadi.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return casadi.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = casadi.nlpsol_out(i)
        if name == "f":
            return casadi.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return casadi.Sparsity.dense(self.nx)
        return casadi.Sparsity(0, 0)

    def eval(self, arg):
        self.xs.append(np.array(arg[0]).ravel().copy())
        return [0]


def run(problem, recorder, settings, seed):
    n = len(problem.space)
    x = casadi.SX.sym("x", n)
    r = _residual_expr(problem, x)
    lo, hi = problem.space.bounds()
    iterates = _Iterates(n)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.tol": float(settings.get("tol", 1e-10)),
            "ipopt.max_iter": int(min(settings.get("max_iter", 200), max(1, recorder.remaining - 1))),
            "iteration_callback": iterates}
    solver = casadi.nlpsol("calibration", "ipopt", {"x": x, "f": casadi.dot(r, r)}, opts)
    x0 = problem.space.as_vector(problem.space.nominal())
    sol = solver(x0=x0, lbx=lo, ubx=hi)
    stats = solver.stats()
    status = "converged" if stats.get("success") else "not_converged"
    points = iterates.xs + [np.array(sol["x"]).ravel()]
    try:
        for xi in points:
            recorder.evaluate(np.clip(xi, lo, hi))
    except BudgetExhausted:
        status = "budget_exhausted"
    return status, f"IPOPT: {stats.get('return_status')} after {stats.get('iter_count')} iterations (exact derivatives)"
