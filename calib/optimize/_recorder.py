"""Evaluation cache, budget and storage writes shared by every optimizer adapter."""
from __future__ import annotations

import contextlib
import math
import signal
import threading

from tqdm import tqdm

from calib.objective import Evaluation, Problem, cache_key, evaluate_point
from calib.storage import add_evaluation, count_evaluations, stored_evaluations


class BudgetExhausted(Exception):
    """Raised inside an objective when the study's total budget of evaluations is used up."""


class StopRequested(Exception):
    """Raised inside an objective after Ctrl-C was pressed once (see :func:`stop_on_sigint`)."""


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
        from calib.trial_store import trials_for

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
