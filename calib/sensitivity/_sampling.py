"""Shared helpers of the SALib-based global methods: the samples evaluated on a :class:`calib.common.executor.Engine`."""
from __future__ import annotations

from collections import Counter

import numpy as np

from calib.problem.objective import Problem, evaluate_point
from core.errors import InputError


def salib_problem(problem) -> dict:
    lo, hi = problem.space.bounds()
    return {"num_vars": len(lo), "names": list(problem.space.paths), "bounds": np.column_stack((lo, hi)).tolist()}


def _row(source, x):
    """(features, None) at internal point x, or (None, reason) if it failed; ``source`` is the problem
    (a local engine) or the :class:`calib.study.spec.StudyTexts` it is rebuilt from once per worker (dask)."""
    if isinstance(source, Problem):
        problem = source
    else:
        from calib.study.spec import problem_from_texts

        problem = problem_from_texts(source)
    ev = evaluate_point(problem, x)
    return ([ev.features[f] for f in problem.targets.features], None) if ev.ok else (None, ev.failure)


def feature_matrix(problem, X, progress=None, what: str = "samples", workers: int = 1, scheduler: str | None = None,
                   source=None) -> tuple[np.ndarray, list]:
    """(n_samples, n_targets) features at internal points X, NaN rows where the evaluation failed, and
    the failures [(row, reason)]. Nothing is filled in here: each method says what it does with them.

    ``workers`` > 1 evaluates the rows in that many forked processes (the problem is inherited, not
    pickled); ``scheduler`` (or ``$CALIB_SCHEDULER``) on the workers of a dask scheduler instead, which
    rebuild the problem from ``source`` (:func:`calib.study.spec.study_texts` of its study). The
    evaluations are independent and deterministic, so the rows are the same on every engine;
    ``progress`` (:class:`calib.common.progress.Progress`) is told of every row."""
    from calib.common.executor import Engine, scheduler_address

    if progress is not None:
        progress.stage(what, len(X))
    remote = scheduler_address(scheduler) is not None
    if remote and source is None:
        raise InputError("--scheduler", "needs the study's texts to rebuild its problem on the dask workers", scheduler,
                         "pass source=calib.study.spec.study_texts(spec)")
    local = 1 if len(X) <= 1 else workers
    X = list(X)
    with Engine(local, scheduler, shared=source if remote else problem, start="fork") as engine:
        n = 8 * (engine.workers if engine.kind == "processes" else 8)
        rows = engine.map(_row, X, chunksize=max(1, len(X) // n),
                          on_result=None if progress is None else (lambda i, r: progress.step()))
    Y = np.full((len(X), len(problem.targets.features)), np.nan)
    failures = []
    for i, (features, reason) in enumerate(rows):
        if features is None:
            failures.append((i, reason))
        else:
            Y[i] = features
    return Y, failures


def failure_summary(failures: list, limit: int = 5) -> list[dict]:
    """The reasons of failed samples, most frequent first: [{reason, count, first_row}]."""
    counts = Counter(reason for _, reason in failures)
    first = {}
    for row, reason in failures:
        first.setdefault(reason, row)
    return [{"reason": r, "count": c, "first_row": first[r]} for r, c in counts.most_common(limit)]
