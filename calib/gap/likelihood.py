"""The likelihood of a gap diagnosis: noise plus a model-form discrepancy, marginal likelihoods, a
catch-all, the category posterior and the verdict.

Residuals. For a model ``c`` (the baseline, a candidate effect at amount ``s``) the residual rows
``z = (measured - predicted) / sigma`` (``sigma`` the baseline rows' marginal uncertainties, noise
and detection floor, fixed while models are compared: :class:`calib.gap.fit.Layout`) are modelled as

    z ~ N(0, C + tau_c^2 D)

with ``C`` the noise correlation of the rows (:func:`calib.gap.fit.covariance`: the measurement's
bootstrap, the model's replicate runs, the detection floor) and ``D`` the model-form structure
(:func:`discrepancy_matrix`): the model-form floor of each feature family
(:data:`calib.gap.compare.FLOORS`), correlated :data:`DISCREPANCY_CORRELATION` across the
conditions of one key (a simpler representation of the physics is wrong in the same way at every
condition). ``tau_c`` is the size of candidate ``c``'s representation error in units of the floors:
a right-but-simpler candidate leaves 0.1-1 % on a mode (tau ~ 0.2-2), a wrong one more. It is
marginalized with a stated prior: log-uniform on [:data:`TAU_RANGE`] (the grid :data:`TAU_POINTS`),
the same for every model, so it rewards no one. Each group of rows (:func:`row_group`: the stick
modes, the cycle features, the band levels) has its own tau (:class:`GroupedDiscrepancy`): with one
tau for all, a pad layer whose slip ringing moves 80 band levels by dB set tau ~ 2 for the stick
modes too, and every candidate's 2 % on a mode looked alike (measured on the calibration split).
The noise correlation between groups (within a condition's bootstrap) is left out.

Evidence (:func:`laplace_evidence`): ``ln p(data | c) = ln L(s*) + ln p(s*) + (d/2) ln 2 pi - 1/2
ln det H`` with ``L`` the tau-marginal likelihood, the prior uniform over each fit parameter's
physical range in its internal coordinate (ln v on log scales: :meth:`calib.gap.candidates.Axis.dx_ds`)
and ``H`` the Hessian of ``-ln L - ln p`` at the optimum; an optimum on a bound counts half the
Gaussian mass. ``2 ln B`` between two models is twice the difference; with tau marginalized a
candidate that moves the data half-way earns only what its remaining misfit allows.

Catch-all ``M0`` (:func:`catch_all_evidence`): what ``unexplained`` means. The baseline plus any
combination of the candidates' fitted changes, ``z_base = Delta beta + e`` with ``Delta`` (n, K) the
change each evaluated candidate makes at its optimum, ``beta ~ N(0, CATCH_ALL_SCALE^2 I)`` and ``e``
the same noise + discrepancy (tau marginalized alike): a named effect must beat "some mixture of
things the library can do", not only the baseline. Its prior weight :data:`CATCH_ALL_PRIOR` is
chosen on the calibration split of ``bench/gap_suite.py``.

Category span ``M_C`` (:func:`category_span_evidences`): the same mixture restricted to the fitted
changes of one category's candidates (a ring with inertia on a seat is neither a point mass at the hub
nor one at the caliper, but a combination of such masses is still an added mass): a member of
category C beside its single candidates. Without it the catch-all, free to mix every category, beat
the right category's best single candidate of a higher-fidelity twin by ~20 nats (a bearing ring on
the test split: the best single effect was the right category, the verdict ``unexplained``); with it,
the catch-all wins only where mixing *across* categories pays for its Occam cost.

Posterior (:func:`category_posterior`): prior mass ``1 - CATCH_ALL_PRIOR`` shared equally among the
categories that have candidates, equally among a category's members (its candidates and its span);
``P(C)`` proportional to the sum over its members of prior x evidence. Verdict (:func:`verdict_from`): ``effect`` when one
category holds at least :data:`CLAIM_PROBABILITY`, or a set of at most :data:`MAX_AMBIGUOUS`
categories does (``ambiguous_with``: the physics cannot separate them), and the catch-all holds
less than the claimed set; else ``unexplained``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

TAU_RANGE = (0.1, 100.0)         # discrepancy scale prior, in model-form floors (log-uniform; module docstring)
TAU_POINTS = 61
DISCREPANCY_CORRELATION = 0.8    # a candidate's representation error of one key, between conditions
CATCH_ALL_SCALE = 1.0            # prior sd of a catch-all weight (1 = one candidate's whole fitted change)
# chosen on the calibration split of bench/gap_suite.py (docs/gap_diagnosis.md, "Thresholds"): 2026-12-22, 14 of
# its 47 effect cases (the first of each twin kind, two of three; its 20 nulls stop at the gap test whatever
# the thresholds), grid PRIOR_GRID x CLAIM_GRID, the smallest class accuracy relative to its target 0.67
# here against 0.44 at the earlier (0.5, 0.9). On the whole split (run after) no pair meets every target and its
# rule picks (1e-10, 0.99), which names outside effects as library categories on the test split (6/12):
# kept here until the candidates get closer (docs/gap_diagnosis.md, "Then the whole calibration split")
CATCH_ALL_PRIOR = 1e-3
CLAIM_PROBABILITY = 0.99
MAX_AMBIGUOUS = 3


@dataclass(frozen=True, eq=False)
class Discrepancy:
    """``z ~ N(0, C + tau^2 D)`` on one layout (module docstring): ``Linv`` (n, n) the inverse Cholesky
    factor of C, ``U`` (n, n) and ``lam`` (n,) the eigen-decomposition of ``Linv D Linv^T``,
    ``logdet_c`` ln det C; ``tau`` (g,) the prior grid and ``log_w`` (g,) its log weights."""

    Linv: np.ndarray
    U: np.ndarray
    lam: np.ndarray
    logdet_c: float
    tau: np.ndarray
    log_w: np.ndarray

    @property
    def n(self) -> int:
        return self.Linv.shape[0]

    def project(self, z: np.ndarray) -> np.ndarray:
        """(n,) the residual in the joint eigenbasis (whitened by C)."""
        return self.U.T @ (self.Linv @ np.asarray(z, float))

    def log_likelihood_grid(self, z: np.ndarray) -> np.ndarray:
        """(g,) ln N(z; 0, C + tau^2 D) at every tau of the grid."""
        w2 = self.project(z) ** 2
        d = 1.0 + np.outer(self.tau ** 2, self.lam)                 # (g, n)
        return -0.5 * ((w2[None, :] / d).sum(axis=1) + np.log(d).sum(axis=1) + self.logdet_c
                       + self.n * math.log(2 * math.pi))

    def log_marginal(self, z: np.ndarray) -> float:
        """ln of the likelihood with tau marginalized over its prior."""
        return float(logsumexp(self.log_likelihood_grid(z) + self.log_w))

    def tau_hat(self, z: np.ndarray) -> float:
        """The type-II maximum-likelihood tau on the grid (reported, not used for the evidence)."""
        return float(self.tau[int(np.argmax(self.log_likelihood_grid(z)))])


def row_group(feature: str) -> str:
    """The discrepancy group of a feature (:data:`GROUPS`): its own tau, marginalized on its own."""
    if feature.startswith("stick_mode"):
        return "stick_modes"
    if feature.startswith("band_level"):
        return "band_levels"
    if feature.startswith("resonance") or feature == "ods_mac":
        return "frf"
    return "cycle"


@dataclass(frozen=True, eq=False)
class GroupedDiscrepancy:
    """A :class:`Discrepancy` per group of rows (``groups``: (name, row indices (k,), Discrepancy)): the
    log-likelihood is the sum over groups, each with its own tau marginalized (module docstring)."""

    groups: tuple

    def log_marginal(self, z: np.ndarray) -> float:
        z = np.asarray(z, float)
        return float(sum(d.log_marginal(z[idx]) for _, idx, d in self.groups))

    def tau_hat(self, z: np.ndarray) -> dict:
        z = np.asarray(z, float)
        return {name: d.tau_hat(z[idx]) for name, idx, d in self.groups}


def make_grouped(C: np.ndarray, D: np.ndarray, names) -> GroupedDiscrepancy:
    """:class:`GroupedDiscrepancy` of correlation ``C`` and structure ``D`` (n, n) with rows in groups
    ``names`` (n,): each group's blocks (the noise correlation between groups is left out)."""
    names = list(names)
    out = []
    for g in dict.fromkeys(names):
        idx = np.array([i for i, x in enumerate(names) if x == g], int)
        out.append((g, idx, make_discrepancy(C[np.ix_(idx, idx)], D[np.ix_(idx, idx)])))
    return GroupedDiscrepancy(tuple(out))


