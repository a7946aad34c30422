"""Shared helpers of the SALib-based global methods."""
from __future__ import annotations

import multiprocessing
from collections import Counter

import numpy as np

from calib.objective import evaluate_point

_PROBLEM = None     # the problem a forked worker evaluates (inherited, never pickled)


def salib_problem(problem) -> dict:
    lo, hi = problem.space.bounds()
    return {"num_vars": len(lo), "names": list(problem.space.paths), "bounds": np.column_stack((lo, hi)).tolist()}


def _row(x):
    """(features, None) at internal point x of the worker's problem, or (None, reason) if it failed."""
    ev = evaluate_point(_PROBLEM, x)
    return ([ev.features[f] for f in _PROBLEM.targets.features], None) if ev.ok else (None, ev.failure)


def _init(problem):
    global _PROBLEM
    _PROBLEM = problem


def feature_matrix(problem, X, progress=None, what: str = "samples", workers: int = 1) -> tuple[np.ndarray, list]:
    """(n_samples, n_targets) features at internal points X, NaN rows where the evaluation failed, and
    the failures [(row, reason)]. Nothing is filled in here: each method says what it does with them.

    ``workers`` > 1 evaluates the rows in that many forked processes (the problem is inherited, not
    pickled; the evaluations are independent and deterministic, so the rows are the same);
    ``progress`` (:class:`calib.progress.Progress`) is told of every row."""
    if progress is not None:
        progress.stage(what, len(X))
    if workers > 1 and len(X) > 1:
        pool = multiprocessing.get_context("fork").Pool(workers, initializer=_init, initargs=(problem,))
        rows = pool.imap(_row, list(X), chunksize=max(1, len(X) // (8 * workers)))
    else:
        pool = None
        _init(problem)
        rows = (_row(x) for x in X)
    Y = np.full((len(X), len(problem.targets.features)), np.nan)
    failures = []
    try:
        for i, (features, reason) in enumerate(rows):
            if features is None:
                failures.append((i, reason))
            else:
                Y[i] = features
            if progress is not None:
                progress.step()
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    return Y, failures


def failure_summary(failures: list, limit: int = 5) -> list[dict]:
    """The reasons of failed samples, most frequent first: [{reason, count, first_row}]."""
    counts = Counter(reason for _, reason in failures)
    first = {}
    for row, reason in failures:
        first.setdefault(reason, row)
    return [{"reason": r, "count": c, "first_row": first[r]} for r, c in counts.most_common(limit)]
