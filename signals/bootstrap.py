"""Bootstrap over the cycles of a record: standard errors and covariance of cycle statistics.

Consecutive stick-slip cycles are not independent (a long stick leaves a different state for the
next one), so :func:`block_bootstrap` resamples *blocks* of consecutive cycles of length
``ceil(n^(1/3))`` (the rate-optimal order for variance estimation, Hall, Horowitz & Jing 1995) and
recomputes the statistic on each resample. The blocks wrap around the end of the record (circular
block bootstrap, Politis & Romano 1992): the moving-block version under-weights the first and last
cycles and underestimates the standard error of a mean (measured: -8 % at n = 300, block 7).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from core.errors import InputError


@dataclass(frozen=True)
class BootstrapResult:
    """estimate (k,) of the full sample; sigma (k,) standard errors; covariance (k, k); n_boot; block."""

    estimate: np.ndarray
    sigma: np.ndarray
    covariance: np.ndarray
    n_boot: int
    block: int


def _resamples(n: int, n_boot: int, block: int, rng: np.random.Generator):
    """The ``n_boot`` circular block resamples of ``n`` cycles, index arrays (n,) drawn one by one."""
    n_blocks = int(np.ceil(n / block))
    offsets = np.arange(block)[None, :]
    for _ in range(n_boot):
        starts = rng.integers(0, n, size=n_blocks)
        yield ((starts[:, None] + offsets) % n).ravel()[:n]


def _block(n: int, block: int | None) -> int:
    if n < 2:
        raise InputError("bootstrap", "needs at least 2 cycles", n, "analyse a longer record")
    return min(int(block or max(1, int(np.ceil(n ** (1.0 / 3.0))))), n)


def _result(estimate: np.ndarray, reps: np.ndarray, block: int) -> BootstrapResult:
    reps = reps[np.all(np.isfinite(reps), axis=1)] if reps.size else reps.reshape(0, estimate.size)
    if reps.shape[0] < 2:
        nan = np.full(estimate.size, np.nan)
        return BootstrapResult(estimate, nan, np.full((estimate.size,) * 2, np.nan), 0, block)
    cov = np.atleast_2d(np.cov(reps, rowvar=False))
    return BootstrapResult(estimate, np.sqrt(np.diag(cov)), cov, int(reps.shape[0]), block)


def block_bootstrap(n: int, statistic: Callable[[np.ndarray], np.ndarray], *, n_boot: int = 400,
                    block: int | None = None, seed: int | np.random.Generator = 0) -> BootstrapResult:
    """Circular block bootstrap of ``statistic(indices) -> (k,)`` over ``n`` ordered cycles.

    ``statistic`` receives an index array (with repeats) into the cycles and returns the vector
    statistic of that resample; non-finite resamples are dropped."""
    block = _block(n, block)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    estimate = np.atleast_1d(np.asarray(statistic(np.arange(n)), dtype=float))
    reps = [np.atleast_1d(np.asarray(statistic(idx), dtype=float)) for idx in _resamples(n, n_boot, block, rng)]
    return _result(estimate, np.array(reps, dtype=float).reshape(len(reps), estimate.size), block)


def block_bootstrap_counts(n: int, statistic: Callable[[np.ndarray], np.ndarray], *, n_boot: int = 400,
                           block: int | None = None, seed: int | np.random.Generator = 0) -> BootstrapResult:
    """:func:`block_bootstrap` for a statistic of sums over the cycles, evaluated on all resamples at once.

    ``statistic(W) -> (r, k)`` receives the counts ``W`` (r, n) of every cycle in each of ``r``
    resamples (row sums n; the full sample is a row of ones) - e.g. a mean is ``W @ x / n``, a ratio of
    totals ``(W @ a) / (W @ b)``. The resamples are the same draws as :func:`block_bootstrap`'s with
    the same seed, so a statistic written both ways gives the same result to rounding (the sums are
    taken in another order); one matrix product instead of ``n_boot`` Python calls."""
    block = _block(n, block)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    estimate = np.atleast_1d(np.asarray(statistic(np.ones((1, n))), dtype=float)[0])
    W = np.zeros((n_boot, n))
    for r, idx in enumerate(_resamples(n, n_boot, block, rng)):
        W[r] = np.bincount(idx, minlength=n)
    reps = np.asarray(statistic(W), dtype=float).reshape(n_boot, estimate.size) if n_boot else np.zeros((0, estimate.size))
    return _result(estimate, reps, block)
