"""The objective's feature uncertainties and its Jacobian from a model's ``feature_jacobian`` hook.

Known truths: closed-form residuals; a synthetic model whose features and derivatives are written by
hand (so the hook is exact and checkable against central differences); recovery of known parameters
by least_squares through the hook, against the same problem on scipy's own differences.
"""
from __future__ import annotations

import math

import numpy as np
import optuna
import pytest

from calib.problem.model import FeatureJacobian
from calib.problem.objective import (Prior, Problem, evaluate_point, parameter_directions, residual_jacobian,
                             residual_vector, target_residuals)
from calib.study.calibrate import calibrate
from calib.problem.parameters import Parameter, ParameterSpace
from calib.problem.targets import BoundTargets
from core.errors import EvaluationFailure


class Synthetic:
    """f1 = a b c (c tied to a in some tests), f2 = a + b^2, f3 = b; f2 has its own uncertainty u2 =
    ``u_slope`` |b| + ``u_const``. The hook differentiates f1 and f2 exactly and leaves f3 out (the caller
    differences it); ``drop`` leaves a column of f1 out too."""

    name = "synthetic"

    def __init__(self, hook=True, drop=None, fail_hook=False, u_slope=0.1, u_const=0.0):
        self.hook, self.drop, self.fail_hook = hook, drop, fail_hook
        self.u_slope, self.u_const = u_slope, u_const
        self.space = ParameterSpace((Parameter("a", "-", 1.0, 0.2, 5.0, "log"), Parameter("b", "-", 1.0, -3.0, 3.0),
                                     Parameter("c", "-", 1.0, 0.2, 5.0, "log")))
        self.calls = 0

    @property
    def parameters(self):
        return self.space

    @property
    def features(self):
        return {"f1": "-", "f2": "-", "f3": "-", "u2": "-"}

    @property
    def feature_uncertainties(self):
        return {"f2": "u2"}

    def evaluate(self, v):
        self.calls += 1
        a, b, c = v["a"], v["b"], v.get("c", 1.0)
        return {"f1": a * b * c, "f2": a + b * b, "f3": b, "u2": self.u_slope * abs(b) + self.u_const}

    def __getattr__(self, name):
        if name == "feature_jacobian" and self.__dict__.get("hook"):
            return self._jacobian
        raise AttributeError(name)

    def _jacobian(self, v, directions, features=None):
        if self.fail_hook:
            raise EvaluationFailure("hook broken on purpose")
        a, b, c = v["a"], v["b"], v.get("c", 1.0)
        grad = {"f1": {"a": b * c, "b": a * c, "c": a * b}, "f2": {"a": 1.0, "b": 2 * b, "c": 0.0}}
        out = {f: {name: sum(g[p] * d for p, d in direction.items()) for name, direction in directions.items()}
               for f, g in grad.items()}
        if self.drop:
            out["f1"].pop(self.drop)
        return FeatureJacobian(out, {"f1": "exact: by hand", "f2": "exact: by hand"})


def problem(model, ties=None, prior=0.0, values=(2.0, 1.5, 0.5), sigmas=(0.1, 0.2, 0.3)):
    space = ParameterSpace(model.space.parameters[:2], ties or {}) if ties is not None else model.space
    targets = BoundTargets(("t1", "t2", "t3"), ("f1", "f2", "f3"), ("-",) * 3, values, sigmas, (1.0, 4.0, 1.0),
                           ("g",) * 3)
    return Problem(model, space, targets, Prior(prior, 0.5))


def test_own_uncertainty_is_combined_and_charged_for():
    p = problem(Synthetic())
    features = {"f1": 2.3, "f2": 1.9, "f3": 1.0, "u2": 0.15}
    r, s, charges = target_residuals(p, features)
    # a certain feature: the plain normalized residual, no charge
    assert r[0] == pytest.approx((2.3 - 2.0) / 0.1, rel=1e-15) and s[0] == 0.1
    # f2 with u = 0.15 against sigma 0.2 (weight 4): s = 0.25, r = 2 d / s, charge^2 = 4 ln(s^2 / sigma^2)
    assert s[1] == pytest.approx(0.25, rel=1e-15)
    assert r[1] == pytest.approx(2 * 0.4 / 0.25, rel=1e-15)
    assert charges.tolist() == pytest.approx([math.sqrt(4 * math.log(0.25 ** 2 / 0.2 ** 2))], rel=1e-15)
    # r^2 + c^2 is the Gaussian negative log-likelihood relative to a certain feature: it never scores
    # better than the certain value where that one meets its target (|d| <= sigma), and never below
    # 1 + ln(d^2 / sigma^2) where it misses (the minimum over u, at s = |d|)
    for u in (0.0, 0.05, 0.2, 1.0, 10.0):
        for d in (0.0, 0.1, 0.2, 0.5, 2.0):
            rv, _, cv = target_residuals(p, {**features, "f2": 1.5 + d, "u2": u})
            score = (rv[1] ** 2 + cv[0] ** 2) / 4
            certain = (d / 0.2) ** 2
            assert score >= (certain if d <= 0.2 else 1 + math.log(certain)) - 1e-12


