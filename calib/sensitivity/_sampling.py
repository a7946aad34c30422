"""Shared helpers of the SALib-based global methods."""
from __future__ import annotations

from collections import Counter

import numpy as np

from calib.objective import evaluate_point


def salib_problem(problem) -> dict:
    lo, hi = problem.space.bounds()
    return {"num_vars": len(lo), "names": list(problem.space.paths), "bounds": np.column_stack((lo, hi)).tolist()}


def feature_matrix(problem, X, progress=None, what: str = "samples") -> tuple[np.ndarray, list]:
    """(n_samples, n_targets) features at internal points X, NaN rows where the evaluation failed, and
    the failures [(row, reason)]. Nothing is filled in here: each method says what it does with them."""
    Y = np.full((len(X), len(problem.targets.features)), np.nan)
    failures = []
    if progress is not None:
        progress.stage(what, len(X))
    for i, x in enumerate(X):
        ev = evaluate_point(problem, x)
        if ev.ok:
            Y[i] = [ev.features[f] for f in problem.targets.features]
        else:
            failures.append((i, ev.failure))
        if progress is not None:
            progress.step()
    return Y, failures


def failure_summary(failures: list, limit: int = 5) -> list[dict]:
    """The reasons of failed samples, most frequent first: [{reason, count, first_row}]."""
    counts = Counter(reason for _, reason in failures)
    first = {}
    for row, reason in failures:
        first.setdefault(reason, row)
    return [{"reason": r, "count": c, "first_row": first[r]} for r, c in counts.most_common(limit)]
