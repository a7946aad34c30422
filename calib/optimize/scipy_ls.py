"""scipy ``least_squares`` (trf) on the normalized residual vector, with bounds and multi-start.

Jacobian: a model with the optional hook ``feature_jacobian`` (e.g. the rig with limit-cycle
features: f_ss exact by the implicit function theorem, the modes by central differences inside the
model) gives it through :func:`calib.problem.objective.residual_jacobian`; one stored evaluation per accepted
step then. Otherwise scipy's forward differences (``diff_step``), every one a stored evaluation.
The result's ``jacobian`` record says which it was and, per target, how its rows were obtained.

Trust-region subproblems: ``tr_solver="lsmr"`` (with scipy's default ``regularize``), not the dense
"exact" solver. A parameter the targets do not see has a zero column (exactly, see ZERO_COLUMN), so
the bounded problem's augmented Jacobian is rank-deficient, and then scipy's exact solver never takes
the Gauss-Newton step: it returns a Levenberg-Marquardt step stretched to the trust radius, whose
damping leaves out the weakly identified direction. Measured: a noise-free rig recovery (two
stiffnesses seen, a damping not; tests/calib/test_rig_study.py) crept at ~1e-6 cost per step and
stopped on xtol at |r| 0.02 sigma, where exactly depending on the BLAS kernel's round-off; on the
same problem linearized, the exact solver was still at |r| 0.04 after 300 evaluations. The 2-D
subspace solver (gradient and the lsmr Gauss-Newton direction) reaches 7e-6 sigma in 12.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import qmc

from calib.problem.objective import residual_jacobian, residual_vector
from calib.optimize.protocol import BudgetExhausted, StopRequested

ZERO_COLUMN = 1e-8    # relative to the largest column norm (see _ModelJacobian.__call__)


def starts(problem, n_starts: int, seed: int) -> np.ndarray:
    """(n_starts, n_free) internal start points: nominal, then a seeded Latin hypercube in the bounds."""
    lo, hi = problem.space.bounds()
    x0 = problem.space.as_vector(problem.space.nominal())
    if n_starts <= 1:
        return x0[None, :]
    lhs = qmc.LatinHypercube(d=len(lo), seed=np.random.default_rng(seed)).random(n_starts - 1)
    return np.vstack([x0, qmc.scale(lhs, lo, hi)])


class _ModelJacobian:
    """``jac`` for least_squares from the model's hook; counts how each target's rows were made."""

    def __init__(self, problem, recorder, fd_step: float):
        self.problem, self.recorder, self.fd_step = problem, recorder, fd_step
        self.n = 0
        self.methods = {}        # feature -> {method: number of Jacobians}
        self.n_exact = {}        # feature -> number of Jacobians whose rows were exact

    def __call__(self, x):
        if self.recorder.stop_requested:
            raise StopRequested()
        rj = residual_jacobian(self.problem, x, self.recorder.evaluate(x), self.fd_step)   # the evaluation: cached
        self.n += 1
        for f, how in rj.methods.items():
            counts = self.methods.setdefault(f, {})
            counts[how] = counts.get(how, 0) + 1
        for f in rj.exact:
            self.n_exact[f] = self.n_exact.get(f, 0) + 1
        J = rj.matrix.copy()
        # a column below the features' own precision is a zero: scipy's x_scale="jac" scales each variable
        # by 1 / its column norm (1 for an exact 0), and an exact derivative of 1e-9 of a parameter the
        # targets do not see (e.g. a damping acting on a frequency) made its steps 1e9 x too large for the
        # trust region (measured: stalls at |r| 0.012 on a noise-free recovery). Mode frequencies carry
        # ~1e-7 relative round-off (eigen-solve), so 1e-8 of the largest column is below anything real.
        norms = np.linalg.norm(J, axis=0)
        J[:, norms < ZERO_COLUMN * norms.max(initial=0.0)] = 0.0
        return J

    def record(self) -> dict:
        """{source, n_jacobians, exact_targets (exact in every Jacobian), partly_exact_targets,
        difference_targets (never exact), methods {feature: {method: count}}}."""
        t = self.problem.targets
        n_exact = [self.n_exact.get(f, 0) for f in t.features]
        return {"source": "model hook feature_jacobian (calib.problem.objective.residual_jacobian)", "n_jacobians": self.n,
                "exact_targets": [n for n, k in zip(t.names, n_exact) if self.n and k == self.n],
                "partly_exact_targets": [f"{n} ({k} of {self.n})" for n, k in zip(t.names, n_exact) if 0 < k < self.n],
                "difference_targets": [n for n, k in zip(t.names, n_exact) if k == 0],
                "methods": self.methods}

    def summary(self) -> str:
        r = self.record()
        parts = [f"exact rows for {r['exact_targets']}" if r["exact_targets"] else "",
                 f"partly exact {r['partly_exact_targets']}" if r["partly_exact_targets"] else "",
                 f"not exact for {r['difference_targets']}" if r["difference_targets"] else ""]
        return f"Jacobian from the model ({r['n_jacobians']} computed): " + ", ".join(p for p in parts if p)


def run(problem, recorder, settings, seed):
    lo, hi = problem.space.bounds()
    opts = {k: settings[k] for k in ("ftol", "xtol", "gtol", "diff_step") if k in settings}
    model_jac = None
    if hasattr(problem.model, "feature_jacobian"):   # columns the hook leaves out: differences with diff_step
        model_jac = _ModelJacobian(problem, recorder, float(settings.get("diff_step", 1e-6)))
    if model_jac is not None:
        opts.pop("diff_step", None)
        opts["jac"] = model_jac
    messages, status = [], "converged"
    for i, x0 in enumerate(starts(problem, int(settings.get("multi_start", 1)), seed)):
        x0 = np.clip(x0, lo + 1e-12 * (hi - lo), hi - 1e-12 * (hi - lo))
        try:
            sol = least_squares(lambda x: residual_vector(recorder.evaluate(x), problem), x0, bounds=(lo, hi),
                                method="trf", x_scale="jac", tr_solver="lsmr", max_nfev=max(1, recorder.remaining), **opts)
        except BudgetExhausted:
            messages.append(f"start {i}: budget exhausted")
            status = "budget_exhausted"
            break
        messages.append(f"start {i}: {sol.message} (cost {2 * sol.cost:.4g})")
        if sol.status == 0:   # scipy's max_nfev, which is the study's remaining budget: the budget ran out
            status = "budget_exhausted"
            break
        if sol.status < 0:
            status = "not_converged" if status == "converged" else status
    if model_jac is None:
        jacobian = {"source": f"scipy forward differences (diff_step {settings.get('diff_step', 'default')}), "
                              "each a stored evaluation", "exact_targets": [], "partly_exact_targets": [],
                    "difference_targets": list(problem.targets.names)}
        return status, "; ".join(messages), {"jacobian": jacobian}
    return status, "; ".join(messages) + "; " + model_jac.summary(), {"jacobian": model_jac.record()}
