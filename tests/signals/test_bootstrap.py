"""Block bootstrap over cycles against the closed-form standard error of a mean."""
from __future__ import annotations

import numpy as np
import pytest

from signals.bootstrap import block_bootstrap


def test_standard_error_of_a_mean_of_independent_cycles():
    rng = np.random.default_rng(3)
    x = rng.normal(10.0, 2.0, size=300)
    r = block_bootstrap(x.size, lambda i: np.array([x[i].mean()]), n_boot=2000, seed=1)
    # closed form: s / sqrt(n) = 0.115; the moving-block bootstrap (block 7) of an iid sample is
    # unbiased to O(b/n) = 2 %, and 2000 resamples estimate a sd to 1/sqrt(2*2000) = 1.6 %: 8 % covers both
    assert r.sigma[0] == pytest.approx(x.std(ddof=1) / np.sqrt(x.size), rel=0.08)
    assert r.block == 7


def test_correlated_statistics_share_a_covariance():
    rng = np.random.default_rng(4)
    a = rng.normal(size=200)
    r = block_bootstrap(a.size, lambda i: np.array([a[i].mean(), 2 * a[i].mean()]), n_boot=500, seed=2)
    # the second statistic is twice the first: correlation 1 and sd ratio 2 exactly
    assert r.covariance[0, 1] / np.sqrt(r.covariance[0, 0] * r.covariance[1, 1]) == pytest.approx(1.0, abs=1e-9)
    assert r.sigma[1] / r.sigma[0] == pytest.approx(2.0, rel=1e-9)


def test_the_counts_form_draws_the_same_resamples_as_the_index_form():
    from signals.bootstrap import block_bootstrap_counts

    rng = np.random.default_rng(5)
    a, b = rng.normal(3.0, 1.0, size=47), rng.uniform(1.0, 2.0, size=47)
    a[[4, 30]] = np.nan     # a cycle without the quantity: means over the finite ones
    ok = np.isfinite(a)

    def by_index(i):
        return np.array([np.nanmean(a[i]), b[i].sum() / a[i][np.isfinite(a[i])].size, i.size / b[i].sum()])

    def by_counts(W):
        hits = W @ ok
        return np.column_stack([(W @ np.where(ok, a, 0.0)) / hits, (W @ b) / hits, W.sum(axis=1) / (W @ b)])

    r1 = block_bootstrap(a.size, by_index, n_boot=300, seed=9)
    r2 = block_bootstrap_counts(a.size, by_counts, n_boot=300, seed=9)
    # the same draws: equal to rounding (sums taken in another order), not merely in distribution
    assert r2.estimate == pytest.approx(r1.estimate, rel=1e-12)
    assert r2.covariance == pytest.approx(r1.covariance, rel=1e-9)
    assert (r2.n_boot, r2.block) == (r1.n_boot, r1.block)