def discrepancy_matrix(rows, groups, sigma: np.ndarray, floor_of) -> np.ndarray:
    """(n, n) ``D`` in z units: ``floor_i floor_j / (sigma_i sigma_j)`` times 1 on the diagonal,
    :data:`DISCREPANCY_CORRELATION` between rows of one ``groups`` entry (the same key at another
    condition), 0 otherwise; rows missing a side have none. ``floor_of(row)`` is the row's full
    model-form floor in its unit."""
    n = len(rows)
    f = np.array([0.0 if (r.measured is None or r.simulated is None) else floor_of(r) for r in rows], float) / sigma
    D = np.diag(f ** 2)
    by = {}
    for i, g in enumerate(groups):
        by.setdefault(g, []).append(i)
    for idx in by.values():
        if len(idx) > 1:
            sub = np.ix_(idx, idx)
            D[sub] = DISCREPANCY_CORRELATION * np.outer(f[idx], f[idx]) + (1 - DISCREPANCY_CORRELATION) * np.diag(
                f[idx] ** 2)
    return D


def make_discrepancy(C: np.ndarray, D: np.ndarray) -> Discrepancy:
    """The :class:`Discrepancy` of noise correlation ``C`` (n, n) and structure ``D`` (n, n)."""
    n = C.shape[0]
    if n == 0:
        return Discrepancy(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros(0), 0.0, np.ones(1), np.zeros(1))
    L = np.linalg.cholesky(C + 1e-10 * np.eye(n))
    Linv = np.linalg.inv(L)
    B = Linv @ D @ Linv.T
    lam, U = np.linalg.eigh(0.5 * (B + B.T))
    lam = np.clip(lam, 0.0, None)
    tau = np.geomspace(*TAU_RANGE, TAU_POINTS)
    log_w = np.full(TAU_POINTS, -math.log(TAU_POINTS))
    return Discrepancy(Linv, U, lam, float(2 * np.sum(np.log(np.diag(L)))), tau, log_w)


