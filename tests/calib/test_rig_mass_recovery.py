"""Estimated quantities the thesis does not give (disc mass and spin inertia) are recovered from
synthetic modal targets through the calibration stack: the job ``model.rig.anchor.fit_anchor`` did
in the model layer before it was retired into ``studies/rig_thesis_adams.toml`` (synthetic truth)."""
import optuna
import pytest

from calib.models import build_model
from calib.problem.objective import Problem
from calib.study.calibrate import calibrate
from calib.problem.parameters import Parameter, ParameterSpace
from calib.problem.targets import BoundTargets

TRUTH = {"body.disc.mass": 13.0, "body.disc.inertia.yy": 0.26}   # kg, kg*m^2 (file: 15.46, 0.2374)


def test_disc_mass_and_inertia_are_recovered_from_modes_a_and_b():
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    model = build_model("rig", "thesis-calibrated")
    made = model.evaluate(TRUTH)
    features = ("mode_a_frequency", "mode_b_frequency")
    # sigma 0.05 Hz: a tenth of the ODS resolution, so a fit off by one sigma is visibly not a recovery
    targets = BoundTargets(features, features, ("Hz", "Hz"), tuple(made[f] for f in features), (0.05, 0.05),
                           (1.0, 1.0), ("all", "all"))
    catalog = model.parameters
    space = ParameterSpace((Parameter("body.disc.mass", "kg", catalog["body.disc.mass"].nominal, 8.0, 20.0, "log"),
                            Parameter("body.disc.inertia.yy", "kg*m^2", catalog["body.disc.inertia.yy"].nominal,
                                      0.12, 0.4, "log")))
    # diff_step 1e-4 (as the study): a recompiled structure (new Craig-Bampton bases) carries ~1e-10 relative
    # round-off in the frequencies, which the default sqrt(eps) step would turn into a useless Jacobian
    result = calibrate(Problem(model, space, targets), "least_squares", study=optuna.create_study(), budget=60,
                       settings={"diff_step": 1e-4})
    # two frequencies, two parameters, no prior: the truth is the unique solution near the start; noise-free
    # targets, so the residuals vanish and the values come back to the solver's tolerance (0.1 %)
    assert all(abs(r) < 1e-3 for r in result.best_residuals), result.best_residuals
    for path, value in TRUTH.items():
        assert result.best_values[path] == pytest.approx(value, rel=1e-3)
