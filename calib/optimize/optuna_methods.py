"""Optuna samplers on the chi-square cost (NSGA-II: one objective per target group).

Optuna stores trials, not sampler state, so a resumed run builds a fresh sampler that must not
replay its start-up phase: ``n_startup_trials = max(0, n_startup - n_done)`` and the seed is
``seed + n_done`` (a fresh random stream, not the first one again). CMA-ES keeps its own state in
the trials' system attributes and NSGA-II rebuilds its generations from the stored trials.
A trial left RUNNING by a crash is marked FAIL and enqueued again (``calib.storage.mark_interrupted``).
"""
from __future__ import annotations

import math

import optuna

from calib.objective import evaluate_point
from calib.storage import evaluation_attrs, mark_interrupted, trial_values
from core.errors import EvaluationFailure


def make_sampler(kind: str, problem, settings: dict, seed: int, n_done: int):
    seed = seed + n_done
    startup = lambda default: max(0, int(settings.get("n_startup_trials", default)) - n_done)  # noqa: E731
    if kind == "tpe":
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup(10),
                                          multivariate=bool(settings.get("multivariate", True)))
    if kind == "cmaes":
        return optuna.samplers.CmaEsSampler(sigma0=settings.get("sigma0"), seed=seed, n_startup_trials=startup(0),
                                            popsize=settings.get("popsize"), warn_independent_sampling=False)
    if kind == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if kind == "gp":
        return optuna.samplers.GPSampler(seed=seed, n_startup_trials=startup(10))
    if kind == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=int(settings.get("population_size", 20)),
                                             mutation_prob=settings.get("mutation_prob"),
                                             crossover_prob=float(settings.get("crossover_prob", 0.9)))
    raise KeyError(kind)


def run(kind, problem, recorder, settings, seed, workers):
    study = recorder.study
    for params in mark_interrupted(study):
        study.enqueue_trial(params, skip_if_exists=False)
    study.sampler = make_sampler(kind, problem, settings, seed, recorder.n_done)
    space = problem.space

    def objective(trial):
        free = {p.path: trial.suggest_float(p.path, p.lower, p.upper, log=p.scale == "log")
                for p in space.parameters}
        x = space.as_vector(space.expand(free))
        ev = evaluate_point(problem, x)
        for key, value in evaluation_attrs(ev, recorder.method).items():
            trial.set_user_attr(key, value)
        recorder.note(ev)
        if not ev.ok:  # NaN makes Optuna store the trial as FAIL (the reason is in its user attributes)
            return [math.nan] * len(study.directions) if recorder.pareto else math.nan
        return trial_values(ev, problem, recorder.pareto)

    def stop_if_asked(study, _trial):
        if recorder.stop_requested:
            study.stop()  # Optuna's clean stop: after the trial that just finished

    study.optimize(objective, n_trials=recorder.remaining, n_jobs=max(1, workers), catch=(EvaluationFailure,),
                   callbacks=[stop_if_asked], gc_after_trial=False, show_progress_bar=False)
    return "budget_exhausted", f"{kind} sampler ran to the budget"
