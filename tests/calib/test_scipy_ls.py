"""The least_squares adapter on a problem with a parameter the targets do not see (a zero Jacobian column).

Known truth: a model linear in ln p whose Jacobian is the rig recovery's own (tests/calib/test_rig_study.py,
at the point where scipy's dense trust-region solver stalled: two stiffnesses seen through two nearly
collinear rows, singular values 75.8 and 1.03 sigma per ln unit, and a damping that no target sees).
"""
from __future__ import annotations

import math

import numpy as np
import optuna
import pytest

from calib.problem.model import FeatureJacobian
from calib.problem.objective import Prior, Problem
from calib.study.calibrate import calibrate
from calib.problem.parameters import Parameter, ParameterSpace
from calib.problem.targets import BoundTargets

A = np.array([[38.9055, 13.8511, 0.0], [62.3576, 19.4646, 0.0]])   # d (f / sigma) / d ln p
TRUTH = {"k1": math.exp(0.3), "k2": math.exp(-0.2), "c": math.exp(0.5)}


class LinearInLog:
    """f = A ln p (sigma 1); ``hook``: the exact derivatives through ``feature_jacobian``."""

    name = "linear_in_log"

    def __init__(self, hook: bool):
        self.hook = hook
        self.space = ParameterSpace(tuple(Parameter(p, "-", 1.0, 0.1, 10.0, "log") for p in TRUTH))

    @property
    def parameters(self):
        return self.space

    @property
    def features(self):
        return {"f1": "-", "f2": "-"}

    def evaluate(self, v):
        f = A @ np.log([v[p] for p in TRUTH])
        return {"f1": float(f[0]), "f2": float(f[1])}

    def __getattr__(self, name):
        if name == "feature_jacobian" and self.__dict__.get("hook"):
            return self._jacobian
        raise AttributeError(name)

    def _jacobian(self, v, directions, features=None):
        grad = {f: {p: A[i, j] / v[p] for j, p in enumerate(TRUTH)} for i, f in enumerate(("f1", "f2"))}
        return FeatureJacobian({f: {name: sum(g[p] * d for p, d in direction.items())
                                    for name, direction in directions.items()} for f, g in grad.items()},
                               {"f1": "exact", "f2": "exact"})


@pytest.mark.parametrize("hook", [True, False], ids=["model_jacobian", "scipy_differences"])
def test_a_parameter_no_target_sees_does_not_stall_the_fit(hook):
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    model = LinearInLog(hook)
    truth = model.evaluate(TRUTH)
    targets = BoundTargets(("t1", "t2"), ("f1", "f2"), ("-", "-"), (truth["f1"], truth["f2"]), (1.0, 1.0),
                           (1.0, 1.0), ("g", "g"))
    problem = Problem(model, model.space, targets, Prior())
    result = calibrate(problem, "least_squares", study=optuna.create_study(), budget=60, seed=0)
    # linear residuals and an exact (or, for the differences, exact to round-off: the model is linear)
    # Jacobian: the fit ends on xtol after a Gauss-Newton step dx = -J^+ r, so |r| <= s_max |dx| <
    # s_max xtol (xtol + |x|) with scipy's default xtol 1e-8 (2.8e-7 here); or on gtol / ftol nearer
    # still. Measured: 4e-15 on gtol (7 evaluations with the hook, 28 with scipy's differences).
    # scipy's dense subproblem solver ("exact"), given the zero column, stretched Levenberg-Marquardt
    # steps to the trust radius: with the hook it used the 60 evaluations and ended at |r| 1.6e-6.
    s_max = np.linalg.svd(A, compute_uv=False)[0]
    bound = s_max * 1e-8 * (1e-8 + np.linalg.norm(result.best_x))
    assert np.linalg.norm(result.best_residuals) <= bound, (result.best_residuals, bound, result.message)
    # the unseen damping is left where it started (its column is 0: no step moves it)
    assert result.best_values["c"] == pytest.approx(1.0, rel=1e-12)


def test_a_fit_cut_off_by_its_budget_says_so():
    """scipy stops on max_nfev, which is the study's remaining budget: that is `budget_exhausted`, not a
    fit that failed to converge (a resumed finished study once reported `not_converged` at cost 9e-19)."""
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    model = LinearInLog(False)   # scipy's differences: 4 evaluations per step, so 3 cannot converge
    truth = model.evaluate(TRUTH)
    targets = BoundTargets(("t1", "t2"), ("f1", "f2"), ("-", "-"), (truth["f1"], truth["f2"]), (1.0, 1.0),
                           (1.0, 1.0), ("g", "g"))
    problem = Problem(model, model.space, targets, Prior())
    result = calibrate(problem, "least_squares", study=optuna.create_study(), budget=3, seed=0)
    assert result.status == "budget_exhausted", result.message
    assert result.n_evaluations_run <= 3
