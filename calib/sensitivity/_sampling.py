"""Shared helpers of the SALib-based global methods."""
from __future__ import annotations

import multiprocessing

import numpy as np

from calib.objective import evaluate_point

_PROBLEM = None     # the problem a forked worker evaluates (inherited, never pickled)


def salib_problem(problem) -> dict:
    lo, hi = problem.space.bounds()
    return {"num_vars": len(lo), "names": list(problem.space.paths), "bounds": np.column_stack((lo, hi)).tolist()}


def _row(x):
    ev = evaluate_point(_PROBLEM, x)
    return [ev.features[f] for f in _PROBLEM.targets.features] if ev.ok else None


def _init(problem):
    global _PROBLEM
    _PROBLEM = problem


def feature_rows(problem, X, workers: int = 1) -> list:
    """The target features at each internal point of X, a list (None for a failed evaluation).

    ``workers`` > 1 evaluates the rows in that many forked processes (the problem is inherited, not
    pickled; the evaluations are independent and deterministic, so the rows are the same)."""
    if workers > 1 and len(X) > 1:
        with multiprocessing.get_context("fork").Pool(workers, initializer=_init, initargs=(problem,)) as pool:
            return pool.map(_row, list(X), chunksize=max(1, len(X) // (8 * workers)))
    _init(problem)
    return [_row(x) for x in X]


def feature_matrix(problem, X, workers: int = 1) -> tuple[np.ndarray, int]:
    """(n_samples, n_targets) features at internal points X; failed rows filled with the column median
    (``workers``: see :func:`feature_rows`)."""
    rows = feature_rows(problem, X, workers)
    Y = np.array([r if r is not None else [np.nan] * len(problem.targets.features) for r in rows], dtype=float)
    Y = Y.reshape(len(X), len(problem.targets.features))
    failed = int(np.sum(np.isnan(Y[:, 0])))
    med = np.nanmedian(Y, axis=0)
    Y = np.where(np.isnan(Y), med, Y)
    return Y, failed
