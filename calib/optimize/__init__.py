"""The optimizers: strategies that know only the problem and a recorder (explicit registry :data:`METHODS`).

A strategy is ``runner(problem, recorder, settings, seed, workers)``; what it may ask of the
recorder is :mod:`calib.optimize.protocol`. The recorder that stores every evaluation in a study, and
``calibrate(problem, method, study=..., budget=...)``, live in :mod:`calib.study.calibrate`; nothing
here imports the study package.

Methods:

- ``least_squares``: scipy trust-region reflective on the residual vector, bounds, log parameters in
  ln-coordinates, multi-start (nominal first, then a seeded Latin hypercube);
- ``optuna-tpe``, ``optuna-cmaes``, ``optuna-random``: Optuna samplers on the chi-square cost;
- ``optuna-gp``: Optuna's GP sampler (needs ``torch``; refused with a clear message without it);
- ``gp``: Gaussian-process expected improvement with scikit-learn (no torch needed);
- ``optuna-nsga2``: NSGA-II on one objective per target group (Pareto front, e.g. modes vs stick-slip);
- ``casadi``: IPOPT on the residuals the model expresses symbolically, exact derivatives.

Non-convergence, an exhausted budget or Ctrl-C are data in :class:`CalibrationResult` (``status``),
not exceptions. With a prior (``problem.prior.weight > 0``) the answer is the minimum-change solution
toward nominal, and ``result.regularization`` says so.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import optuna

from calib.common.limits import MAX_EVALUATIONS, MAX_EVALUATIONS_WHY
from calib.optimize.protocol import StopRequested
from calib.problem.objective import Evaluation, Problem
from core.errors import InputError


POPULATION_HINT = "use a population method (optuna-tpe, optuna-cmaes, optuna-nsga2, optuna-random) for many workers"
INTERRUPTED = "stopped by Ctrl-C; resume continues from the stored trials"


@dataclass(frozen=True)
class CalibrationResult:
    """Same fields for every method.

    best_values : {path: SI} every path (free and tied); best_x : (n_free,) internal coordinates;
    best_features : {feature: SI}; best_residuals : (n_targets,) -; pareto_front : list of
    {"values": {path: SI}, "group_costs": {group: chi2}} (empty unless NSGA-II); jacobian : how a
    gradient-based method got its Jacobian (least_squares: the model's hook, which targets' rows were
    exact; or scipy's differences), empty for the others.
    """

    method: str
    status: str
    message: str
    best_values: dict
    best_x: tuple
    best_cost: float
    best_features: dict
    best_residuals: tuple
    n_evaluations_run: int
    n_evaluations_total: int
    n_failed_total: int
    regularization: str
    pareto_front: list = field(default_factory=list)
    jacobian: dict = field(default_factory=dict)


def _least_squares(problem, recorder, settings, seed, workers):
    from calib.optimize.scipy_ls import run

    return run(problem, recorder, settings, seed)


def _optuna(kind):
    def runner(problem, recorder, settings, seed, workers):
        from calib.optimize.optuna_methods import run

        return run(kind, problem, recorder, settings, seed, workers)
    return runner


def _gp(problem, recorder, settings, seed, workers):
    from calib.optimize.gp_bayes import run

    return run(problem, recorder, settings, seed)


def _casadi(problem, recorder, settings, seed, workers):
    from calib.optimize.casadi_ipopt import run

    return run(problem, recorder, settings, seed)


@dataclass(frozen=True)
class Method:
    """One entry of :data:`METHODS`.

    runner : ``runner(problem, recorder, settings, seed, workers) -> (status, message)`` or
        ``(status, message, details)`` with details ``{"jacobian": {...}}``
    settings : the setting names the method accepts (``[optimizer] settings``)
    pareto : one objective per target group (a Pareto front) instead of one chi-square cost
    """

    runner: Callable
    settings: frozenset
    pareto: bool = False


METHODS = {
    "least_squares": Method(_least_squares, frozenset({"multi_start", "ftol", "xtol", "gtol", "diff_step"})),
    "optuna-tpe": Method(_optuna("tpe"), frozenset({"n_startup_trials", "multivariate"})),
    "optuna-cmaes": Method(_optuna("cmaes"), frozenset({"n_startup_trials", "sigma0", "popsize"})),
    "optuna-random": Method(_optuna("random"), frozenset()),
    "optuna-gp": Method(_optuna("gp"), frozenset({"n_startup_trials"})),
    "gp": Method(_gp, frozenset({"n_startup_trials", "n_candidates"})),
    "optuna-nsga2": Method(_optuna("nsga2"), frozenset({"population_size", "mutation_prob", "crossover_prob"}),
                           pareto=True),
    "casadi": Method(_casadi, frozenset({"tol", "max_iter"})),
}


def is_pareto(method: str) -> bool:
    """True for a method with one objective per target group (a Pareto front)."""
    return METHODS[method].pareto


def check_settings(method: str, settings: dict, problem: Problem) -> None:
    """Reject unknown settings and methods this problem cannot use (before anything is stored)."""
    if method not in METHODS:
        raise InputError("optimizer.method", f"must be one of {sorted(METHODS)}", method, "choose a registered method")
    allowed = METHODS[method].settings
    unknown = sorted(set(settings) - allowed)
    if unknown:
        raise InputError(f"optimizer.settings for {method}", f"allowed keys are {sorted(allowed)}", unknown,
                         "remove or rename the setting")
    for key, value in settings.items():
        if isinstance(value, bool) and key != "multivariate":
            raise InputError(f"optimizer.settings.{key}", "must be a number", value, "give a number")
        if key in {"multi_start", "n_startup_trials", "popsize", "population_size", "max_iter", "n_candidates"} and (
                not isinstance(value, int) or value < 1 and key != "n_startup_trials" or value < 0):
            raise InputError(f"optimizer.settings.{key}", "must be a positive integer", value, f"write {key} = 4")
        if isinstance(value, int) and value > MAX_EVALUATIONS:
            raise InputError(f"optimizer.settings.{key}", f"must be <= {MAX_EVALUATIONS} ({MAX_EVALUATIONS_WHY})",
                             value if value < 1e15 else f"{value:.4g}", f"write e.g. {key} = 4")
    if is_pareto(method) and len(problem.targets.group_names) < 2:
        raise InputError(f"method {method}", "needs targets in at least two groups (one objective each)",
                         list(problem.targets.group_names), 'give targets group = "modes" / "stick_slip" ...')
    if method == "optuna-gp":
        try:
            import torch  # noqa: F401
        except ImportError:
            raise InputError("method optuna-gp", "needs the torch package (Optuna's GPSampler uses it)",
                             "torch not installed", "pip install torch, or use optuna-tpe / optuna-cmaes") from None
    if method == "casadi":
        sym = getattr(problem.model, "symbolic_features", None)
        if sym is None:
            raise InputError(f"method casadi with model '{problem.model.name}'", "needs a model with symbolic features",
                             "no symbolic_features", "use least_squares or an Optuna method")
        from calib.optimize.casadi_ipopt import symbolic_names

        missing = [f for f, w in zip(problem.targets.features, problem.targets.weights)
                   if w > 0 and f not in symbolic_names(problem)]
        if missing:
            raise InputError("method casadi", "every fitted target needs a symbolic feature", missing,
                             "set their weight to 0, use targets.use, or choose least_squares")


def is_sequential(method: str) -> bool:
    """True for a method that is one optimizer path (one driver per study); False for Optuna's
    population samplers, which any number of workers can share."""
    return not method.startswith("optuna-")


def check_workers(method: str, workers: int) -> None:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError("--workers", "must be an integer >= 1", workers, "give --workers 1 or more")
    if workers > 1 and is_sequential(method):
        raise InputError("--workers", f"must be 1 for the sequential method {method}", workers,
                         f"drop --workers, or {POPULATION_HINT}")


def run_method(problem: Problem, method: str, recorder, settings: dict, seed: int, workers: int):
    """Run ``method`` with ``recorder`` (the recorder protocol, module docstring) until its budget is
    used or a stop is requested; (status, message, jacobian details). Ctrl-C is data, not an exception."""
    status, message, details = "budget_exhausted", "", {}
    try:
        if recorder.remaining > 0 or not is_sequential(method):
            status, message, *extra = METHODS[method].runner(problem, recorder, settings, seed, workers)
            details = extra[0] if extra else {}
        else:
            message = "budget already used"
        if recorder.stop_requested:
            status, message = "interrupted", INTERRUPTED
    except (KeyboardInterrupt, StopRequested):
        status, message = "interrupted", INTERRUPTED
    return status, message, details.get("jacobian", {})


def metric_names(problem: Problem, pareto: bool) -> list[str]:
    """What each objective value of a trial is, for optuna-dashboard and other Optuna tools."""
    if pareto:
        return [f"chi_square_{g}" for g in problem.targets.group_names]
    return ["chi_square_cost"]


def result_of(problem, method, status, message, recorder, pareto, jacobian=None) -> CalibrationResult:
    """The :class:`CalibrationResult` of a run from the recorder's evaluations (``recorder.cache``)."""
    evals = [e for e in recorder.cache.values() if e.ok]
    n_failed = sum(1 for e in recorder.cache.values() if not e.ok)
    best: Evaluation | None = min(evals, key=lambda e: e.cost) if evals else None
    if problem.prior.weight > 0:
        reg = (f"minimum-change solution: prior toward nominal with weight {problem.prior.weight:g} and relative "
               f"width {problem.prior.relative_sigma:g} added {len(problem.space)} residuals")
    else:
        reg = "none: plain weighted least squares (parameters the targets cannot determine are not pinned)"
    front = []
    if pareto and evals:
        groups = problem.targets.group_names
        pts = np.array([[e.group_costs[g] for g in groups] for e in evals])
        for i, e in enumerate(evals):
            dominated = np.any(np.all(pts <= pts[i], axis=1) & np.any(pts < pts[i], axis=1))
            if not dominated:
                front.append({"values": dict(e.values), "group_costs": dict(e.group_costs)})
    if best is None:
        return CalibrationResult(method, "failed" if status != "interrupted" else status,
                                 message or "no successful evaluation", {}, (), float("nan"), {}, (),
                                 recorder.n_new, recorder.n_done, n_failed, reg, front, dict(jacobian or {}))
    return CalibrationResult(method, status, message, dict(best.values), tuple(best.x), best.cost,
                             dict(best.features), tuple(best.residuals), recorder.n_new, recorder.n_done, n_failed,
                             reg, front, dict(jacobian or {}))
