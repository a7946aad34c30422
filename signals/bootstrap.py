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


def block_bootstrap(n: int, statistic: Callable[[np.ndarray], np.ndarray], *, n_boot: int = 400,
                    block: int | None = None, seed: int | np.random.Generator = 0) -> BootstrapResult:
    """Circular block bootstrap of ``statistic(indices) -> (k,)`` over ``n`` ordered cycles.

    ``statistic`` receives an index array (with repeats) into the cycles and returns the vector
    statistic of that resample; non-finite resamples are dropped."""
    if n < 2:
        raise InputError("bootstrap", "needs at least 2 cycles", n, "analyse a longer record")
    block = int(block or max(1, int(np.ceil(n ** (1.0 / 3.0)))))
    block = min(block, n)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    estimate = np.atleast_1d(np.asarray(statistic(np.arange(n)), dtype=float))
    n_blocks = int(np.ceil(n / block))
    reps = []
    for _ in range(n_boot):
        starts = rng.integers(0, n, size=n_blocks)
        idx = ((starts[:, None] + np.arange(block)[None, :]) % n).ravel()[:n]
        v = np.atleast_1d(np.asarray(statistic(idx), dtype=float))
        if np.all(np.isfinite(v)):
            reps.append(v)
    reps = np.array(reps)
    if reps.shape[0] < 2:
        nan = np.full(estimate.size, np.nan)
        return BootstrapResult(estimate, nan, np.full((estimate.size,) * 2, np.nan), 0, block)
    cov = np.atleast_2d(np.cov(reps, rowvar=False))
    return BootstrapResult(estimate, np.sqrt(np.diag(cov)), cov, int(reps.shape[0]), block)
