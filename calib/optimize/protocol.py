"""What a strategy of :mod:`calib.optimize` may ask of its recorder, and the two signals a recorder raises.

The recorder (the one that stores: :class:`calib.study.recorder.Recorder`) offers

- ``evaluate(x) -> Evaluation``: the evaluation of the internal vector ``x`` (cached; stored once);
  raises :class:`BudgetExhausted` when the budget is used, :class:`StopRequested` after one Ctrl-C;
- ``remaining`` (evaluations left in the budget), ``stop_requested``, ``n_done`` (stored, every
  worker) and ``n_new`` (this run), ``cache`` ({key: Evaluation} so far);
- for Optuna's population samplers, which claim trials from the storage: ``study``, ``trials``
  (``claim``, ``claimed``, ``write_params``, ``unfinished``), ``heartbeats()``, ``distributions``,
  ``values_of(ev)`` and ``finish(trial_id, ev, values)``.
"""
from __future__ import annotations


class BudgetExhausted(Exception):
    """Raised by ``recorder.evaluate`` when the study's total budget of evaluations is used up."""


class StopRequested(Exception):
    """Raised by ``recorder.evaluate`` after Ctrl-C was pressed once."""
