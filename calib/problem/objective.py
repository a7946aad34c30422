"""The calibration objective: residuals normalized by the targets' uncertainties, and their scalarization.

``r_i = sqrt(w_i) * (f_i(p) - y_i) / s_i`` for every target (weight ``w_i``). ``s_i`` is the target's
uncertainty ``sigma_i``, or, for a feature that comes with its own uncertainty ``u_i`` (a model's
``feature_uncertainties``, e.g. the stick-slip rate of an irregular run),
``s_i = sqrt(sigma_i^2 + u_i^2)``, and such a feature pays for its vagueness with a charge residual
``c_i = sqrt(w_i ln(s_i^2 / sigma_i^2))``: ``r_i^2 + c_i^2`` is the Gaussian negative log-likelihood
relative to a certain feature, so an uncertain feature never scores better than a certain one
where that one meets its target (|d| <= sigma), and never better than ``1 + ln(d^2 / sigma^2)``
(> 1) where it misses: uncertainty never turns a miss into a fit. (``u_i = 0``: the plain residual,
no charge.) Plus, when the study asks for a minimum-change solution, one prior residual per free
parameter ``sqrt(lambda) * (u_j - u_j,nominal) / s_j`` (``u`` the internal coordinate, ``ln p`` on a
log scale; ``s_j`` the prior width: ``ln(1 + relative_sigma)`` on log, ``relative_sigma*|nominal|`` on
lin). The scalar cost is ``sum r^2 + sum c^2 + prior`` (chi-square); with groups (Pareto mode), one
sum per group of target residuals and charges.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from calib.problem.model import CalibrationModel
from calib.problem.parameters import ParameterSpace
from calib.problem.targets import BoundTargets
from core.errors import CalibError, EvaluationFailure

# Residual given to least-squares methods for a failed evaluation (per target): large against any
# normalized residual of a sane point, finite so trust-region steps shrink instead of crashing.
FAILURE_RESIDUAL = 1.0e3


@dataclass(frozen=True)
class Prior:
    """Regularization toward nominal: ``weight`` lambda (0 = off) and the relative prior width."""

    weight: float = 0.0
    relative_sigma: float = 0.5


@dataclass(frozen=True)
class Problem:
    """What a calibration solves: a model, its free parameters, bound targets and a prior."""

    model: CalibrationModel
    space: ParameterSpace
    targets: BoundTargets
    prior: Prior = field(default_factory=Prior)

    @property
    def n_residuals(self) -> int:
        """Targets, then the prior (if on), then one charge per target whose feature has its own uncertainty."""
        n = len(self.targets.names)
        return n + (len(self.space) if self.prior.weight > 0 else 0) + len(uncertain_targets(self))


def uncertain_targets(problem: "Problem") -> list[int]:
    """Indices of the targets whose feature comes with its own uncertainty (the model's
    ``feature_uncertainties``)."""
    own = getattr(problem.model, "feature_uncertainties", {}) or {}
    return [i for i, f in enumerate(problem.targets.features) if f in own]


@dataclass(frozen=True)
class Evaluation:
    """One model evaluation at internal vector ``x`` (n_free,).

    ``features`` in SI (feature units; with a feature's own uncertainty, e.g.
    ``stick_slip_frequency_uncertainty``, when the model gives one); ``residuals`` (n_targets,) -
    (:func:`target_residuals`: against the combined uncertainty where a feature has one);
    ``prior_residuals`` (n_free,) or empty; ``cost`` = sum of squares of both plus the charges of
    uncertain features (recomputed from ``features`` where needed); ``group_costs`` per target group.
    On failure ``failure`` holds the reason and the numbers are NaN.
    """

    x: tuple
    values: dict
    features: dict
    residuals: tuple
    prior_residuals: tuple
    cost: float
    group_costs: dict
    failure: str | None = None

    @property
    def ok(self) -> bool:
        return self.failure is None


def prior_widths(problem: Problem) -> np.ndarray:
    """(n_free,) prior widths s_j in internal units (module docstring)."""
    rel = problem.prior.relative_sigma
    return np.array([math.log1p(rel) if p.scale == "log" else rel * (abs(p.nominal) or (p.upper - p.lower))
                     for p in problem.space.parameters])


def prior_residuals(problem: Problem, x) -> np.ndarray:
    """(n_free,) prior residuals at internal ``x`` (empty when the prior is off)."""
    if problem.prior.weight <= 0:
        return np.zeros(0)
    nominal = np.array([p.to_internal(p.nominal) for p in problem.space.parameters])
    return math.sqrt(problem.prior.weight) * (np.asarray(x, dtype=float) - nominal) / prior_widths(problem)


def target_residuals(problem: Problem, features: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(residuals (n_targets,) -, effective uncertainties s (n_targets,) in the features' units, charges
    (n_uncertain,) -) of ``features`` against the problem's targets (module docstring: a feature's own
    uncertainty, named in the model's ``feature_uncertainties``, is combined with the target's)."""
    t = problem.targets
    own = getattr(problem.model, "feature_uncertainties", {}) or {}
    r, s_eff, charges = [], [], []
    for f, y, s, w in zip(t.features, t.values, t.sigmas, t.weights):
        u = float(features.get(own[f], 0.0)) if f in own else 0.0
        s_i = math.hypot(s, u) if u > 0 else s
        r.append(math.sqrt(w) * (features[f] - y) / s_i)
        s_eff.append(s_i)
        if f in own:
            charges.append(math.sqrt(w * math.log((s_i / s) ** 2)))
    return np.array(r), np.array(s_eff), np.array(charges)