def test_evaluation_cost_and_least_squares_vector_carry_the_charge():
    p = problem(Synthetic(), prior=0.01)
    x = p.space.as_vector({"a": 1.2, "b": 0.8, "c": 1.1})
    ev = evaluate_point(p, x)
    r, _, charges = target_residuals(p, ev.features)
    assert ev.features["u2"] == pytest.approx(0.08)
    assert ev.residuals == tuple(r.tolist())
    vec = residual_vector(ev, p)
    assert p.n_residuals == 3 + 3 + 1 and vec.shape == (7,)
    assert vec[-1] == charges[0] and ev.cost == pytest.approx(float(vec @ vec), rel=1e-14)
    assert ev.group_costs["g"] == pytest.approx(float(r @ r + charges @ charges), rel=1e-14)


@pytest.mark.parametrize("prior", [0.0, 0.01])
def test_hook_jacobian_matches_central_differences(prior):
    # the combined-uncertainty row holds the effective uncertainty at its value at x (Gauss-Newton), so
    # the reference differences the residuals with u frozen: a model whose u2 does not move
    model = Synthetic()
    p = problem(model, prior=prior)
    x = p.space.as_vector({"a": 1.3, "b": 0.7, "c": 0.9})
    ev = evaluate_point(p, x)
    frozen = ev.features["u2"]
    rj = residual_jacobian(p, x, ev)

    def r_frozen(xx):
        e = evaluate_point(p, xx)
        feats = {**e.features, "u2": frozen}
        return np.concatenate((target_residuals(p, feats)[0], e.prior_residuals, target_residuals(p, feats)[2]))

    h = 1e-6
    fd = np.column_stack([(r_frozen(x + h * e) - r_frozen(x - h * e)) / (2 * h) for e in np.eye(3)])
    # central differences of smooth polynomials with h = 1e-6: truncation ~1e-12, round-off ~1e-10
    assert rj.matrix == pytest.approx(fd, rel=1e-7, abs=1e-8)
    assert set(rj.exact) == {"f1", "f2"}
    assert rj.methods["f3"].startswith("forward differences of the model")


def test_tied_paths_move_with_their_leader():
    model = Synthetic()
    p = problem(model, ties={"c": "a"})
    x = p.space.as_vector({"a": 1.3, "b": 0.7})
    # d values / d x: log a moves a and its follower c by their value, lin b by 1
    assert parameter_directions(p.space, x) == {"a": {"a": 1.3, "c": 1.3}, "b": {"b": 1.0}}
    rj = residual_jacobian(p, x)
    # f1 = a^2 b with the tie: d f1 / d ln a = 2 a^2 b = 2 * 1.69 * 0.7, row scaled by 1/sigma = 10
    assert rj.matrix[0, 0] == pytest.approx(10 * 2 * 1.69 * 0.7, rel=1e-12)


def test_columns_and_features_the_hook_leaves_out_are_differenced():
    p = problem(Synthetic(drop="b"))
    x = p.space.as_vector({"a": 1.3, "b": 0.7, "c": 0.9})
    rj = residual_jacobian(p, x)
    # f1's b column by forward differences (step 1e-6): error ~h * d2f/db2 = 0 here, round-off ~1e-9
    assert rj.matrix[0, 1] == pytest.approx(10 * 1.3 * 0.9, rel=1e-6)
    assert "f1" not in rj.exact and "for ['b']" in rj.methods["f1"]
    broken = residual_jacobian(problem(Synthetic(fail_hook=True)), x)
    assert broken.exact == ()
    assert broken.methods["f1"].startswith("model hook failed (hook broken on purpose); forward differences")


def test_least_squares_uses_the_hook_and_says_so():
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    truth = {"a": 1.6, "b": 0.6, "c": 1.0}
    made = Synthetic(hook=False).evaluate(truth)
    results = {}
    for hook in (True, False):
        # a constant own uncertainty on f2: its charge ln(s^2 / sigma^2) does not move the optimum
        model = Synthetic(hook=hook, u_slope=0.0, u_const=0.05)
        p = problem(model, ties={"c": "a"}, values=(made["f1"] * 1.6, made["f2"], made["f3"]))
        results[hook] = calibrate(p, "least_squares", study=optuna.create_study(), budget=200)
    with_hook, without = results[True], results[False]
    # noise-free synthetic targets (f1 with the tie c = a: a^2 b): both recover the truth
    for r in (with_hook, without):
        assert r.best_values["a"] == pytest.approx(1.6, rel=1e-6) and r.best_values["b"] == pytest.approx(0.6, rel=1e-6)
    jac = with_hook.jacobian
    assert jac["exact_targets"] == ["t1", "t2"] and jac["difference_targets"] == ["t3"]
    assert jac["n_jacobians"] >= 1 and "Jacobian from the model" in with_hook.message
    assert without.jacobian["exact_targets"] == [] and "scipy forward differences" in without.jacobian["source"]
    # every scipy difference is a stored evaluation; with the hook one per accepted step
    assert with_hook.n_evaluations_total < without.n_evaluations_total
