"""The discrepancy likelihood, the catch-all and the verdict against closed forms and dense algebra."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import logsumexp
from scipy.stats import multivariate_normal

from calib.gap import likelihood as LK


def _problem(n=12, seed=3):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    C = A @ A.T / n + np.eye(n)
    d = np.sqrt(np.diag(C))
    C = C / np.outer(d, d)                       # a correlation matrix
    f = rng.uniform(0.5, 2.0, size=n)
    D = np.outer(f, f) * 0.3 + np.diag(f ** 2) * 0.7
    return rng, C, D


def test_the_likelihood_on_the_tau_grid_is_the_dense_gaussian():
    rng, C, D = _problem()
    disc = LK.make_discrepancy(C, D)
    z = rng.normal(size=C.shape[0]) * 2.0
    got = disc.log_likelihood_grid(z)
    for k in (0, 17, 40, 60):
        tau = disc.tau[k]
        want = multivariate_normal(np.zeros(C.shape[0]), C + tau ** 2 * D).logpdf(z)
        assert got[k] == pytest.approx(want, rel=1e-9, abs=1e-9)
    # tau marginalized over the log-uniform grid: the average of the likelihoods (prior weights 1/g)
    assert disc.log_marginal(z) == pytest.approx(logsumexp(got) - math.log(got.size), rel=1e-12)


def test_the_catch_all_is_the_dense_gaussian_with_the_span_of_the_deltas():
    rng, C, D = _problem()
    disc = LK.make_discrepancy(C, D)
    n = C.shape[0]
    deltas = rng.normal(size=(n, 3))
    z = deltas @ np.array([1.0, -0.5, 0.2]) + rng.normal(size=n) * 0.3
    s = LK.CATCH_ALL_SCALE
    want = logsumexp([multivariate_normal(np.zeros(n), C + t ** 2 * D + s ** 2 * deltas @ deltas.T).logpdf(z)
                      for t in disc.tau]) - math.log(disc.tau.size)
    assert LK.catch_all_evidence(disc, z, deltas) == pytest.approx(want, rel=1e-8)
    # without deltas it is the baseline's tau-marginal likelihood
    assert LK.catch_all_evidence(disc, z, np.zeros((n, 0))) == pytest.approx(disc.log_marginal(z), rel=1e-12)


def test_a_category_span_is_the_catch_all_of_its_own_columns_and_beats_a_cross_category_mixture():
    # synthetic truth: the residual is two columns of category "a" combined (a ring neither mass alone
    # represents); the other two columns (category "b") are large changes the data do not ask for
    rng, C, D = _problem()
    disc = LK.make_discrepancy(C, D)
    n = C.shape[0]
    deltas = rng.normal(size=(n, 4)) * np.array([3.0, 3.0, 30.0, 30.0])
    z = deltas[:, :2] @ np.array([0.8, 0.6]) + rng.normal(size=n) * 0.3
    spans = LK.category_span_evidences(disc, z, deltas, ["a", "a", "b", "b"])
    assert spans["a"] == pytest.approx(LK.catch_all_evidence(disc, z, deltas[:, :2]), rel=1e-12)
    # the span of "a" fits as well as the mixture of all four and pays for two columns less
    assert spans["a"] > LK.catch_all_evidence(disc, z, deltas) > spans["b"]
    assert LK.category_span_evidences(disc, z, deltas[:, :3], ["a", "a", "b"]).keys() == {"a"}   # one column: no span


def test_laplace_is_exact_for_a_gaussian_posterior_inside_the_prior():
    """ln int N(y | a) U(a; L) da for y_i = a + e_i: the exact 0.5 ln(2 pi / n) - ln L + ln N(y | ybar), as
    ln L(a*) + ln p + 0.5 ln 2 pi - 0.5 ln H with H = n."""
    n, L = 50, 20.0
    like = -3.7
    ev, occam = LK.laplace_evidence(like, -math.log(L), np.array([[n]]))
    assert ev == pytest.approx(like + 0.5 * math.log(2 * math.pi / n) - math.log(L), rel=1e-12)
    assert occam < 0
    # an optimum on a bound counts half the mass; a flat direction neither rewards nor penalizes
    assert LK.laplace_evidence(like, -math.log(L), np.array([[n]]), (True,))[0] == pytest.approx(ev - math.log(2))
    assert LK.laplace_evidence(like, -math.log(L), np.array([[1e-300]]))[0] == pytest.approx(like)


def test_the_posterior_shares_the_prior_between_categories_then_candidates():
    # two categories, one with two candidates of equal evidence, one with one: equal evidence per candidate
    post = LK.category_posterior([("a", 0.0), ("a", 0.0), ("b", 0.0)], log_catch_all=0.0, catch_all_prior=0.5)
    assert post["a"] == pytest.approx(0.25) and post["b"] == pytest.approx(0.25)
    assert post["catch_all"] == pytest.approx(0.5) and sum(post.values()) == pytest.approx(1.0)
    # the catch-all needs to explain the data: 10 nats worse and it is negligible
    post = LK.category_posterior([("a", 0.0)], log_catch_all=-10.0, catch_all_prior=0.5)
    assert post["a"] == pytest.approx(1 / (1 + math.exp(-10)))


def test_verdict_names_a_category_a_set_or_nothing():
    assert LK.verdict_from({"a": 0.95, "b": 0.03, "catch_all": 0.02}, 0.9) == ("effect", ["a"])
    # the physics cannot separate a and b: the set, the top first
    assert LK.verdict_from({"a": 0.5, "b": 0.45, "catch_all": 0.05}, 0.9) == ("effect", ["a", "b"])
    assert LK.verdict_from({"a": 0.3, "b": 0.3, "c": 0.2, "d": 0.15, "catch_all": 0.05}, 0.9) == ("unexplained", [])
    assert LK.verdict_from({"a": 0.05, "catch_all": 0.95}, 0.9) == ("unexplained", [])


def test_discrepancy_matrix_correlates_a_key_across_conditions_only():
    from calib.gap.compare import Row

    rows = [Row("stick_mode_frequency", c, "ERA", "k", "Hz", 30.0, 31.0, 0.1, -10.0) for c in ("c1", "c2")]
    rows.append(Row("peak_rod_force", "c1", "F", "p", "N", 1000.0, 990.0, 5.0, 2.0))
    D = LK.discrepancy_matrix(rows, ["k", "k", "p"], np.array([0.1, 0.1, 5.0]),
                              lambda r: 0.005 * r.measured if r.feature.startswith("stick") else 0.02 * r.measured)
    f = 0.005 * 30.0 / 0.1
    assert D[0, 0] == pytest.approx(f * f) and D[0, 1] == pytest.approx(LK.DISCREPANCY_CORRELATION * f * f)
    assert D[0, 2] == 0.0 and D[2, 2] == pytest.approx((0.02 * 1000.0 / 5.0) ** 2)


def test_a_grouped_discrepancy_gives_each_group_its_own_tau():
    """Two groups: the sum of their own tau-marginal likelihoods; a large misfit in one group does not
    set the other's tau (the pad-layer cases of the calibration split)."""
    rng, C, D = _problem(n=10)
    names = ["stick_modes"] * 6 + ["band_levels"] * 4
    g = LK.make_grouped(C, D, names)
    z = rng.normal(size=10)
    z[6:] *= 30.0
    a, b = np.arange(6), np.arange(6, 10)
    want = (LK.make_discrepancy(C[np.ix_(a, a)], D[np.ix_(a, a)]).log_marginal(z[a])
            + LK.make_discrepancy(C[np.ix_(b, b)], D[np.ix_(b, b)]).log_marginal(z[b]))
    assert g.log_marginal(z) == pytest.approx(want, rel=1e-12)
    tau = g.tau_hat(z)
    assert tau["band_levels"] > 10 * tau["stick_modes"]
    assert LK.row_group("stick_mode_damping") == "stick_modes" and LK.row_group("band_level_10_80hz") == "band_levels"
    assert LK.row_group("peak_rod_force") == "cycle"