def evaluate_point(problem: Problem, x) -> Evaluation:
    """Evaluate the model at internal ``x``; an :class:`EvaluationFailure` becomes a failed record."""
    x = np.asarray(x, dtype=float)
    values = problem.space.with_values(x)
    try:
        features = problem.model.evaluate(values)
        missing = [f for f in problem.targets.features if f not in features or not math.isfinite(features[f])]
        if missing:
            raise EvaluationFailure(f"feature(s) {missing} not computed or not finite")
    except EvaluationFailure as exc:
        nan = tuple([math.nan] * len(problem.targets.names))
        return Evaluation(tuple(x), values, {}, nan, (), math.nan, {}, failure=exc.reason)
    except CalibError:
        raise
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:  # numerical breakdown is data
        nan = tuple([math.nan] * len(problem.targets.names))
        return Evaluation(tuple(x), values, {}, nan, (), math.nan, {}, failure=f"{type(exc).__name__}: {exc}")
    t = problem.targets
    r, _, charges = target_residuals(problem, features)
    pr = prior_residuals(problem, x)
    groups = {}
    for g, ri in zip(t.groups, r):
        groups[g] = groups.get(g, 0.0) + float(ri * ri)
    for i, c in zip(uncertain_targets(problem), charges):
        groups[t.groups[i]] += float(c * c)
    cost = float(r @ r + pr @ pr + charges @ charges)
    return Evaluation(tuple(x), values, {k: float(v) for k, v in features.items()}, tuple(r.tolist()),
                      tuple(pr.tolist()), cost, groups)


def residual_vector(evaluation: Evaluation, problem: Problem) -> np.ndarray:
    """(n_residuals,) residuals for least squares (targets, prior, charges); a failed evaluation gives
    FAILURE_RESIDUAL entries."""
    if not evaluation.ok:
        return np.full(problem.n_residuals, FAILURE_RESIDUAL)
    charges = target_residuals(problem, evaluation.features)[2] if uncertain_targets(problem) else np.zeros(0)
    return np.concatenate((evaluation.residuals, evaluation.prior_residuals, charges))


@dataclass(frozen=True)
class ResidualJacobian:
    """d residual / d x at an internal point x: ``matrix`` (n_residuals, n_free) per internal unit
    (rows as :func:`residual_vector`: targets, then the prior); ``methods`` {feature: how its rows were
    obtained}; ``exact`` the target features whose rows are exact (the prior's rows always are)."""

    matrix: np.ndarray
    methods: dict
    exact: tuple


def parameter_directions(space: ParameterSpace, x) -> dict:
    """{free path: {path: d value / d x_j}} at internal ``x``: a free parameter and the paths tied to it,
    ``value`` per unit of ``ln value`` on a log scale, 1 per unit on lin."""
    values = space.with_values(x)
    out = {}
    for p in space.parameters:
        rate = values[p.path] if p.scale == "log" else 1.0
        out[p.path] = {p.path: rate, **{f: rate for f, leader in space.ties.items() if leader == p.path}}
    return out


