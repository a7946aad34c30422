"""Gaussian-process Bayesian optimization (scikit-learn GP, expected improvement) on ln(1 + cost).

Optuna's own ``GPSampler`` needs torch (``optuna-gp``); this method needs only scikit-learn. It works
on the stored history: every step refits the GP on all evaluations in the study (internal
coordinates scaled to the unit box, target ``ln(1 + chi2)`` so a few huge costs do not flatten the
surrogate), so a resumed run continues from the same information without replaying anything.
Start-up: ``n_startup_trials`` seeded Latin-hypercube points (fewer when the study already has them).
The next point maximizes EI over ``n_candidates`` seeded random points plus perturbations of the best.
Failed evaluations enter the fit with the worst cost seen (so the search moves away from them).
"""
from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import norm, qmc

from calib.optimize.protocol import BudgetExhausted


def _fit(X, y, seed, kernel=None):
    """GP on (n, d) unit-box points; ``kernel`` (the previous fit's) warm-starts the hyperparameters."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern

    d = X.shape[1]
    if kernel is None:
        kernel = ConstantKernel(1.0, (1e-3, 1e3)) * Matern(length_scale=np.full(d, 0.3),
                                                          length_scale_bounds=(1e-3, 10.0), nu=2.5)
    gp = GaussianProcessRegressor(kernel, alpha=1e-6, normalize_y=True, n_restarts_optimizer=0, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(X, y)
    return gp


def expected_improvement(mu, sd, best):
    """EI (for minimization) of predictions ``mu``, ``sd`` (n,) against ``best``."""
    sd = np.maximum(sd, 1e-12)
    z = (best - mu) / sd
    return (best - mu) * norm.cdf(z) + sd * norm.pdf(z)


def run(problem, recorder, settings, seed):
    lo, hi = problem.space.bounds()
    span = hi - lo
    rng = np.random.default_rng([seed, recorder.n_done])   # one driver (the lease); its stream named by (seed, count)
    n_startup = max(0, int(settings.get("n_startup_trials", 2 * len(lo) + 2)) - recorder.n_done)
    n_candidates = int(settings.get("n_candidates", 2000))
    kernel = None
    try:
        if n_startup:
            for u in qmc.LatinHypercube(d=len(lo), seed=rng).random(n_startup):
                recorder.evaluate(lo + u * span)
        while recorder.remaining > 0:
            evals = list(recorder.cache.values())
            X = np.array([(np.asarray(e.x) - lo) / span for e in evals])
            costs = np.array([e.cost if e.ok else np.nan for e in evals])
            worst = np.nanmax(costs) if np.any(np.isfinite(costs)) else 1.0
            y = np.log1p(np.where(np.isfinite(costs), costs, worst))
            gp = _fit(X, y, int(rng.integers(2 ** 31)), kernel)
            kernel = gp.kernel_
            best_i = int(np.argmin(y))
            cand = np.vstack([rng.random((n_candidates, len(lo))),
                              np.clip(X[best_i] + 0.02 * rng.standard_normal((n_candidates // 4, len(lo))), 0, 1)])
            mu, sd = gp.predict(cand, return_std=True)
            ei = expected_improvement(mu, sd, y[best_i])
            nxt = cand[int(np.argmax(ei))]
            before = recorder.n_done
            recorder.evaluate(lo + nxt * span)
            if recorder.n_done == before:  # the proposal was already in the cache: explore instead
                recorder.evaluate(lo + rng.random(len(lo)) * span)
    except BudgetExhausted:
        pass
    return "budget_exhausted", f"GP expected improvement (scikit-learn), {recorder.n_new} evaluations this run"
