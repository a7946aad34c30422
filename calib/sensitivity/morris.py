"""Morris elementary effects (SALib) of every target feature over the study's bounds.

Sampled in the internal coordinates (ln p on a log scale), so an elementary effect is per e-fold of a
log parameter. ``mu_star`` (n_targets, n_p) in feature units; ``sigma`` the spread (interaction or
non-linearity). A trajectory with a failed evaluation is left out whole (its elementary effects would
need the missing point; the others are independent of it): nothing is imputed. The failures are
reported with their reasons.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from SALib.analyze import morris as morris_analyze
from SALib.sample import morris as morris_sample

from calib.sensitivity._sampling import failure_summary, feature_matrix, salib_problem
from core.errors import EvaluationFailure


@dataclass(frozen=True)
class MorrisResult:
    paths: tuple
    targets: tuple
    mu_star: np.ndarray
    sigma: np.ndarray
    n_evaluations: int
    n_failed: int
    failures: tuple = ()
    n_trajectories: int = 0
    n_trajectories_used: int = 0
    missing: str = ""

    def to_dict(self) -> dict:
        return {"method": "morris", "parameters": list(self.paths), "targets": list(self.targets),
                "mu_star": self.mu_star.tolist(), "sigma": self.sigma.tolist(),
                "n_evaluations": self.n_evaluations, "n_failed": self.n_failed,
                "failures": list(self.failures), "n_trajectories": self.n_trajectories,
                "n_trajectories_used": self.n_trajectories_used, "missing_evaluations": self.missing}


def analyze(problem, n_trajectories: int = 20, num_levels: int = 4, seed: int = 0, progress=None,
            workers: int = 1, scheduler: str | None = None, source=None) -> MorrisResult:
    """Morris elementary effects (module docstring); the samples on ``workers`` local processes or a dask
    ``scheduler`` (``source``: the study's texts, :func:`calib.sensitivity._sampling.feature_matrix`)."""
    sp = salib_problem(problem)
    X = morris_sample.sample(sp, n_trajectories, num_levels=num_levels, seed=seed)
    Y, failures = feature_matrix(problem, X, progress, f"Morris, {n_trajectories} trajectories", workers,
                                 scheduler, source)
    size = sp["num_vars"] + 1
    rows = np.isnan(Y).any(axis=1).reshape(-1, size)
    keep = np.repeat(~rows.any(axis=1), size)
    used = int(keep.sum() // size)
    if used < 2:
        raise EvaluationFailure(f"Morris: {used} of {n_trajectories} trajectories evaluated without failure (2 needed); "
                                f"failures: {failure_summary(failures)}")
    mu, sd = [], []
    for i in range(Y.shape[1]):
        res = morris_analyze.analyze(sp, X[keep], Y[keep, i], num_levels=num_levels, seed=seed)
        mu.append(res["mu_star"])
        sd.append(res["sigma"])
    missing = (f"{n_trajectories - used} trajectories with a failed evaluation left out, not imputed"
               if used < n_trajectories else "")
    return MorrisResult(problem.space.paths, problem.targets.names, np.array(mu), np.array(sd), len(X), len(failures),
                        tuple(failure_summary(failures)), n_trajectories, used, missing)
