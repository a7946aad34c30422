"""Optuna samplers on the chi-square cost (NSGA-II: one objective per target group), in batches of
``workers`` trials evaluated by as many processes.

Each batch claims up to ``workers`` trials from the storage (:meth:`calib.study.trial_store.RdbTrials.claim`:
only while the stored count is below the budget, so any number of drivers on any machines share one
budget), lets the sampler propose each one's parameters (stored in one transaction before the
evaluation), evaluates them in parallel and finishes them in the order they were claimed. The
sampler therefore sees the same history at every batch whatever the timing: the same seed and the
same worker count give the same trials, as long as no other driver joins (see
:func:`calib.study.storage.reproducibility`). A trial whose owner died (no heartbeat for
:func:`calib.study.trial_store.grace_period_s`) or that Ctrl-C stopped is failed and queued again once.

The randomness of a proposal is the trial's own: each claimed trial gets a sampler seeded from
(study seed, trial number) (:func:`trial_seed`), and the trial number is the storage's, unique in
the study. So two drivers that start at the same count (``--workers 2``, a worker joining, a
resume) never draw the same point, and a resumed run does not replay its first random stream.
Optuna stores trials, not sampler state, and every sampler here rebuilds what it needs from them:
start-up phases count the study's finished trials (``n_startup_trials`` is the study's, not the
run's), CMA-ES keeps its state in the trials' system attributes and NSGA-II rebuilds its
generations from the stored trials.
"""
from __future__ import annotations

import contextlib
import time

import optuna
from optuna.trial import TrialState

from optuna.distributions import FloatDistribution

from calib.common import optuna_private
from calib.problem.objective import Evaluation, Problem, evaluate_point

POLL_S = 0.5   # while other workers' last trials run: how often to look again (and to retry dead ones)


def distributions(problem: Problem) -> dict[str, FloatDistribution]:
    """Optuna's distribution of each free parameter (its bounds and scale)."""
    return {p.path: FloatDistribution(p.lower, p.upper, log=p.scale == "log") for p in problem.space.parameters}


def trial_values(evaluation: Evaluation, problem: Problem, pareto: bool) -> list[float]:
    """The objective values of a trial: the chi-square cost, or one per target group (Pareto)."""
    if pareto:
        return [evaluation.group_costs[g] for g in problem.targets.group_names]
    return [evaluation.cost]


def trial_seed(seed: int, number: int) -> int:
    """The sampler seed of trial ``number`` of a study seeded ``seed`` (distinct streams per pair, unlike
    ``seed + number``, which gives study 0's trial 1 the stream of study 1's trial 0)."""
    import numpy as np

    return int(np.random.SeedSequence([int(seed), int(number)]).generate_state(1)[0])


def make_sampler(kind: str, problem, settings: dict, seed: int):
    """The sampler of one trial (seed: :func:`trial_seed`)."""
    startup = lambda default: int(settings.get("n_startup_trials", default))  # noqa: E731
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


def _propose(study, trial_id: int, problem, trials, dists, sampler_of) -> optuna.Trial:
    """The parameters for the claimed trial ``trial_id`` from its own sampler ``sampler_of(number)``
    (left as ``study.sampler`` for :func:`_finish`), stored in one transaction."""
    frozen = trials.claimed(trial_id)
    study.sampler = sampler_of(frozen.number)

    def suggest(trial):
        for p in problem.space.parameters:
            trial.suggest_float(p.path, p.lower, p.upper, log=p.scale == "log")

    trial, params = optuna_private.propose(study, frozen, suggest)
    trials.write_params(trial_id, params, dists)
    return trial


def run(kind, problem, recorder, settings, seed, workers):
    from calib.optimize.pool import evaluation_pool

    study = recorder.study
    sampler_of = lambda number: make_sampler(kind, problem, settings, trial_seed(seed, number))  # noqa: E731
    trials, space, dists = recorder.trials, problem.space, recorder.distributions
    running: list[optuna.Trial] = []
    samplers: dict[int, optuna.samplers.BaseSampler] = {}
    with evaluation_pool(problem, workers) as pool, recorder.heartbeats() as beats:
        try:
            while not recorder.stop_requested:
                claimed = []
                for _ in range(workers):
                    trial_id = trials.claim()
                    if trial_id is None:
                        break
                    beats.add(trial_id)
                    claimed.append(trial_id)
                if not claimed:
                    if trials.unfinished() == 0:
                        break
                    time.sleep(POLL_S)   # others' trials still run: they finish, or die and come back to us
                    continue
                for trial_id in claimed:
                    running.append(_propose(study, trial_id, problem, trials, dists, sampler_of))
                    samplers[trial_id] = study.sampler
                points = [space.as_vector(space.expand(t.params)) for t in running]
                for trial, ev in zip(running, pool.map(evaluate_point, points)):
                    _finish(study, trial, ev, recorder, samplers.pop(optuna_private.trial_id(trial)))
                    beats.discard(optuna_private.trial_id(trial))
                running = []
        finally:
            for trial in running:   # Ctrl-C twice or an error: these are retried by the next claim
                with contextlib.suppress(Exception):
                    trials.finish(optuna_private.trial_id(trial), TrialState.FAIL, None, {})
    return "budget_exhausted", f"{kind} sampler ran to the budget"


def _finish(study, trial, ev, recorder, sampler) -> None:
    state = TrialState.COMPLETE if ev.ok else TrialState.FAIL
    values = recorder.values_of(ev)
    frozen = optuna_private.proposed(trial)   # the trial as proposed, not read back from the database
    sampler.after_trial(study, frozen, state, values)
    recorder.finish(optuna_private.trial_id(trial), ev, values)
