"""scipy ``least_squares`` (trf) on the normalized residual vector, with bounds and multi-start."""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import qmc

from calib.objective import residual_vector
from calib.optimize._recorder import BudgetExhausted


def starts(problem, n_starts: int, seed: int) -> np.ndarray:
    """(n_starts, n_free) internal start points: nominal, then a seeded Latin hypercube in the bounds."""
    lo, hi = problem.space.bounds()
    x0 = problem.space.as_vector(problem.space.nominal())
    if n_starts <= 1:
        return x0[None, :]
    lhs = qmc.LatinHypercube(d=len(lo), seed=np.random.default_rng(seed)).random(n_starts - 1)
    return np.vstack([x0, qmc.scale(lhs, lo, hi)])


def run(problem, recorder, settings, seed):
    lo, hi = problem.space.bounds()
    opts = {k: settings[k] for k in ("ftol", "xtol", "gtol", "diff_step") if k in settings}
    messages, status = [], "converged"
    for i, x0 in enumerate(starts(problem, int(settings.get("multi_start", 1)), seed)):
        x0 = np.clip(x0, lo + 1e-12 * (hi - lo), hi - 1e-12 * (hi - lo))
        try:
            sol = least_squares(lambda x: residual_vector(recorder.evaluate(x), problem), x0, bounds=(lo, hi),
                                method="trf", x_scale="jac", max_nfev=max(1, recorder.remaining), **opts)
        except BudgetExhausted:
            messages.append(f"start {i}: budget exhausted")
            status = "budget_exhausted"
            break
        messages.append(f"start {i}: {sol.message} (cost {2 * sol.cost:.4g})")
        if sol.status <= 0:
            status = "not_converged" if status == "converged" else status
    return status, "; ".join(messages)
