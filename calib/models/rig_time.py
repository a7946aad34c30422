"""Time-domain features of the rig model from the driven stick-slip simulation.

``stick_slip_frequency`` Hz, ``stick_slip_ratio`` - (mean stick / mean slip duration),
``stick_fraction`` - (stick share of a cycle) and ``peak_rod_force`` N (largest wire force) of a run
of :func:`model.rig.simulate.simulate_rig` over ``duration``, cycles counted after ``transient``.
The simulation is written on another branch (``rigsim``); until it is merged every time-domain
evaluation is an :class:`~model.errors.EvaluationFailure` that says so - never a number.
"""
from __future__ import annotations

from model.errors import EvaluationFailure

MISSING = ("time-domain features (stick_slip_frequency, stick_slip_ratio, stick_fraction, peak_rod_force) need "
           "model.rig.simulate.simulate_rig, the rig time simulation, which is not installed on this branch")


def time_domain_features(model, duration: float, transient: float) -> dict:
    """Features (module docstring) of a ``duration`` s run of the compiled rig ``model``."""
    try:
        from model.rig.simulate import simulate_rig  # noqa: F401
    except ImportError:
        raise EvaluationFailure(MISSING) from None
    raise EvaluationFailure(MISSING)