def residual_jacobian(problem: Problem, x, evaluation: Evaluation | None = None,
                      fd_step: float = 1e-6) -> ResidualJacobian:
    """The residuals' Jacobian at internal ``x`` (n_free,) (``evaluation``: the evaluation at x, if at hand).

    Features the model differentiates itself (optional hook ``feature_jacobian(values, directions,
    features)`` returning a :class:`calib.problem.model.FeatureJacobian`) take its derivatives; the others
    forward differences of the model (step ``fd_step * max(1, |x_j|)`` in internal units, evaluations
    not stored, one per column that any feature misses), as does every feature if the hook fails. A
    difference that fails leaves its column 0 for that feature (said in ``methods``). A target's row
    is ``sqrt(w) / s * d f / d x`` with the effective uncertainty s held at its value at x, and the
    charges' rows are 0 (Gauss-Newton: the features' own uncertainties have no derivative); the
    prior's rows are exact (linear in x). ``exact``: the features whose every column the hook gave by a
    method it calls exact.
    """
    x = np.asarray(x, dtype=float)
    if evaluation is None:
        evaluation = evaluate_point(problem, x)
    space, t = problem.space, problem.targets
    values = space.with_values(x)
    wanted = tuple(dict.fromkeys(t.features))
    hook = getattr(problem.model, "feature_jacobian", None)
    n = len(x)
    derivs = {f: np.full(n, np.nan) for f in wanted}       # NaN: not (yet) known
    methods = {}
    if hook is not None:
        try:
            got = hook(values, parameter_directions(space, x), wanted)
            for f, cols in got.derivatives.items():
                if f in derivs:
                    derivs[f] = np.array([cols.get(p, np.nan) for p in space.paths], dtype=float)
            methods = {f: got.methods.get(f, "model hook") for f in got.derivatives if f in derivs}
        except EvaluationFailure as exc:
            methods = {f: f"model hook failed ({exc.reason})" for f in wanted}
    missing = {f: [j for j in range(n) if np.isnan(derivs[f][j])] for f in wanted}
    todo = sorted({j for cols in missing.values() for j in cols})
    failed = []
    for j in todo:           # forward differences of the model for what the hook did not give
        h = fd_step * max(1.0, abs(x[j]))
        e = np.zeros(n)
        e[j] = h
        ev = evaluate_point(problem, x + e)
        ok = ev.ok and evaluation.ok
        if not ok:
            failed.append(space.paths[j])
        for f in wanted:
            if j in missing[f]:
                derivs[f][j] = (ev.features[f] - evaluation.features[f]) / h if ok else 0.0
    fd = f"forward differences of the model (step {fd_step:g} in internal units)"
    for f in wanted:
        if f not in methods:
            methods[f] = fd
        elif missing[f]:
            methods[f] += f"; {fd} for {[space.paths[j] for j in missing[f]]}"
        gone = [p for p in failed if space.paths.index(p) in missing[f]]
        if gone:
            methods[f] += f"; columns {gone} left 0 (evaluation failed)"
    rows = [math.sqrt(w) / s * derivs[f] for f, s, w in zip(t.features, t.sigmas, t.weights)]
    if evaluation.ok and uncertain_targets(problem):   # the effective uncertainty at x
        _, s_eff, _ = target_residuals(problem, evaluation.features)
        rows = [math.sqrt(w) / s * derivs[f] for f, s, w in zip(t.features, s_eff, t.weights)]
    J = np.vstack(rows) if rows else np.zeros((0, n))
    if problem.prior.weight > 0:
        J = np.vstack([J, np.diag(math.sqrt(problem.prior.weight) / prior_widths(problem))])
    J = np.vstack([J, np.zeros((len(uncertain_targets(problem)), n))])
    exact = tuple(f for f in wanted if methods[f].startswith("exact:") and not missing[f])
    return ResidualJacobian(J, methods, exact)


def cache_key(x) -> tuple:
    """Key of the evaluation cache: the internal vector rounded to 12 significant digits."""
    return tuple(float(f"{v:.12g}") for v in np.asarray(x, dtype=float))
