"""Evaluation cache, budget and storage writes shared by every optimizer adapter."""
from __future__ import annotations

import contextlib
import math
import signal
import threading

from tqdm import tqdm

from calib.optimize.protocol import BudgetExhausted, StopRequested
from calib.optimize.optuna_methods import distributions, trial_values
from calib.problem.objective import Evaluation, Problem, cache_key, evaluate_point
from calib.study.storage import add_evaluation, count_evaluations, evaluation_attrs, stored_evaluations


@contextlib.contextmanager
def stop_on_sigint(recorder: "Recorder"):
    """First Ctrl-C: ask the run to stop at the next evaluation boundary (storage stays consistent;
    a KeyboardInterrupt inside Optuna's own storage calls can leave it in a bad state). Second
    Ctrl-C: the usual KeyboardInterrupt. Only in the main thread (signals cannot be caught elsewhere)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if recorder.stop_requested:
            raise KeyboardInterrupt
        recorder.stop_requested = True

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class Recorder:
    """Per-run helper: cached evaluations (keyed by the internal vector), the budget and progress.

    ``evaluate`` is for methods outside Optuna's loop (it writes the trial); ``note`` is for Optuna
    samplers, whose trial Optuna writes itself.
    """

    def __init__(self, problem: Problem, study, method: str, budget: int, pareto: bool = False,
                 progress: bool = False):
        from calib.study.trial_store import trials_for

        self.problem, self.study, self.method, self.budget, self.pareto = problem, study, method, budget, pareto
        self.trials = trials_for(study)
        self.cache = {cache_key(e.x): e for e in stored_evaluations(study, problem)}
        self.n_before = count_evaluations(study)
        self.n_done = self.n_before
        self.n_new = 0
        self.stop_requested = False
        self.best = min((e.cost for e in self.cache.values() if e.ok), default=math.inf)
        self.bar = tqdm(total=budget, initial=min(self.n_done, budget), disable=not progress,
                        desc=f"{study.study_name} [{method}]", unit="eval", leave=True, mininterval=0.5)

    @property
    def remaining(self) -> int:
        return max(0, self.budget - self.n_done)

    def evaluate(self, x) -> Evaluation:
        if self.stop_requested:
            raise StopRequested()
        key = cache_key(x)
        if key in self.cache:
            return self.cache[key]
        if self.n_done >= self.budget:
            raise BudgetExhausted()
        ev = evaluate_point(self.problem, x)
        add_evaluation(self.study, ev, self.problem, self.pareto, self.method, self.trials)
        self.cache[key] = ev
        self.note(ev, cached=True)
        return ev

    # -- the trial protocol of Optuna's population samplers (calib.optimize.optuna_methods) ------------
    @property
    def distributions(self) -> dict:
        return distributions(self.problem)

    def heartbeats(self):
        """A context refreshing the heartbeats of the trials this process evaluates (``add``/``discard``)."""
        from calib.study.trial_store import Heartbeats

        return Heartbeats(self.trials)

    def values_of(self, ev: Evaluation) -> list[float] | None:
        """The objective values a trial of ``ev`` stores (None for a failed evaluation)."""
        return trial_values(ev, self.problem, self.pareto) if ev.ok else None

    def finish(self, trial_id: int, ev: Evaluation, values) -> None:
        """Store the claimed trial ``trial_id`` as evaluated (unless another process failed it as stale)."""
        from optuna.trial import TrialState

        state = TrialState.COMPLETE if ev.ok else TrialState.FAIL
        if self.trials.finish(trial_id, state, values, evaluation_attrs(ev, self.method)):
            self.note(ev)

    def note(self, ev: Evaluation, cached: bool = False) -> None:
        if not cached:
            self.cache[cache_key(ev.x)] = ev
        self.n_done += 1
        self.n_new += 1
        if ev.ok and ev.cost < self.best:
            self.best = ev.cost
        self.bar.update(1)
        self.bar.set_postfix(best=f"{self.best:.4g}", refresh=False)

    def refresh(self) -> None:
        """Reload the evaluations from the storage (other workers' too), for the result."""
        self.cache = {cache_key(e.x): e for e in stored_evaluations(self.study, self.problem)}
        self.n_done = count_evaluations(self.study)

    def close(self) -> None:
        self.bar.close()
