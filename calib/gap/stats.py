"""The statistics of a gap diagnosis: is there a gap, does a candidate earn its keep.

Gap test (:func:`gap_test`) on residual rows ``z_i = (measured - simulated) / sigma_i``: a gap is
significant when the largest ``|z|`` exceeds the two-sided Bonferroni threshold at ``ALPHA / 2``
over the rows, or the (whitened) chi-square of all rows has a p-value below ``ALPHA / 2``; the two
at half the level each keep the family-wise false-alarm rate at ``ALPHA`` = 1 %. Bonferroni is valid
whatever the correlation between rows; the chi-square is taken on whitened residuals
(:mod:`calib.gap.fit`: the measurement's bootstrap correlation, :func:`shrunk_correlation`, and the
floors common to all conditions), so nine accelerometers that rise together, or one mismatch seen
at five conditions, count as what they are, not as independent witnesses.

Evidence (:func:`laplace_log_evidence`): ``2 ln B`` of a candidate against the baseline by the
Laplace approximation, a uniform prior over the effect parameters' physical bounds (internal
coordinates: ln p on log-scale parameters), Gaussian at the fitted optimum::

    2 ln B = chi2_base - chi2_cand + 2 sum_i ln( sqrt(2 pi) sigma_post,i / range_i )

(the second term is the Occam factor: a parameter whose data pin it to a small part of its
physical range pays for the range it did not need). BIC and AIC are reported beside it.
Thresholds on ``2 ln B`` (Kass & Raftery 1995): :data:`EVIDENCE_STRONG` = 6 ("strong", a Bayes
factor of 20) for a candidate to earn its keep; two candidates closer than :data:`EVIDENCE_MARGIN`
= 2 ("not worth more than a bare mention") cannot be told apart by these data.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

ALPHA = 0.01
EVIDENCE_STRONG = 6.0
EVIDENCE_MARGIN = 2.0


def z_critical(n: int, alpha: float = ALPHA / 2) -> float:
    """Two-sided Bonferroni threshold on ``|z|`` over ``n`` rows at family-wise level ``alpha``."""
    return float(stats.norm.isf(alpha / (2.0 * max(n, 1))))


@dataclass(frozen=True)
class GapTest:
    """n rows; chi2 (whitened) and its p_value; max_abs_z and the threshold z_crit; n_significant rows
    beyond it; significant : the gap is beyond the uncertainty (module docstring)."""

    n: int
    chi2: float
    p_value: float
    max_abs_z: float
    z_crit: float
    n_significant: int
    significant: bool

    def to_dict(self) -> dict:
        return {"n": self.n, "chi2": self.chi2, "p_value": self.p_value, "max_abs_z": self.max_abs_z,
                "z_crit": self.z_crit, "n_significant": self.n_significant, "significant": self.significant}


def gap_test(z: np.ndarray, z_white: np.ndarray | None = None, alpha: float = ALPHA, z_extra=()) -> GapTest:
    """The gap test of marginal residuals ``z`` (n,) and their whitened version (chi-square);
    ``z_extra`` rows enter the Bonferroni test only (binary rows, e.g. stick-slip presence, whose z is
    a tail quantile, not a Gaussian residual)."""
    z = np.asarray(z, float)
    zx = np.asarray(z_extra, float)
    zw = z if z_white is None else np.asarray(z_white, float)
    n = z.size
    if n + zx.size == 0:
        return GapTest(0, 0.0, 1.0, 0.0, float("inf"), 0, False)
    chi2 = float(zw @ zw)
    p = float(stats.chi2.sf(chi2, n)) if n else 1.0
    crit = z_critical(n + zx.size, alpha / 2)
    allz = np.r_[z, zx]
    big = np.abs(allz) > crit
    return GapTest(n + zx.size, chi2, p, float(np.max(np.abs(allz))), crit, int(big.sum()),
                   bool(big.any() or p < alpha / 2))


def shrunk_correlation(covariance: np.ndarray, n_samples: int) -> np.ndarray:
    """The correlation of ``covariance`` (k, k) shrunk toward the identity by ``k / (k + n_samples)``
    (at least 0.2): the part a sample of ``n_samples`` cycles cannot estimate."""
    c = np.asarray(covariance, float)
    d = np.sqrt(np.clip(np.diag(c), 1e-300, None))
    r = c / np.outer(d, d)
    r = np.nan_to_num(r)
    np.fill_diagonal(r, 1.0)
    k = c.shape[0]
    lam = max(0.2, k / (k + max(n_samples, 1)))
    return (1 - lam) * r + lam * np.eye(k)


def laplace_log_evidence(chi2_base: float, chi2_cand: float, posterior_sd: np.ndarray, ranges: np.ndarray) -> float:
    """2 ln B of a candidate against the baseline (module docstring); ``posterior_sd`` and ``ranges``
    (p,) in internal coordinates. A posterior wider than the range counts as the range (no reward); a
    zero width (a direction the data fix completely, or a degenerate fit) counts as 1e-12 of it."""
    ranges = np.asarray(ranges, float)
    sd = np.clip(np.nan_to_num(np.asarray(posterior_sd, float), nan=np.inf), 1e-12 * ranges,
                 ranges / math.sqrt(2 * math.pi))
    occam = 2.0 * float(np.sum(np.log(math.sqrt(2 * math.pi) * sd / ranges)))
    return float(chi2_base - chi2_cand + occam)


def information_criteria(chi2: float, n_params: int, n_rows: int) -> dict:
    """{"aic", "bic"} of a fit with ``n_params`` free parameters on ``n_rows`` residuals."""
    return {"aic": float(chi2 + 2 * n_params), "bic": float(chi2 + n_params * math.log(max(n_rows, 1)))}
