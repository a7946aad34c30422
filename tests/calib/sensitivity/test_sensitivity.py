"""Sensitivity and identifiability against closed forms of the 3-DOF."""
import math

import numpy as np
import pytest

from calib.sensitivity import local, morris, sobol
from tests.calib.test_recovery import MODES, problem


def test_normalized_sensitivity_matches_closed_form_exponents():
    # slip_brake_frequency = sqrt(k3/m3)/2pi: p/f df/dp = +1/2 for k3, -1/2 for m3, 0 for k1 (exact);
    # slip_drivetrain_frequency = sqrt(k1 (1/m1 + 1/m2))/2pi: +1/2 for k1. FD tolerance 1e-6.
    pb = problem(("k1", "k3", "m3"), MODES)
    res = local.analyze(pb)
    S = dict(zip(res.targets, res.sensitivity))
    assert S["slip_brake_frequency"] == pytest.approx([0.0, 0.5, -0.5], abs=1e-6)
    assert S["slip_drivetrain_frequency"][0] == pytest.approx(0.5, abs=1e-6)
    # stick modes: frequencies are homogeneous of degree 1/2 in (k1, k3), so the k-exponents sum to 1/2
    for name in ("stick_mode_1_frequency", "stick_mode_2_frequency"):
        assert S[name][0] + S[name][1] == pytest.approx(0.5, abs=1e-6)


def test_scaling_null_direction_of_masses_and_stiffnesses_is_found():
    # frequencies only see k/m: scaling k1, k3, m1, m2, m3 together changes no frequency -> rank 4 of 5,
    # the null vector is (1, 1, 1, 1, 1)/sqrt(5) in ln-coordinates
    pb = problem(("k1", "k3", "m1", "m2", "m3"), MODES, spread=2.0)
    res = local.analyze(pb)
    assert res.rank == 4
    assert math.isinf(res.condition_number) or res.condition_number > 1e6
    (null,) = res.null_directions
    assert np.abs(list(null.values())) == pytest.approx([1 / math.sqrt(5)] * 5, abs=1e-5)
    assert set(res.undetermined) == {"k1", "k3", "m1", "m2", "m3"}
    assert np.all(np.isinf(res.ci_high))


def test_linearized_interval_shrinks_with_target_uncertainty():
    wide = local.analyze(problem(("k1", "k3"), MODES, rel_sigma=0.01))
    narrow = local.analyze(problem(("k1", "k3"), MODES, rel_sigma=0.001))
    # J scales with 1/sigma, so the interval's ln-width scales with sigma: ratio 10 (linear theory, exact)
    w = np.log(wide.ci_high / wide.ci_low)
    n = np.log(narrow.ci_high / narrow.ci_low)
    assert w / n == pytest.approx(10.0, rel=1e-6)


def test_collinearity_flags_the_product_pair():
    res = local.analyze(problem(("k1", "N", "friction.mag")))
    top, gamma = res.collinearity[0]
    assert set(top) >= {"N", "friction.mag"} and gamma > 1e3


def test_sobol_separates_what_each_feature_sees():
    pb = problem(("k1", "k3", "m3"), MODES, spread=2.0)
    res = sobol.analyze(pb, n_base=128, seed=1)
    ST = dict(zip(res.targets, res.ST))
    # slip_brake_frequency does not depend on k1 at all: its total index is zero up to sampling noise
    assert ST["slip_brake_frequency"][0] == pytest.approx(0.0, abs=0.02)
    # and it is an additive function of ln k3 and ln m3 with equal weights: ST(k3) ~ ST(m3) ~ 0.5
    assert ST["slip_brake_frequency"][1] == pytest.approx(0.5, abs=0.1)
    assert res.n_failed == 0


def test_morris_mu_star_is_zero_for_absent_parameters():
    pb = problem(("k1", "k3", "m3"), MODES, spread=2.0)
    res = morris.analyze(pb, n_trajectories=10, seed=2)
    M = dict(zip(res.targets, res.mu_star))
    assert M["slip_drivetrain_frequency"][1] == 0.0 and M["slip_drivetrain_frequency"][2] == 0.0  # no k3, m3 in it
    assert M["slip_drivetrain_frequency"][0] > 0


class _FailsAboveK3:
    """The 3-DOF model that fails (EvaluationFailure) for k3 above a threshold: a known failure region."""

    def __init__(self, model, k3_max):
        self.model, self.k3_max = model, k3_max

    def __getattr__(self, name):
        return getattr(self.model, name)

    def evaluate(self, values):
        from core.errors import EvaluationFailure

        if values.get("k3", 0.0) > self.k3_max:
            raise EvaluationFailure(f"k3 above {self.k3_max:g} N/m (planted failure)")
        return self.model.evaluate(values)


def _failing_problem():
    import dataclasses

    pb = problem(("k1", "k3", "m3"), MODES, spread=2.0)
    k3 = pb.space["k3"]
    # the upper ~30 % of ln k3's range fails
    limit = math.exp(math.log(k3.lower) + 0.7 * (math.log(k3.upper) - math.log(k3.lower)))
    return dataclasses.replace(pb, model=_FailsAboveK3(pb.model, limit))


def test_morris_leaves_out_failed_trajectories_and_names_the_reason():
    res = morris.analyze(_failing_problem(), n_trajectories=12, seed=3)
    assert res.n_failed > 0
    assert res.n_trajectories == 12 and 2 <= res.n_trajectories_used < 12
    assert "left out, not imputed" in res.missing
    assert res.failures[0]["reason"].endswith("(planted failure)") and res.failures[0]["count"] == res.n_failed
    # slip_brake_frequency = sqrt(k3/m3)/2pi does not see k1: its elementary effect stays exactly 0
    mu = dict(zip(res.targets, res.mu_star))
    assert mu["slip_brake_frequency"][0] == pytest.approx(0.0, abs=1e-9)


def test_sobol_says_what_it_imputed():
    res = sobol.analyze(_failing_problem(), n_base=16, seed=1)
    assert res.n_failed > 0 and "imputed with the median" in res.missing
    assert "planted failure" in res.failures[0]["reason"]


def test_null_direction_in_words():
    res = local.analyze(problem(("k1", "k3", "m1", "m2", "m3"), MODES, spread=2.0))
    (text,) = res.null_statements()
    # the null vector is (1,1,1,1,1)/sqrt(5) = 0.45 each (see the test above)
    assert text.startswith("Moving ") and text.count("by 0.45") == 5 and "cannot tell these apart" in text
    assert [p for p, _ in res.ranking()][:1] and len(res.ranking()) == 5
