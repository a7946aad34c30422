"""Local sensitivity and identifiability at one parameter point (nominal, or a study's optimum).

- normalized sensitivity ``S_ij = (p_j / f_i) df_i/dp_j`` (the model's ``feature_jacobian`` hook where
  it has one, else central differences in the internal coordinates; on a log scale
  ``p df/dp = df/d(ln p)``);
- the weighted Jacobian ``J_ij = sqrt(w_i)/sigma_i * df_i/du_j`` of the normalized residuals (targets
  with weight > 0) and its singular values, condition number and numerical rank;
- null directions (right singular vectors with ``s_k < rank_tol * s_max``) and the parameters that
  load them: those the targets cannot determine;
- collinearity index of every parameter subset of size 2..3 (Brun et al. 2001:
  ``gamma_K = 1 / sqrt(min eig(S_K' S_K))``, columns scaled to unit length; above ~10-20 the subset
  is practically not identifiable);
- linearized 95 % confidence intervals from ``(J'J)^+`` (log parameters: ``p exp(+-1.96 sigma_u)``);
  infinite along null directions.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from calib.problem.objective import Problem, evaluate_point
from core.errors import EvaluationFailure

Z95 = 1.959963984540054
RANK_TOL = 1e-6      # singular values below RANK_TOL * the largest span the null space
NEGLIGIBLE_SD = 0.1   # a parameter that moves no fitted target by this much over its whole range changes none


@dataclass(frozen=True)
class LocalResult:
    """paths (n_p,), targets (n_t,); sensitivity (n_t, n_p) -; weighted_jacobian (n_fit, n_p) per
    internal unit; singular_values (min(n_fit, n_p),); null_directions: list of {path: loading};
    ci_low/ci_high (n_p,) SI; collinearity: list of (paths, gamma) sorted high to low; methods: {target:
    how its derivatives were obtained (the model's hook, or central differences)}; scales (n_p,) "lin" |
    "log" and internal_ranges (n_p,): upper - lower bound in internal units (ln p on a log scale)."""

    at: str
    paths: tuple
    values: dict
    targets: tuple
    features: dict
    sensitivity: np.ndarray
    weighted_jacobian: np.ndarray
    singular_values: np.ndarray
    condition_number: float
    rank: int
    null_directions: list
    undetermined: tuple
    collinearity: list
    ci_low: np.ndarray
    ci_high: np.ndarray
    methods: dict = field(default_factory=dict)
    scales: tuple = ()
    internal_ranges: tuple = ()

    def to_dict(self) -> dict:
        return {"method": "local", "at": self.at, "parameters": list(self.paths), "values_si": self.values,
                "targets": list(self.targets), "features_si": self.features,
                "normalized_sensitivity": self.sensitivity.tolist(),
                "singular_values": self.singular_values.tolist(), "condition_number": self.condition_number,
                "rank": self.rank, "null_directions": self.null_directions, "undetermined": list(self.undetermined),
                "collinearity": [{"parameters": list(k), "gamma": g} for k, g in self.collinearity],
                "ci95_low_si": self.ci_low.tolist(), "ci95_high_si": self.ci_high.tolist(),
                "derivatives": self.methods}


    def ranking(self) -> list[tuple[str, float]]:
        """Free parameters by influence on the fitted targets, strongest first: (path, |J column|), the
        change of the normalized residuals (in uncertainties) per internal unit (per e-fold on a log scale)."""
        influence = np.linalg.norm(self.weighted_jacobian, axis=0)
        return sorted(zip(self.paths, influence.tolist()), key=lambda kv: -kv[1])

    def reach_sd(self) -> dict:
        """{path: how far the fitted targets move (norm of the normalized residuals, in standard deviations)
        when the parameter alone crosses its whole range}, to first order: |J column| * range."""
        col = np.linalg.norm(self.weighted_jacobian, axis=0) if self.weighted_jacobian.size else np.zeros(len(self.paths))
        ranges = self.internal_ranges or (1.0,) * len(self.paths)
        return {p: float(c * r) for p, c, r in zip(self.paths, col, ranges)}

    def null_statements(self, negligible_sd: float = NEGLIGIBLE_SD, lead_percent: float = 10.0) -> list[str]:
        """Each null direction in words, in percent changes of the parameters (to first order): which
        parameters can move together without changing a fitted target.

        A direction that loads one parameter alone says it "does not change any fitted target" only when
        that parameter moves the targets by less than ``negligible_sd`` over its whole range
        (:meth:`reach_sd`); otherwise the parameter does move them, and the statement names the small
        changes of the others that undo it (so it never contradicts a list of parameters that would help
        a target). The largest change is scaled to ``lead_percent``."""
        reach = self.reach_sd()
        idle = [p for p in self.paths if reach[p] < negligible_sd]
        out = [f"{p} does not change any fitted target (less than {negligible_sd:g} sd over its whole range): the "
               "targets cannot determine it." for p in idle]
        # the null directions among the parameters that do move the targets (the idle ones would mix into
        # any basis of the null space and hide what trades against what)
        keep = [j for j, p in enumerate(self.paths) if p not in idle]
        J = self.weighted_jacobian[:, keep]
        if not keep or not J.size:
            return out
        _, sv, Vt = np.linalg.svd(J, full_matrices=True)
        smax = float(np.linalg.svd(self.weighted_jacobian, compute_uv=False)[0]) if self.weighted_jacobian.size else 0.0
        rank = int(np.sum(sv > RANK_TOL * smax)) if smax > 0 else 0
        for row in Vt[rank:]:
            d = {self.paths[j]: float(v) for j, v in zip(keep, row) if abs(v) > 1e-3}
            ranked = sorted(d.items(), key=lambda kv: -abs(kv[1]))
            big = [(p, v) for p, v in ranked if abs(v) >= 0.1] or ranked[:1]
            lead = big[0][0]
            moves = self._percent_moves(ranked if len(big) == 1 else big, lead_percent)
            if len(big) == 1:
                head, *rest = moves
                out.append(f"{lead} moves the fitted targets (up to {reach[lead]:.2g} sd over its range), but small "
                           f"changes of others undo it: {head} with {', '.join(rest)} changes no fitted target (to first "
                           "order): the targets cannot determine it.")
            else:
                out.append(f"{', '.join(moves[:-1])} and {moves[-1]} together change no fitted target (to first "
                           "order): the targets cannot tell these apart.")
        return out

    def _percent_moves(self, loads, lead_percent: float, smallest: float = 0.05) -> list[str]:
        """``["bushing.B3.k.y +10 %", "bushing.B1.k.y -0.44 %", ...]``: a null direction (path, loading) as
        first-order percent changes, the largest ``lead_percent``; changes below ``smallest`` % are left out."""
        scales = dict(zip(self.paths, self.scales or ("log",) * len(self.paths)))
        def percent(p, v):   # per unit loading: ln p moves by v (log), p moves by v (lin)
            return 100.0 * v if scales[p] == "log" else 100.0 * v / abs(self.values[p]) if self.values[p] else 0.0
        raw = [(p, percent(p, v)) for p, v in loads]
        top = max(abs(x) for _, x in raw) or 1.0
        shown = [(p, lead_percent * x / top) for p, x in raw]
        return [f"{p} {x:+.2g} %" for p, x in shown if abs(x) >= smallest]


def _features(problem: Problem, x, progress=None) -> np.ndarray:
    ev = evaluate_point(problem, x)
    if progress is not None:
        progress.step()
    if not ev.ok:
        raise EvaluationFailure(f"sensitivity at {problem.space.with_values(x)}: {ev.failure}")
    return np.array([ev.features[f] for f in problem.targets.features])


def analyze(problem: Problem, x=None, step: float = 1e-5, rank_tol: float = RANK_TOL, at: str = "nominal",
            null_loading: float = 0.3, progress=None) -> LocalResult:
    """Local analysis at internal ``x`` (n_free,) (default: nominal); ``progress``: a
    :class:`calib.common.progress.Progress` told of each evaluation.

    Derivatives from the model's ``feature_jacobian`` hook where it gives them (``methods`` says how),
    central differences of the model (step ``step * max(1, |x_j|)``) for the rest."""
    space = problem.space
    x = space.as_vector(space.nominal()) if x is None else np.asarray(x, dtype=float)
    n = len(x)
    D, methods = _hook_derivatives(problem, x)   # df/du, NaN where the hook gave nothing
    if progress is not None:
        progress.stage(f"local sensitivity at {at}", 1 + 2 * int(np.isnan(D).any(axis=0).sum()))
    f0 = _features(problem, x, progress)
    for j in range(n):
        if not np.any(np.isnan(D[:, j])):
            continue
        h = step * max(1.0, abs(x[j]))
        e = np.zeros(n)
        e[j] = h
        fd = (_features(problem, x + e, progress) - _features(problem, x - e, progress)) / (2 * h)
        D[:, j] = np.where(np.isnan(D[:, j]), fd, D[:, j])
    for name, f in zip(problem.targets.names, problem.targets.features):
        methods.setdefault(name, f"central differences of the model (step {step:g} in internal units)")
    values = space.with_values(x)
    S = np.zeros_like(D)
    for j, p in enumerate(space.parameters):
        scale = 1.0 if p.scale == "log" else values[p.path]
        S[:, j] = D[:, j] * scale / np.where(f0 != 0, f0, np.nan)
    t = problem.targets
    fit = np.array([w > 0 for w in t.weights])
    W = np.array([math.sqrt(w) / s for w, s in zip(t.weights, t.sigmas)])
    J = (W[:, None] * D)[fit]
    _, sv, Vt = np.linalg.svd(J, full_matrices=True)
    smax = sv[0] if sv.size else 0.0
    rank = int(np.sum(sv > rank_tol * smax)) if smax > 0 else 0
    cond = float(sv[0] / sv[-1]) if sv.size == n and sv[-1] > 0 else math.inf
    null = Vt[rank:]
    null_dirs = [{p: float(v) for p, v in zip(space.paths, row) if abs(v) > 1e-3} for row in null]
    undetermined = tuple(p for j, p in enumerate(space.paths) if null.size and np.max(np.abs(null[:, j])) > null_loading)
    cov = np.linalg.pinv(J.T @ J, rcond=rank_tol ** 2)
    std = np.sqrt(np.clip(np.diag(cov), 0, None))
    std[[p in undetermined for p in space.paths]] = math.inf
    lo, hi = np.zeros(n), np.zeros(n)
    for j, p in enumerate(space.parameters):
        v = values[p.path]
        if p.scale == "log":
            lo[j], hi[j] = v * math.exp(-Z95 * std[j]), v * math.exp(Z95 * std[j]) if math.isfinite(std[j]) else math.inf
        else:
            lo[j], hi[j] = v - Z95 * std[j], v + Z95 * std[j]
    bounds_lo, bounds_hi = space.bounds()
    return LocalResult(at, space.paths, values, t.names, dict(zip(t.names, f0.tolist())), S, J, sv, cond, rank,
                       null_dirs, undetermined, collinearity(S[fit], space.paths), lo, hi, methods,
                       tuple(p.scale for p in space.parameters), tuple((bounds_hi - bounds_lo).tolist()))


def _hook_derivatives(problem: Problem, x) -> tuple[np.ndarray, dict]:
    """(df/du (n_targets, n_free) with NaN where the model's hook gave nothing, {target: how})."""
    from calib.problem.objective import parameter_directions

    space, t = problem.space, problem.targets
    D = np.full((len(t.features), len(x)), np.nan)
    hook = getattr(problem.model, "feature_jacobian", None)
    if hook is None:
        return D, {}
    try:
        got = hook(space.with_values(x), parameter_directions(space, x), tuple(dict.fromkeys(t.features)))
    except EvaluationFailure:
        return D, {}
    methods = {}
    for i, (name, f) in enumerate(zip(t.names, t.features)):
        if f in got.derivatives:
            D[i] = [got.derivatives[f].get(p, np.nan) for p in space.paths]
            methods[name] = got.methods.get(f, "model hook")
    return D, methods


def collinearity(S: np.ndarray, paths, max_size: int = 3) -> list:
    """Collinearity index of every subset of 2..max_size columns of ``S`` (n_fit, n_p), sorted descending."""
    norms = np.linalg.norm(S, axis=0)
    out = []
    for k in range(2, min(max_size, S.shape[1]) + 1):
        for idx in itertools.combinations(range(S.shape[1]), k):
            if np.any(norms[list(idx)] == 0):
                out.append((tuple(paths[i] for i in idx), math.inf))
                continue
            Sk = S[:, idx] / norms[list(idx)]
            lam = np.linalg.eigvalsh(Sk.T @ Sk)[0]
            out.append((tuple(paths[i] for i in idx), float(1 / math.sqrt(lam)) if lam > 1e-300 else math.inf))
    return sorted(out, key=lambda kv: -kv[1])
