"""Morris elementary effects (SALib) of every target feature over the study's bounds.

Sampled in the internal coordinates (ln p on a log scale), so an elementary effect is per e-fold of a
log parameter. ``mu_star`` (n_targets, n_p) in feature units; ``sigma`` the spread (interaction or
non-linearity). Failed evaluations are filled with the column median and counted.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from SALib.analyze import morris as morris_analyze
from SALib.sample import morris as morris_sample

from calib.sensitivity._sampling import feature_matrix, salib_problem


@dataclass(frozen=True)
class MorrisResult:
    paths: tuple
    targets: tuple
    mu_star: np.ndarray
    sigma: np.ndarray
    n_evaluations: int
    n_failed: int

    def to_dict(self) -> dict:
        return {"method": "morris", "parameters": list(self.paths), "targets": list(self.targets),
                "mu_star": self.mu_star.tolist(), "sigma": self.sigma.tolist(),
                "n_evaluations": self.n_evaluations, "n_failed": self.n_failed}


def analyze(problem, n_trajectories: int = 20, num_levels: int = 4, seed: int = 0, workers: int = 1) -> MorrisResult:
    sp = salib_problem(problem)
    X = morris_sample.sample(sp, n_trajectories, num_levels=num_levels, seed=seed)
    Y, failed = feature_matrix(problem, X, workers)
    mu, sd = [], []
    for i in range(Y.shape[1]):
        res = morris_analyze.analyze(sp, X, Y[:, i], num_levels=num_levels, seed=seed)
        mu.append(res["mu_star"])
        sd.append(res["sigma"])
    return MorrisResult(problem.space.paths, problem.targets.names, np.array(mu), np.array(sd), len(X), failed)
