"""The calibration objective: residuals normalized by the targets' uncertainties, and their scalarization.

``r_i = sqrt(w_i) * (f_i(p) - y_i) / sigma_i`` for every target (weight ``w_i``, uncertainty
``sigma_i``), plus, when the study asks for a minimum-change solution, one prior residual per free
parameter ``sqrt(lambda) * (u_j - u_j,nominal) / s_j`` (``u`` the internal coordinate, ``ln p`` on a
log scale; ``s_j`` the prior width: ``ln(1 + relative_sigma)`` on log, ``relative_sigma*|nominal|`` on
lin). The scalar cost is ``sum r^2`` (chi-square); with groups (Pareto mode), one sum per group of
target residuals.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from calib.models import CalibrationModel
from calib.parameters import ParameterSpace
from calib.targets import BoundTargets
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
        n = len(self.targets.names)
        return n + (len(self.space) if self.prior.weight > 0 else 0)


@dataclass(frozen=True)
class Evaluation:
    """One model evaluation at internal vector ``x`` (n_free,).

    ``features`` in SI (feature units); ``residuals`` (n_targets,) -; ``prior_residuals`` (n_free,) or
    empty; ``cost`` = sum of squares of both; ``group_costs`` per target group. On failure
    ``failure`` holds the reason and the numbers are NaN.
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


def prior_residuals(problem: Problem, x) -> np.ndarray:
    """(n_free,) prior residuals at internal ``x`` (empty when the prior is off)."""
    if problem.prior.weight <= 0:
        return np.zeros(0)
    scale = math.sqrt(problem.prior.weight)
    out = []
    for p, xi in zip(problem.space.parameters, x):
        if p.scale == "log":
            width = math.log1p(problem.prior.relative_sigma)
        else:
            width = problem.prior.relative_sigma * (abs(p.nominal) or (p.upper - p.lower))
        out.append(scale * (xi - p.to_internal(p.nominal)) / width)
    return np.array(out)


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
    r = np.array([math.sqrt(w) * (features[f] - y) / s
                  for f, y, s, w in zip(t.features, t.values, t.sigmas, t.weights)])
    pr = prior_residuals(problem, x)
    groups = {}
    for g, ri in zip(t.groups, r):
        groups[g] = groups.get(g, 0.0) + float(ri * ri)
    cost = float(r @ r + pr @ pr)
    return Evaluation(tuple(x), values, {k: float(v) for k, v in features.items()}, tuple(r.tolist()),
                      tuple(pr.tolist()), cost, groups)


def residual_vector(evaluation: Evaluation, problem: Problem) -> np.ndarray:
    """(n_residuals,) residuals for least squares; a failed evaluation gives FAILURE_RESIDUAL entries."""
    if not evaluation.ok:
        return np.full(problem.n_residuals, FAILURE_RESIDUAL)
    return np.concatenate((evaluation.residuals, evaluation.prior_residuals))


def cache_key(x) -> tuple:
    """Key of the evaluation cache: the internal vector rounded to 12 significant digits."""
    return tuple(float(f"{v:.12g}") for v in np.asarray(x, dtype=float))
