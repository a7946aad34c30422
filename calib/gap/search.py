"""A candidate's predicted residual rows at any amount, and its fit over the whole physical range.

:class:`Predictor` turns a candidate at direction coordinates ``s`` (and calibrated-parameter shifts
``y``) into predicted values of one layout's rows (:class:`calib.gap.fit.Layout`):

- stick-mode rows (ERA frequency and damping per measured mode and condition) from the candidate's
  modal curves (:mod:`calib.gap.modal`) through the ERA-vs-eigen bias of the baseline's own runs
  (:func:`modal_links`): ``f = f_track(s) * rho``, ``zeta = zeta_track(s) + delta``. Which track a
  measured mode is compared with is an *assignment*, fixed during a fit (continuation keeps a track's
  identity as ``s`` moves): first the baseline's (measured mode -> the baseline eigenmode it matches ->
  that mode's track), then any other that matching the measured shapes to the modes at a grid point
  proposes (a strong effect moves modes past each other); the best fit over assignments is kept;
- every other row (cycle features, band levels) from the candidate's driven runs through a response
  surface in ``s`` (:class:`calib.gap.fit.Emulator`), the baseline's replicate mean at ``s = 0``: constant
  (the baseline's) until the candidate has runs;
- ``+ J y``: the calibrated parameters' finite-difference sensitivities (all rows).

:func:`fit` maximizes ln L(z(s, y)) + ln p(s) + ln p(y) (:mod:`calib.gap.likelihood`: tau marginalized;
p(s) uniform over the physical range in the parameter's internal coordinate, p(y) the calibrated
prior) over the grid coordinate ``u`` of each direction (ln s for an amount or compliance, s
otherwise), from the best point of a grid spanning the whole range, and returns the Laplace evidence.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from calib.gap import likelihood as LK
from calib.gap.compare import MATCH_RATIO, MIN_MAC
from calib.gap.fit import Emulator
from model.rig.modes import mac

MODAL_KEYS = ("stick_mode_frequency", "stick_mode_damping")


def parse_modal(key: str):
    """("frequency" | "damping", i) of a stick-mode row key, else None."""
    name, _, rest = key.partition("@ERA#")
    if not rest or name not in MODAL_KEYS:
        return None
    return ("frequency" if name == "stick_mode_frequency" else "damping"), int(rest)


@dataclass(frozen=True)
class ModalLinks:
    """The ERA-vs-eigen bias per condition: ``rho`` {condition: {null mode j: ERA / eigen frequency}},
    ``delta`` {condition: {j: ERA - eigen damping}} from the baseline's runs, medians for modes ERA did
    not see; ``assign`` {(condition, i): j} the baseline eigenmode each measured mode matches;
    ``measured`` {condition: [(frequency, ods shape)]} of the measured modes."""

    rho: dict
    delta: dict
    assign: dict
    measured: dict

    def ratio(self, cond, j) -> float:
        r = self.rho.get(cond, {})
        return r.get(j, float(np.median(list(r.values()))) if r else 1.0)

    def offset(self, cond, j) -> float:
        d = self.delta.get(cond, {})
        return d.get(j, float(np.median(list(d.values()))) if d else 0.0)


def _match(measured, modes):
    """{i: j}: measured (frequency, shape) to modes (frequency, shape) by MAC - 2 |ln f ratio| (each once)."""
    from calib.gap.compare import _assign

    got = _assign([(f, sh, -k) for k, (f, sh) in enumerate(measured)], [(f, sh, j) for j, (f, sh) in enumerate(modes)])
    return {i: payload for i, (payload, _) in got.items()}


def modal_links(null, base_runs: dict, measured_features: dict) -> ModalLinks:
    """:class:`ModalLinks` from the baseline's eigenmodes ``null`` (:class:`calib.gap.modal.EigenModes`),
    its runs {condition: [DatasetFeatures]} and the measured features {condition: DatasetFeatures}."""
    rho, delta, assign, meas = {}, {}, {}, {}
    eig = [(float(f), sh) for f, sh in zip(null.frequency, null.ods_shape)]
    for cond, runs in base_runs.items():
        per = {}
        for fe in runs:
            clusters = list(fe.mode_partners or fe.stick_modes)
            got = _match([(f, sh) for f, sh in eig], [(c.frequency_hz, c.shape) for c in clusters])
            for j, k in got.items():
                per.setdefault(j, []).append((clusters[k].frequency_hz, clusters[k].damping_ratio))
        n = max(len(runs), 1)
        rho[cond] = {j: float(np.mean([v[0] for v in vals])) / eig[j][0] for j, vals in per.items() if len(vals) >= n / 2}
        delta[cond] = {j: float(np.mean([v[1] for v in vals])) - float(null.damping[j]) for j, vals in per.items()
                       if len(vals) >= n / 2}
    for cond, fe in measured_features.items():
        ms = [(m.frequency_hz, m.shape) for m in fe.stick_modes]
        meas[cond] = ms
        r = rho.get(cond, {})
        pred = [(f * r.get(j, 1.0), sh) for j, (f, sh) in enumerate(eig)]
        for i, j in _match(ms, pred).items():
            assign[(cond, i)] = j
    return ModalLinks(rho, delta, assign, meas)


@dataclass
class CandidateModel:
    """What predicts a candidate's rows: its ``curves`` (one :class:`calib.gap.modal.ModalCurve` per
    direction, None where a direction does not reach the stick modes) and its runs (``time``: an
    :class:`calib.gap.fit.Emulator` per layout name over the layout's entries)."""

    candidate: object
    curves: list
    time: dict = field(default_factory=dict)

    @property
    def modal(self) -> bool:
        return any(c is not None for c in self.curves)


class Predictor:
    """Predicted values of one layout's rows (module docstring). ``entries`` ((condition, key),) of the
    layout; ``base`` (n,) the baseline's values (modal rows through the bias, others the replicate
    mean); ``links`` :class:`ModalLinks`; ``name`` the layout's name for the candidates' emulators;
    ``jacobian`` (n, q) of the calibrated parameters or None."""

    def __init__(self, name: str, entries, base: np.ndarray, links: ModalLinks, jacobian=None):
        self.name = name
        self.entries = tuple(entries)
        self.base = np.asarray(base, float)
        self.links = links
        self.J = jacobian
        self.modal_rows = []
        for r, (cond, key) in enumerate(self.entries):
            p = parse_modal(key)
            if p is not None:
                self.modal_rows.append((r, cond, p[1], p[0]))
        self.time_rows = np.array([r for r in range(len(self.entries)) if parse_modal(self.entries[r][1]) is None], int)

    def base_assignment(self, model: CandidateModel, k: int) -> dict:
        """{(condition, i): track} of direction ``k``: the baseline's assignment."""
        c = model.curves[k]
        return {(cond, i): c.null_tracks.get(j) for (cond, i), j in self.links.assign.items()}

    def proposed_assignments(self, model: CandidateModel, limit: int = 4) -> list:
        """Assignments {(condition, i): track} of a 1-direction modal candidate: the baseline's, then
        those the measured shapes propose at grid points (module docstring), at most ``limit``."""
        c = model.curves[0]
        out = [self.base_assignment(model, 0)]
        seen = {tuple(sorted(out[0].items(), key=str))}
        for u, _ in c.points[:: max(len(c.points) // 12, 1)]:
            s = math.exp(u) if c.log_grid else u
            modes = c.modes_near(s)
            if not modes:
                continue
            a = {}
            for cond, ms in self.links.measured.items():
                pred = []
                for t, f, z, sh in modes:
                    j = c.null_of(t)
                    pred.append((f * (self.links.ratio(cond, j) if j is not None else self.links.ratio(cond, -1)), sh))
                for i, m in _match(ms, pred).items():
                    a[(cond, i)] = modes[m][0]
            key = tuple(sorted(a.items(), key=str))
            if a and key not in seen:
                seen.add(key)
                out.append(a)
            if len(out) >= limit:
                break
        return out

    def values(self, model: CandidateModel, s, y=None, assignment=None) -> np.ndarray:
        """(n,) predicted values at ``s`` (p,) and ``y`` (q,)."""
        s = np.asarray(s, float)
        v = self.base.copy()
        curves = model.curves
        if any(c is not None for c in curves) and self.modal_rows:
            links = self.links
            for r, cond, i, kind in self.modal_rows:
                j0 = links.assign.get((cond, i))
                if len(curves) == 1 and assignment is not None:
                    t = assignment.get((cond, i))
                    if t is None:
                        continue
                    c = curves[0]
                    f, z = c.predict(t, s[0])
                    j = c.null_of(t)
                    if kind == "frequency":
                        v[r] = f * links.ratio(cond, j if j is not None else -1)
                    else:
                        v[r] = z + links.offset(cond, j if j is not None else -1)
                    continue
                if j0 is None:
                    continue
                # separable directions (two-direction candidates): each direction's change on the baseline mode
                ratio, shift = 1.0, 0.0
                for k, c in enumerate(curves):
                    if c is None or abs(s[k]) < 1e-300:
                        continue
                    t = c.null_tracks.get(j0)
                    if t is None:
                        ratio = math.nan
                        break
                    f, z = c.predict(t, s[k])
                    f0, z0 = c.predict(t, 0.0)
                    ratio *= f / f0
                    shift += z - z0
                if kind == "frequency":
                    v[r] = v[r] * ratio
                else:
                    v[r] = v[r] + shift
        em = model.time.get(self.name)
        if em is not None and len(em.s) > 1 and self.time_rows.size:
            pred = em.predict(em.coefficients(), s)
            v[self.time_rows] = pred[self.time_rows]
        if y is not None and self.J is not None and len(y):
            v = v + self.J @ np.asarray(y, float)
        return v


def _z(layout, v: np.ndarray) -> np.ndarray:
    return layout.z({e: x for e, x in zip(layout.entries, v) if np.isfinite(x)})


@dataclass(frozen=True)
class FitResult:
    """A candidate's fit: s (p,), y (q,), sd_s (p,) posterior sd of s (Laplace), ln evidence, ln
    likelihood at the optimum (tau-marginal), ln Occam, tau (type-II at the optimum; {group: tau} on a
    grouped discrepancy), at_bound
    (per direction), the assignment used (1-direction modal candidates), z (n,) at the optimum."""

    s: np.ndarray
    y: np.ndarray
    sd_s: np.ndarray
    log_evidence: float
    log_likelihood: float
    log_occam: float
    tau: object
    at_bound: tuple
    assignment: dict | None
    z: np.ndarray


def _u_bounds(c, k: int, curve):
    lo, hi = c.s_bounds()[k]
    if c.one_sided(k):
        if curve is not None:
            return curve.u_null, math.log(hi), True
        s_lo = 0.0
        for ax in c.directions[k]:
            s_lo = max(s_lo, ax.lower / ax.step if ax.rule == "amount" else ax.step / ax.upper)
        return math.log(max(s_lo, hi * 1e-12)), math.log(hi), True
    return lo, hi, False


def _log_prior_k(c, k: int, uk: float, b) -> float:
    """ln prior density of grid coordinate ``uk`` of direction ``k``: uniform over the physical range of
    the parameter's internal coordinate x (ln v on a log scale), p(u) = |dx/du| / range."""
    ax = c.directions[k][0]
    sk = math.exp(uk) if b[2] else uk
    dxds = abs(ax.dx_ds(sk))
    return math.log(max(dxds * (sk if b[2] else 1.0), 1e-300)) - math.log(ax.internal_range())


def _limits(model: CandidateModel, k: int):
    """(lo, hi) in s of direction ``k`` where the candidate's predictions hold: the whole physical range
    with a modal curve, else the span of its runs (a response surface does not extrapolate)."""
    if k < len(model.curves) and model.curves[k] is not None:
        return None
    em = model.time.get("train")
    if em is None or len(em.s) < 2:
        return (0.0, 0.0)
    S = np.array(em.s)[:, k]
    return float(S.min()), float(S.max())


def fit(model: CandidateModel, pred: Predictor, layout, disc, cal_sigma=None, extra=None,
        start_s=None) -> FitResult:
    """Fit ``model`` on ``layout`` (module docstring). ``cal_sigma`` (q,) prior sd of the calibrated shifts;
    ``extra(s) -> float`` an additional ln-likelihood term (the stick-slip presence rows); ``start_s``
    extra starting points [(p,)] (e.g. a design's points). A direction without a modal curve is fitted
    within the span of the candidate's runs (:func:`_limits`); the prior stays the whole range's."""
    c = model.candidate
    p = c.n_directions
    q = 0 if cal_sigma is None or pred.J is None else len(cal_sigma)
    bounds = []
    for k in range(p):
        b = _u_bounds(c, k, model.curves[k] if k < len(model.curves) else None)
        lim = _limits(model, k)
        if lim is not None:
            lo_s, hi_s = lim
            if b[2]:
                lo_u = b[0] if lo_s <= 0 else max(b[0], math.log(lo_s))
                hi_u = b[0] if hi_s <= 0 else min(b[1], math.log(hi_s))
                b = (lo_u, max(hi_u, lo_u), True)
            else:
                b = (max(b[0], lo_s), min(b[1], hi_s), False)
        bounds.append(b)
    assignments = pred.proposed_assignments(model) if (p == 1 and model.curves and model.curves[0] is not None) \
        else [None]

    def s_of(u):
        return np.array([math.exp(uk) if b[2] else uk for uk, b in zip(u, bounds)])

    def log_prior(u):
        return sum(_log_prior_k(c, k, uk, b) for k, (uk, b) in enumerate(zip(u, bounds)))

    def objective(theta, a):
        u, y = theta[:p], theta[p:]
        s = s_of(u)
        z = _z(layout, pred.values(model, s, y, a))
        val = disc.log_marginal(z) + log_prior(u)
        if q:
            val += -0.5 * float(np.sum((y / cal_sigma) ** 2))
        if extra is not None:
            val += extra(s)
        return val

    # starting grid: the curve's points (1 direction) or a product grid, plus given starts
    grids = []
    for k, b in enumerate(bounds):
        cur = model.curves[k] if k < len(model.curves) else None
        if cur is not None and p == 1:
            g = sorted({u for u, _ in cur.points} | {b[0], b[1]})
        else:
            g = list(np.linspace(b[0], b[1], 13 if p == 1 else 9))
        grids.append(np.array(g))
    starts = np.array(np.meshgrid(*grids)).reshape(p, -1).T
    if start_s is not None:
        for s0 in start_s:
            starts = np.vstack([starts, [math.log(max(x, 1e-300)) if b[2] else x for x, b in zip(s0, bounds)]])
    best = None
    for a in assignments:
        vals = [objective(np.r_[u, np.zeros(q)], a) for u in starts]
        i = int(np.argmax(vals))
        theta0 = np.r_[starts[i], np.zeros(q)]
        bnds = [(b[0], b[1]) for b in bounds] + [(None, None)] * q
        res = optimize.minimize(lambda th: -objective(th, a), theta0, method="L-BFGS-B", bounds=bnds)
        theta = res.x if -res.fun >= vals[i] else theta0
        val = objective(theta, a)
        if best is None or val > best[0]:
            best = (val, theta, a)
    val, theta, a = best
    # Laplace: the Hessian of -objective in (u, y), central differences, over the free dimensions (a
    # direction without runs or curve is fixed at the null: neither reward nor penalty)
    span = np.array([b[1] - b[0] for b in bounds] + [1.0] * q)
    free = np.flatnonzero(span > 1e-9)
    h = 1e-3 * np.maximum(span, 1e-6)
    lo = np.array([b[0] for b in bounds] + [-np.inf] * q)
    hi = np.array([b[1] for b in bounds] + [np.inf] * q)
    at_bound = tuple(bool(span[k] > 1e-9 and (theta[k] - lo[k] < 2 * h[k] or hi[k] - theta[k] < 2 * h[k]))
                     for k in range(p))
    th = theta.copy()
    for k in free:
        th[k] = min(max(th[k], lo[k] + 2 * h[k]), hi[k] - 2 * h[k])

    def f(t):
        return -objective(t, a)

    d = free.size
    H = np.zeros((d, d))
    f0 = f(th)
    for ii, i in enumerate(free):
        for jj in range(ii, d):
            j = free[jj]
            if i == j:
                e = np.zeros(th.size)
                e[i] = h[i]
                H[ii, ii] = (f(th + e) - 2 * f0 + f(th - e)) / h[i] ** 2
            else:
                ei, ej = np.zeros(th.size), np.zeros(th.size)
                ei[i], ej[j] = h[i], h[j]
                H[ii, jj] = H[jj, ii] = (f(th + ei + ej) - f(th + ei - ej) - f(th - ei + ej) + f(th - ei - ej)) / (
                    4 * h[i] * h[j])
    # a direction the data leave flat over its range (less than 1 nat from end to end) integrates its prior
    # to 1: neither reward nor penalty, like a fixed one
    keep = [ii for ii, i in enumerate(free) if i >= p or H[ii, ii] * span[i] ** 2 > 1.0]
    flat_u = [int(free[ii]) for ii in range(d) if ii not in keep]
    H = H[np.ix_(keep, keep)]
    fixed_u = [k for k in range(p) if k not in set(free)] + flat_u
    prior_part = log_prior(theta[:p]) + (-0.5 * float(np.sum((theta[p:] / cal_sigma) ** 2)) - float(
        np.sum(np.log(np.sqrt(2 * math.pi) * cal_sigma))) if q else 0.0)
    like = val - log_prior(theta[:p]) - (-0.5 * float(np.sum((theta[p:] / cal_sigma) ** 2)) if q else 0.0)
    if fixed_u:    # a fixed or flat direction's prior density is not an Occam factor
        prior_part -= sum(_log_prior_k(c, k, theta[k], bounds[k]) for k in fixed_u)
    kept = [int(free[ii]) for ii in keep]
    log_ev, occam = LK.laplace_evidence(like, prior_part, H, tuple(at_bound[k] if k < p else False for k in kept))
    free, d = np.array(kept, int), len(kept)
    # posterior sd of s from that of u
    sd_u = np.full(p, np.inf)
    try:
        cov = np.linalg.inv(H + 1e-12 * np.eye(d)) if d else np.zeros((0, 0))
        for ii, i in enumerate(free):
            if i < p:
                sd_u[i] = math.sqrt(max(cov[ii, ii], 0.0)) if H[ii, ii] > 0 else np.inf
    except np.linalg.LinAlgError:
        pass
    s = s_of(theta[:p])
    sd_s = np.array([s[k] * sd_u[k] if bounds[k][2] else sd_u[k] for k in range(p)])
    z = _z(layout, pred.values(model, s, theta[p:], a))
    return FitResult(s, theta[p:].copy(), sd_s, float(log_ev), float(like), float(occam), disc.tau_hat(z), at_bound,
                     a, z)


def interval_95(c, s: np.ndarray, sd_s: np.ndarray, log_grid: tuple) -> dict:
    """{path: [lo, hi]} SI, the 95 % interval of each fitted parameter from the Laplace posterior,
    symmetric in the grid coordinate (ln s for an amount or compliance, s otherwise), inside the bounds."""
    lo_s, hi_s = np.array(s, float), np.array(s, float)
    for k in range(len(s)):
        if not np.isfinite(sd_s[k]):
            lo_b, hi_b = c.s_bounds()[k]
            lo_s[k], hi_s[k] = lo_b, hi_b
        elif log_grid[k] and s[k] > 0:
            w = 1.96 * sd_s[k] / s[k]
            lo_s[k], hi_s[k] = s[k] * math.exp(-w), s[k] * math.exp(w)
        else:
            lo_s[k], hi_s[k] = s[k] - 1.96 * sd_s[k], s[k] + 1.96 * sd_s[k]
        lo_b, hi_b = c.s_bounds()[k]
        lo_s[k], hi_s[k] = max(lo_s[k], lo_b), min(hi_s[k], hi_b)
    a, b = c.parameters_at(lo_s), c.parameters_at(hi_s)
    return {k: sorted([a[k], b[k]]) for k in a}


def time_emulator(p: int, base_values: np.ndarray, weight: float) -> Emulator:
    """A response surface with the baseline's values at s = 0 (``weight`` runs)."""
    em = Emulator(p)
    em.add(np.zeros(p), base_values, weight=weight)
    return em


def shape_mac(a, b) -> float:
    return mac(a, b)


__all__ = ["CandidateModel", "FitResult", "MATCH_RATIO", "MIN_MAC", "ModalLinks", "Predictor", "fit", "interval_95",
           "modal_links", "parse_modal", "time_emulator"]


def null_evidence(pred: Predictor, layout, disc, cal_sigma=None) -> tuple[float, np.ndarray]:
    """(ln evidence, y*) of the baseline itself: with calibrated parameters (``cal_sigma``) their shifts
    are marginalized as every candidate's are (Laplace with the same prior), so a candidate is not
    credited with what the calibrated parameters alone would do."""
    base = pred.base
    if cal_sigma is None or pred.J is None or not len(cal_sigma):
        return disc.log_marginal(_z(layout, base)), np.zeros(0)
    q = len(cal_sigma)

    def objective(y):
        return disc.log_marginal(_z(layout, base + pred.J @ y)) - 0.5 * float(np.sum((y / cal_sigma) ** 2))

    res = optimize.minimize(lambda y: -objective(y), np.zeros(q), method="L-BFGS-B")
    y = res.x if -res.fun >= objective(np.zeros(q)) else np.zeros(q)
    h = 1e-3
    H = np.zeros((q, q))
    f0 = -objective(y)
    for i in range(q):
        for j in range(i, q):
            ei, ej = np.zeros(q), np.zeros(q)
            ei[i], ej[j] = h, h
            if i == j:
                H[i, i] = (-objective(y + ei) - 2 * f0 - objective(y - ei)) / h ** 2
            else:
                H[i, j] = H[j, i] = (-objective(y + ei + ej) + objective(y + ei - ej) + objective(y - ei + ej)
                                     - objective(y - ei - ej)) / (4 * h * h)
    like = objective(y) + 0.5 * float(np.sum((y / cal_sigma) ** 2))
    prior = -0.5 * float(np.sum((y / cal_sigma) ** 2)) - float(np.sum(np.log(np.sqrt(2 * math.pi) * cal_sigma)))
    log_ev, _ = LK.laplace_evidence(like, prior, H)
    return log_ev, y
