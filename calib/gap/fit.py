"""Fitting a candidate to the measured features: residual layout, emulator, least squares, posterior.

Layout (:class:`Layout`). The residuals of a diagnosis are one vector in a fixed order: every
measured (condition, key) of the baseline's rows, with the baseline's uncertainties held fixed
while candidates are compared (so chi-squares are comparable). Their covariance (:func:`covariance`)
has the noise parts -- the measurement's, correlated within a condition as its bootstrap over cycles
says, and the model's run-to-run spread, correlated as its replicate runs say (the two differ: the
whitened chi-square of a null rig was 719 on 256 rows with the bootstrap's correlation applied to
all the noise, 150 for the sum of the squared z) -- and the model-form floors, correlated (:data:`FLOOR_CORRELATION`)
across the conditions of one key; residuals are whitened with its Cholesky factor (marginal z = r / sigma,
whitened = L^-1 z with L L^T the correlation matrix).

Emulator (:class:`Emulator`). Every simulated run of a candidate is one point ``(s, values)`` in
its direction coordinates (:mod:`calib.gap.candidates`; s = 0 is the baseline, the mean of its
replicate runs). The runs of an irregular stick-slip rig are noisy in their parameters (a 1e-4
change of the preload moves f_ss by up to 20 %), so a candidate is not fitted through single runs:
each feature is regressed on a quadratic in ``s`` over all the candidate's runs (a response
surface, weighted by the runs each point averages), linear along a direction that has only three
distinct values (the screening: a parabola through three noisy runs would fit their noise), the
cross term only once both directions have more. The fit's uncertainties are those of a single run
on the simulated side (the points are single runs), not of the baseline's replicate mean.

Fit (:func:`fit_candidate`): ``min_s sum zw(s)^2 (+ |y / sigma_y|^2)`` within the direction bounds
and a trust region around the runs, from a grid of starts (scipy L-BFGS-B); ``y`` are the
baseline's calibrated parameters, regularized toward their values, entering through the
baseline's finite-difference sensitivities. The posterior width of ``s`` is the Gauss-Newton
``(A^T A)^-1`` of the whitened residuals at the optimum.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from calib.gap.compare import MISSING_Z, SHAPE_ROWS
from calib.gap.stats import shrunk_correlation

# correlation of a key's model-form floor between conditions: half of the model's error is the same at
# every condition. Fully correlated floors (1.0) on rows whose noise is 1e-3 of the floor (stick-mode
# MACs) turned differences of 0.01 sigma between conditions into whitened residuals of 16 (a null rig's
# chi-square 606 on 256 rows, sum of z^2 132).
FLOOR_CORRELATION = 0.5
RIDGE = 1e-3  # curvature ridge, a fraction of the curvature column's weighted energy: a tie-breaker for three noisy points, < 0.5 % on exact data (test_fit); the trust region does the rest


@dataclass(frozen=True, eq=False)
class Layout:
    """entries ((condition, key),); measured (n,) values (nan: not measured, a simulated-only row);
    sigma (n,) fixed marginal uncertainties; W (n, n): whitened = W @ z for marginal z (module
    docstring); names (n,) feature names."""

    entries: tuple
    measured: np.ndarray
    sigma: np.ndarray
    W: np.ndarray
    names: tuple

    @property
    def n(self) -> int:
        return len(self.entries)

    def z(self, values: dict) -> np.ndarray:
        """(n,) z of simulated ``values`` {(condition, key): value}; a side missing gives +-MISSING_Z."""
        out = np.empty(self.n)
        for i, (e, m) in enumerate(zip(self.entries, self.measured)):
            s = values.get(e)
            if s is None or not np.isfinite(s):
                out[i] = MISSING_Z if np.isfinite(m) else 0.0
            elif not np.isfinite(m):
                out[i] = -MISSING_Z
            else:
                out[i] = (m - s) / self.sigma[i]
        return out

    def whiten(self, z: np.ndarray) -> np.ndarray:
        return self.W @ np.asarray(z, float)

    def whiten_matrix(self, A: np.ndarray) -> np.ndarray:
        return self.W @ np.asarray(A, float)


def covariance(rows, measured_features: dict, spread=None) -> np.ndarray:
    """(n, n) covariance of the rows' residuals: the measurement's part of the noise correlated within
    a condition as its bootstrap says (shrunk, :func:`calib.gap.stats.shrunk_correlation`), the model's
    run-to-run part as the replicate runs say (``spread`` = (keys, correlation) of
    :func:`calib.gap.compare.spread_correlation`, the same at every condition; independent without
    it), plus the floors, correlated :data:`FLOOR_CORRELATION` across the conditions of one key; a row
    missing on one side stands alone."""
    n = len(rows)
    noise = np.array([r.noise for r in rows], float)
    a = np.array([min(r.measured_sigma, r.noise) for r in rows], float)
    b = np.sqrt(np.clip(noise ** 2 - a ** 2, 0.0, None))
    Ra, Rb = np.eye(n), np.eye(n)
    for cond, fe in measured_features.items():
        boot_keys = [f.key for f in fe.features[:fe.n_bootstrap]]
        pos = {k: i for i, k in enumerate(boot_keys)}
        idx = [i for i, r in enumerate(rows) if r.condition == cond and r.key in pos and r.measured is not None
               and r.simulated is not None]
        if len(idx) < 2 or not np.all(np.isfinite(fe.covariance)):
            continue
        sub = np.array([pos[rows[i].key] for i in idx])
        n_cycles = fe.cycles.n_cycles or int(round(fe.duration_s / 0.25))
        Ra[np.ix_(idx, idx)] = shrunk_correlation(fe.covariance[np.ix_(sub, sub)], n_cycles)
    if spread is not None and len(spread[0]) >= 2:
        pos = {k: i for i, k in enumerate(spread[0])}
        for cond in {r.condition for r in rows}:
            idx = [i for i, r in enumerate(rows) if r.condition == cond and r.key in pos and r.measured is not None
                   and r.simulated is not None]
            if len(idx) >= 2:
                sub = np.array([pos[rows[i].key] for i in idx])
                Rb[np.ix_(idx, idx)] = spread[1][np.ix_(sub, sub)]
    S = a[:, None] * Ra * a[None, :] + b[:, None] * Rb * b[None, :]
    complete = [i for i, r in enumerate(rows) if r.measured is not None and r.simulated is not None]
    by_key = {}
    for i in complete:
        by_key.setdefault(_floor_group(rows, i), []).append(i)
    for idx in by_key.values():
        f = np.array([rows[i].floor for i in idx])
        S[np.ix_(idx, idx)] += FLOOR_CORRELATION * np.outer(f, f) + (1 - FLOOR_CORRELATION) * np.diag(f ** 2)
    for i, r in enumerate(rows):
        if r.measured is None or r.simulated is None:
            S[i, :] = 0.0
            S[:, i] = 0.0
            S[i, i] = r.uncertainty ** 2
    return S


def _floor_group(rows, i):
    """What shares a model-form floor across conditions: the key; for a mode (numbered per dataset)
    the feature and its measured frequency to within 3 % (the same mode at another condition)."""
    r = rows[i]
    if "#" not in r.key:
        return r.key
    parent = next((p for p, kids in SHAPE_ROWS.items() if r.feature in kids), r.feature)
    key = r.key.replace(r.feature, parent)
    f = next((x.measured for x in rows if x.condition == r.condition and x.key == key and x.measured), None)
    return (r.feature, r.sensor, None if f is None else int(round(np.log(f) / np.log(1.03))))


def build_layout(rows, measured_features: dict, spread=None) -> Layout:
    """The layout of the baseline ``rows`` (training or holdout); ``measured_features`` {condition:
    DatasetFeatures} gives the bootstrap correlation per condition, ``spread`` the model's
    run-to-run correlation (:func:`covariance`)."""
    entries = tuple((r.condition, r.key) for r in rows)
    measured = np.array([np.nan if r.measured is None else r.measured for r in rows], float)
    sigma = np.array([r.uncertainty for r in rows], float)
    if not rows:
        return Layout(entries, measured, sigma, np.zeros((0, 0)), ())
    S = covariance(rows, measured_features, spread)
    d = np.sqrt(np.diag(S))
    C = S / np.outer(d, d)
    L = np.linalg.cholesky(C + 1e-10 * np.eye(len(rows)))
    return Layout(entries, measured, sigma, np.linalg.inv(L), tuple(r.feature for r in rows))


@dataclass
class Emulator:
    """Response surface of one candidate (module docstring): points s (m, p), values (m, n) on a
    layout's entries (nan: missing), weights (m,)."""

    p: int
    s: list = field(default_factory=list)
    values: list = field(default_factory=list)
    weights: list = field(default_factory=list)
    _coef: np.ndarray | None = field(default=None, repr=False)

    def add(self, s, values: np.ndarray, weight: float = 1.0):
        self.s.append(np.asarray(s, float))
        self.values.append(np.asarray(values, float))
        self.weights.append(float(weight))
        self._coef = None

    def _terms(self, S: np.ndarray) -> np.ndarray:
        cols = [np.ones(S.shape[0])]
        for k in range(self.p):
            cols.append(S[:, k])
        for k in range(self.p):
            cols.append(S[:, k] ** 2)
        if self.p == 2:
            cols.append(S[:, 0] * S[:, 1])
        return np.column_stack(cols)

    def coefficients(self) -> np.ndarray:
        """(n_terms, n) regression coefficients per entry (ridge on the quadratic terms), kept until a
        point is added. Least squares (minimum norm): runs that barely move a feature, or two points at
        the same coordinates, leave the normal equations singular (a LinAlgError after minutes of work
        in the refit of issue 16), and the minimum-norm solution then keeps the unresolved terms at 0."""
        if self._coef is not None:
            return self._coef
        S = np.array(self.s)
        V = np.array(self.values)
        w = np.array(self.weights)
        X = self._terms(S)
        n_terms = X.shape[1]
        # ridge scaled to the design: a quadratic term is kept small unless the points demand it
        scale = np.maximum(np.sum(w[:, None] * X ** 2, axis=0), 1e-12)
        ridge = np.zeros(n_terms)
        ridge[1 + self.p:] = RIDGE * scale[1 + self.p:]
        # a direction with three distinct values or fewer (the baseline and two screening runs) is
        # fitted linear: a parabola through three noisy runs would be the noise's
        for k in range(self.p):
            if np.unique(np.round(S[:, k], 9)).size <= 3:
                ridge[1 + self.p + k] = 1e6 * scale[1 + self.p + k]
                if self.p == 2:
                    ridge[-1] = 1e6 * scale[-1]
        coef = np.zeros((n_terms, V.shape[1]))
        for j in range(V.shape[1]):
            ok = np.isfinite(V[:, j])
            if ok.sum() == 0:
                coef[:, j] = np.nan
                continue
            Xo, vo, wo = X[ok], V[ok, j], w[ok]
            r = ridge.copy()
            if ok.sum() < 1 + self.p:
                r[1:] = 1e6 * scale[1:]
            A = Xo.T @ (wo[:, None] * Xo) + np.diag(r)
            coef[:, j] = np.linalg.lstsq(A, Xo.T @ (wo * vo), rcond=1e-12)[0]
        self._coef = coef
        return coef

    def predict(self, coef: np.ndarray, s) -> np.ndarray:
        return (self._terms(np.atleast_2d(np.asarray(s, float))) @ coef)[0]

    def jacobian(self, coef: np.ndarray, s) -> np.ndarray:
        """(n, p) d values / d s."""
        s = np.asarray(s, float)
        J = np.zeros((coef.shape[1], self.p))
        for k in range(self.p):
            d = coef[1 + k] + 2 * coef[1 + self.p + k] * s[k]
            if self.p == 2:
                d = d + coef[-1] * s[1 - k]
            J[:, k] = d
        return np.nan_to_num(J)