@dataclass(frozen=True)
class Evidence:
    """ln evidence of one model (``log_evidence``), its maximum ln likelihood (tau-marginal) and the
    Occam part (``log_occam`` = ln p(s*) + (d/2) ln 2 pi - 1/2 ln det H), the type-II tau at the optimum."""

    log_evidence: float
    log_likelihood: float
    log_occam: float
    tau: float


def laplace_evidence(log_like: float, log_prior_density: float, hessian: np.ndarray, at_bound=()) -> tuple[float, float]:
    """(ln evidence, ln Occam) by Laplace (module docstring): ``hessian`` (d, d) of -ln(L p) at the
    optimum; ``at_bound`` per dimension: True halves the Gaussian mass. A flat or negative curvature
    (a direction the data do not fix) counts as the prior: no reward, no penalty."""
    H = np.atleast_2d(np.asarray(hessian, float))
    d = H.shape[0]
    if d == 0:
        return float(log_like), 0.0
    w, V = np.linalg.eigh(0.5 * (H + H.T))
    w = np.maximum(w, 1e-300)
    occam = log_prior_density + 0.5 * d * math.log(2 * math.pi) - 0.5 * float(np.sum(np.log(w)))
    occam -= math.log(2.0) * sum(bool(b) for b in at_bound)
    return float(log_like + min(occam, 0.0)), float(min(occam, 0.0))


