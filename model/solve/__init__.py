"""Time integration of a :class:`~model.reference.system.LinearFrictionSystem`.

* :func:`simulate_regularized`: a smooth friction law, stiff implicit integrator with the exact
  Jacobian (CVODES with casadi's AD, or scipy with the analytic ``dmu_dv``); the default checks its
  answer against a run at 10x tighter tolerances and escalates until two runs agree
  (``Trajectory.check``).
* :func:`simulate_switch`: the switch law of eq. (2.4), event-driven: exact stick and slip phases,
  transitions located by root finding, no regularization.
"""
from model.solve.event_driven import simulate_switch
from model.solve.regularized import simulate_regularized

__all__ = ["simulate_regularized", "simulate_switch"]