@dataclass(frozen=True)
class Fit:
    """s (p,) optimum; y (q,) calibrated-parameter shifts (internal); chi2 of the whitened residuals
    (without the prior); chi2_prior; z (n,) marginal and zw (n,) whitened residuals predicted at the
    optimum; posterior_sd_s (p,); at_bound : a direction ended on its bound or trust region."""

    s: np.ndarray
    y: np.ndarray
    chi2: float
    chi2_prior: float
    z: np.ndarray
    zw: np.ndarray
    posterior_sd_s: np.ndarray
    at_bound: bool


def _values_to_z(layout: Layout, v: np.ndarray) -> np.ndarray:
    m = layout.measured
    z = np.where(np.isfinite(v), (m - v) / layout.sigma, MISSING_Z)
    return np.where(np.isfinite(m), z, np.where(np.isfinite(v), -MISSING_Z, 0.0))


def fit_candidate(layout: Layout, emulator: Emulator, bounds: list, trust: list, *,
                  cal_jacobian: np.ndarray | None = None, cal_sigma: np.ndarray | None = None,
                  n_grid: int = 9) -> Fit:
    """Least squares of the emulator on the layout (module docstring).

    bounds, trust : [(lo, hi)] per direction (physical, and the region the runs cover);
    cal_jacobian : (n, q) d values / d y of the calibrated parameters (internal units), cal_sigma (q,)."""
    coef = emulator.coefficients()
    p = emulator.p
    q = 0 if cal_jacobian is None else cal_jacobian.shape[1]
    lo = np.array([max(b[0], t[0]) for b, t in zip(bounds, trust)])
    hi = np.array([min(b[1], t[1]) for b, t in zip(bounds, trust)])
    Jy = np.zeros((layout.n, 0)) if q == 0 else np.nan_to_num(cal_jacobian)
    sy = np.ones(0) if q == 0 else np.asarray(cal_sigma, float)

    def resid(theta):
        s, y = theta[:p], theta[p:]
        v = emulator.predict(coef, s) + Jy @ y
        zw = layout.whiten(_values_to_z(layout, v))
        return np.concatenate([zw, y / sy])

    def cost(theta):
        r = resid(theta)
        return float(r @ r)

    grids = [np.linspace(a, b, n_grid) for a, b in zip(lo, hi)]
    starts = np.array(np.meshgrid(*grids)).reshape(p, -1).T
    best = min(starts, key=lambda s: cost(np.concatenate([s, np.zeros(q)])))
    theta0 = np.concatenate([best, np.zeros(q)])
    bnds = [(a, b) for a, b in zip(lo, hi)] + [(None, None)] * q
    res = optimize.minimize(cost, theta0, method="L-BFGS-B", bounds=bnds)
    theta = res.x if res.fun <= cost(theta0) else theta0
    s, y = theta[:p], theta[p:]
    v = emulator.predict(coef, s) + Jy @ y
    z = _values_to_z(layout, v)
    zw = layout.whiten(z)
    # Gauss-Newton posterior of s (y marginalised)
    Jv = np.hstack([emulator.jacobian(coef, s), Jy])
    ok = np.isfinite(layout.measured) & np.isfinite(v)
    A = np.zeros((layout.n, p + q))
    A[ok] = -Jv[ok] / layout.sigma[ok, None]
    A = layout.whiten_matrix(A)
    H = A.T @ A + np.diag(np.concatenate([np.zeros(p), 1.0 / sy ** 2]))
    try:
        cov = np.linalg.inv(H + 1e-12 * np.eye(p + q))
        sd = np.sqrt(np.clip(np.diag(cov)[:p], 0, None))
    except np.linalg.LinAlgError:
        sd = np.full(p, np.inf)
    span = hi - lo
    at_bound = bool(np.any((s - lo < 1e-3 * span) & (lo > np.array([b[0] for b in bounds]) + 1e-12))
                    or np.any((hi - s < 1e-3 * span)))
    return Fit(s, y, float(zw @ zw), float(np.sum((y / sy) ** 2)) if q else 0.0, z, zw, sd, at_bound)