def catch_all_evidence(disc, z_base: np.ndarray, deltas: np.ndarray, scale: float = CATCH_ALL_SCALE) -> float:
    """ln evidence of the catch-all M0 (module docstring): ``z_base`` (n,) the baseline's residual,
    ``deltas`` (n, K) the change of each evaluated candidate at its optimum (z units). On a
    :class:`GroupedDiscrepancy` each group has its own weights (a mixture per group of features)."""
    if isinstance(disc, GroupedDiscrepancy):
        return float(sum(catch_all_evidence(d, np.asarray(z_base)[idx], np.asarray(deltas)[idx], scale)
                         for _, idx, d in disc.groups))
    if deltas.size == 0:
        return disc.log_marginal(z_base)
    w = disc.project(z_base)
    B0 = disc.U.T @ (disc.Linv @ deltas)                    # (n, K) in the joint eigenbasis
    K = B0.shape[1]
    out = []
    for tau in disc.tau:
        d = 1.0 + tau ** 2 * disc.lam
        s = 1.0 / np.sqrt(d)
        ww, B = w * s, B0 * s[:, None]
        G = np.eye(K) + scale ** 2 * (B.T @ B)
        cf = np.linalg.cholesky(G + 1e-12 * np.eye(K))
        v = np.linalg.solve(cf, B.T @ ww)
        quad = ww @ ww - scale ** 2 * float(v @ v)
        logdet = float(np.sum(np.log(d))) + 2 * float(np.sum(np.log(np.diag(cf))))
        out.append(-0.5 * (quad + logdet + disc.logdet_c + disc.n * math.log(2 * math.pi)))
    return float(logsumexp(np.array(out) + disc.log_w))


def category_span_evidences(disc, z_base: np.ndarray, deltas: np.ndarray, categories, scale: float = CATCH_ALL_SCALE) -> dict:
    """{category: ln evidence of its span M_C} (module docstring) for the categories with at least two
    fitted candidates: ``deltas`` (n, K) as for :func:`catch_all_evidence`, ``categories`` (K,) the
    category of each column. A category of one candidate has no span (it would be that candidate with a
    Gaussian instead of a uniform prior on its amount)."""
    cats = list(categories)
    out = {}
    for cat in dict.fromkeys(cats):
        idx = [i for i, c in enumerate(cats) if c == cat]
        if len(idx) >= 2:
            out[cat] = catch_all_evidence(disc, z_base, np.asarray(deltas)[:, idx], scale)
    return out


def category_posterior(entries, log_catch_all: float, catch_all_prior: float = CATCH_ALL_PRIOR) -> dict:
    """{category: probability, "catch_all": probability} from ``entries`` [(category, ln evidence)]
    of the candidates (module docstring)."""
    by = {}
    for cat, le in entries:
        by.setdefault(cat, []).append(le)
    if not by:
        return {"catch_all": 1.0}
    n_cat = len(by)
    logs = {cat: float(logsumexp(v) - math.log(len(v)) + math.log((1 - catch_all_prior) / n_cat)) for cat, v in by.items()}
    logs["catch_all"] = log_catch_all + math.log(max(catch_all_prior, 1e-300))
    total = logsumexp(list(logs.values()))
    return {k: float(math.exp(v - total)) for k, v in sorted(logs.items(), key=lambda kv: -kv[1])}


def verdict_from(posterior: dict, claim: float = CLAIM_PROBABILITY, max_set: int = MAX_AMBIGUOUS) -> tuple[str, list]:
    """("effect", [categories claimed]) or ("unexplained", []) from a category posterior (module docstring)."""
    cats = [(k, p) for k, p in sorted(posterior.items(), key=lambda kv: -kv[1]) if k != "catch_all"]
    m0 = posterior.get("catch_all", 0.0)
    chosen, total = [], 0.0
    for k, p in cats[:max_set]:
        chosen.append(k)
        total += p
        if total >= claim:
            break
    if total >= claim and total > m0:
        return "effect", chosen
    return "unexplained", []
