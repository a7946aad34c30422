"""Recovery of known 3-DOF parameters from synthetic targets by every optimizer, judged in the
identifiable subspace that the local sensitivity analysis names (right singular vectors of the
weighted Jacobian with non-zero singular value)."""
from __future__ import annotations

import math

import numpy as np
import optuna
import pytest

from calib.models import build_model
from calib.problem.objective import Prior, Problem
from calib.study.calibrate import calibrate
from calib.problem.parameters import Parameter, ParameterSpace
from calib.sensitivity import local
from calib.problem.targets import BoundTargets
from core.errors import InputError

MODEL = build_model("3dof")
NOMINAL = MODEL.parameters.nominal()
# synthetic truth: the thesis values moved by known factors
TRUTH = {"k1": NOMINAL["k1"] * 1.5, "k3": NOMINAL["k3"] * 0.7, "c1": NOMINAL["c1"] * 2.0, "c3": NOMINAL["c3"] * 0.8,
         "m3": NOMINAL["m3"] * 1.2, "friction.mag": 0.36, "m1": NOMINAL["m1"], "m2": NOMINAL["m2"], "N": NOMINAL["N"]}
MODES = ("stick_mode_1_frequency", "stick_mode_2_frequency", "slip_drivetrain_frequency", "slip_brake_frequency")
ALL = tuple(MODEL.features)


def problem(paths, features=ALL, spread=10.0, groups=None, prior=Prior(), rel_sigma=0.005):
    catalog = MODEL.parameters
    params = []
    for p in paths:
        c = catalog[p]
        if c.scale == "log":
            params.append(Parameter(p, c.unit, c.nominal, TRUTH[p] / spread, TRUTH[p] * spread, "log"))
        else:
            params.append(Parameter(p, c.unit, c.nominal, 0.26, 1.0, "lin"))
    f = MODEL.evaluate({p: TRUTH[p] for p in paths})
    t = BoundTargets(tuple(features), tuple(features), tuple(MODEL.features[x] for x in features),
                     tuple(f[x] for x in features), tuple(abs(f[x]) * rel_sigma for x in features), (1.0,) * len(features),
                     tuple(groups or ["all"] * len(features)))
    return Problem(MODEL, ParameterSpace(tuple(params)), t, prior)


def identifiable_error(pb, values):
    """|V_id' (u_hat - u_true)| in internal coordinates (ln p for log parameters)."""
    truth = {p: TRUTH[p] for p in pb.space.paths}
    x_true = pb.space.as_vector(truth)
    res = local.analyze(pb, x_true, at="truth")
    V = np.linalg.svd(res.weighted_jacobian)[2][:res.rank]
    return float(np.linalg.norm(V @ (pb.space.as_vector(values) - x_true))), res


def run(pb, method, budget, **kw):
    pareto = method == "optuna-nsga2"
    study = optuna.create_study(directions=["minimize"] * (len(pb.targets.group_names) if pareto else 1))
    return calibrate(pb, method, study=study, budget=budget, seed=kw.pop("seed", 3), **kw), study


@pytest.fixture(autouse=True)
def _quiet():
    optuna.logging.set_verbosity(optuna.logging.WARNING)


def test_least_squares_recovers_six_parameters_to_round_off():
    pb = problem(("k1", "k3", "c1", "c3", "m3", "friction.mag"))
    result, study = run(pb, "least_squares", 300, settings={"multi_start": 2})
    err, sens = identifiable_error(pb, result.best_values)
    assert sens.rank == 6 and sens.undetermined == ()  # all six determined by the eight features
    assert err < 1e-6  # exact synthetic data: only the solver's tolerance remains
    assert len(study.trials) == result.n_evaluations_total  # every evaluation stored


