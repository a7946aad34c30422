"""Gap test and evidence against their distributions and a closed-form Bayes factor."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from calib.gap.stats import ALPHA, gap_test, laplace_log_evidence, shrunk_correlation, z_critical


def test_bonferroni_threshold():
    # one row at the family-wise 1 %: the two-sided normal quantile 2.5758 (tables)
    assert z_critical(1, 0.01) == pytest.approx(2.5758, abs=1e-4)
    assert z_critical(100, 0.01) == pytest.approx(stats.norm.isf(0.01 / 200), rel=1e-12)


def test_false_alarm_rate_of_the_gap_test_on_pure_noise():
    rng = np.random.default_rng(7)
    alarms = sum(gap_test(rng.normal(size=200)).significant for _ in range(2000))
    # both tests at ALPHA / 2 = 0.5 % each: at most 1 % family-wise; 2000 draws give +-0.2 % (1 sigma)
    assert alarms / 2000 <= ALPHA + 0.006


def test_a_coherent_one_sigma_shift_is_a_gap():
    rng = np.random.default_rng(8)
    z = rng.normal(size=200) + 1.0
    g = gap_test(z)
    # no single row is beyond 4.06, but chi2 ~ 400 on 200 rows has p ~ 1e-15
    assert g.significant and g.p_value < 1e-8


def test_laplace_evidence_equals_the_exact_bayes_factor_of_a_linear_gaussian_model():
    """y_i = a + e_i, e ~ N(0, 1), n = 50; model 1: a uniform on [-L/2, L/2] (L = 20), model 0: a = 0.
    Exact: B = int N(y | a) da / L / N(y | 0) = sqrt(2 pi / n) exp(n ybar^2 / 2) / L (the prior is
    much wider than the posterior). Laplace is exact for a Gaussian likelihood."""
    rng = np.random.default_rng(9)
    y = rng.normal(0.4, 1.0, size=50)
    n, ybar, L = y.size, y.mean(), 20.0
    exact = 2 * (0.5 * math.log(2 * math.pi / n) + n * ybar ** 2 / 2 - math.log(L))
    chi0 = float(y @ y)
    chi1 = float(((y - ybar) ** 2).sum())
    assert laplace_log_evidence(chi0, chi1, np.array([1 / math.sqrt(n)]), np.array([L])) == pytest.approx(exact, rel=1e-9)


def test_shrunk_correlation_is_a_correlation():
    a = np.random.default_rng(1).normal(size=(15, 30))
    c = shrunk_correlation(np.cov(a, rowvar=False), 15)      # 30 features from 15 samples: singular sample
    assert np.allclose(np.diag(c), 1.0) and np.linalg.eigvalsh(c).min() > 0
