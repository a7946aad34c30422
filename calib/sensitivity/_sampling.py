"""Shared helpers of the SALib-based global methods."""
from __future__ import annotations

import numpy as np

from calib.objective import evaluate_point


def salib_problem(problem) -> dict:
    lo, hi = problem.space.bounds()
    return {"num_vars": len(lo), "names": list(problem.space.paths), "bounds": np.column_stack((lo, hi)).tolist()}


def feature_matrix(problem, X) -> tuple[np.ndarray, int]:
    """(n_samples, n_targets) features at internal points X; failed rows filled with the column median."""
    Y = np.full((len(X), len(problem.targets.features)), np.nan)
    for i, x in enumerate(X):
        ev = evaluate_point(problem, x)
        if ev.ok:
            Y[i] = [ev.features[f] for f in problem.targets.features]
    failed = int(np.sum(np.isnan(Y[:, 0])))
    med = np.nanmedian(Y, axis=0)
    Y = np.where(np.isnan(Y), med, Y)
    return Y, failed