def test_casadi_ipopt_recovers_from_symbolic_modal_residuals():
    features = MODES + ("stick_mode_1_damping_ratio", "stick_mode_2_damping_ratio")
    pb = problem(("k1", "k3", "c1", "c3", "m3"), features)
    result, study = run(pb, "casadi", 60)
    err, _ = identifiable_error(pb, result.best_values)
    assert result.status == "converged" and err < 1e-6  # exact derivatives, exact data
    assert "exact derivatives" in result.message and len(study.trials) >= 2


@pytest.mark.parametrize("method,budget,tol", [
    # sampler precision is budget-limited: tolerances (ln units, i.e. relative) chosen for these budgets
    # on a +-factor-3 box with 0.5 % target uncertainties; a wrong optimum is off by 0.3 or more.
    ("optuna-cmaes", 250, 0.02),
    ("optuna-tpe", 200, 0.08),
    ("gp", 25, 0.02),  # GP expected improvement needs far fewer evaluations on a smooth 2-D problem
])
def test_optuna_samplers_recover_stick_and_slip_stiffness(method, budget, tol):
    pb = problem(("k1", "k3"), MODES, spread=3.0)
    result, study = run(pb, method, budget)
    err, sens = identifiable_error(pb, result.best_values)
    assert sens.rank == 2
    assert err < tol, (err, result.best_values)
    assert len(study.trials) == budget
    assert all(t.user_attrs["evaluation"]["method"] == method for t in study.trials)


def test_nsga2_front_contains_the_truth_region():
    pb = problem(("k1", "k3"), MODES, spread=3.0, groups=["stick", "stick", "slip", "slip"])
    result, _ = run(pb, "optuna-nsga2", 320, settings={"population_size": 16})
    assert result.pareto_front, "a Pareto front is reported"
    err, _ = identifiable_error(pb, result.best_values)
    assert err < 0.1, err  # genetic search, 20 generations: 10 % in ln units


def test_underdetermined_problem_gets_minimum_change_solution():
    # N and friction.mag enter only as their product N*mag (peak force and friction slope): a null direction
    paths = ("k1", "k3", "c3", "N", "friction.mag")
    pb = problem(paths, prior=Prior(weight=1e-4, relative_sigma=0.5))
    result, _ = run(pb, "least_squares", 300)
    err, sens = identifiable_error(pb, result.best_values)
    assert set(sens.undetermined) == {"N", "friction.mag"}
    assert err < 0.01  # identifiable part recovered; the weak prior pulls at most ~1e-3
    product = result.best_values["N"] * result.best_values["friction.mag"]
    assert product == pytest.approx(TRUTH["N"] * TRUTH["friction.mag"], rel=1e-3)
    # minimum change: the split between N and mag follows the prior (equal ln-changes from nominal)
    dN = math.log(result.best_values["N"] / NOMINAL["N"])
    assert abs(dN) < abs(math.log(TRUTH["friction.mag"] / 0.402))
    assert "minimum-change solution" in result.regularization


def test_failed_evaluations_are_recorded_and_the_study_goes_on():
    class Flaky:
        name, parameters, features = MODEL.name, MODEL.parameters, MODEL.features

        def evaluate(self, values):
            from core.errors import EvaluationFailure
            if values["k1"] > TRUTH["k1"] * 1.5:
                raise EvaluationFailure("synthetic failure above 1.5 x truth")
            return MODEL.evaluate(values)

    base = problem(("k1", "k3"), MODES, spread=3.0)
    pb = Problem(Flaky(), base.space, base.targets)
    result, study = run(pb, "optuna-random", 40)
    failed = [t for t in study.trials if t.state == optuna.trial.TrialState.FAIL]
    assert failed and all(t.user_attrs["failure_reason"] == "synthetic failure above 1.5 x truth" for t in failed)
    assert len(study.trials) == 40 and result.n_failed_total == len(failed)


def test_gp_without_torch_is_refused_clearly():
    pytest.importorskip("optuna")
    try:
        import torch  # noqa: F401
        pytest.skip("torch installed: GP sampler available")
    except ImportError:
        pass
    with pytest.raises(InputError, match="needs the torch package"):
        run(problem(("k1",), MODES), "optuna-gp", 5)
