"""Sensitivity and identifiability against closed forms of the 3-DOF."""
import math
import re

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


def test_sobol_names_the_reason_of_what_it_left_out():
    res = sobol.analyze(_failing_problem(), n_base=16, seed=1)
    assert res.n_failed > 0 and res.n_blocks_used < 16
    assert "planted failure" in res.failures[0]["reason"] and res.failures[0]["count"] == res.n_failed


def test_null_direction_in_words():
    """In percent changes of the parameters (issue 20: "internal units, ln p" meant nothing to an engineer):
    the null vector is (1,1,1,1,1)/sqrt(5) in ln p (see the test above), so every parameter moves by the
    same percentage, the largest scaled to 10 %."""
    res = local.analyze(problem(("k1", "k3", "m1", "m2", "m3"), MODES, spread=2.0))
    (text,) = res.null_statements()
    moves = re.findall(r"(k1|k3|m1|m2|m3) ([+-])10 %", text)
    assert sorted(p for p, _ in moves) == ["k1", "k3", "m1", "m2", "m3"] and len({sign for _, sign in moves}) == 1
    assert text.endswith("together change no fitted target (to first order): the targets cannot tell these apart.")
    assert "internal units" not in text and [p for p, _ in res.ranking()][:1] and len(res.ranking()) == 5


def test_a_parameter_is_said_to_change_no_target_only_when_it_does_not():
    """issue 20: B3.k.y was said to "not change any fitted target" and listed as one that would help mode A.
    k1 does not enter slip_brake_frequency = sqrt(k3/m3)/2pi (exact 0): fitted alone, k1 changes no target
    over its whole range; k3 and m3 do move it and only their ratio is fixed (a two-parameter statement)."""
    res = local.analyze(problem(("k1", "k3", "m3"), ["slip_brake_frequency"]))
    texts = res.null_statements()
    assert texts[0] == ("k1 does not change any fitted target (less than 0.1 sd over its whole range): the targets "
                        "cannot determine it.")
    assert res.reach_sd()["k1"] < 1e-6 and res.reach_sd()["k3"] > 1
    # k3 and m3 up (or down) by the same 10 %: k3/m3, hence the frequency, stays
    m = re.match(r"^(k3|m3) ([+-])10 % and (k3|m3) ([+-])10 % together change no fitted target", texts[1])
    assert len(texts) == 2 and m and {m[1], m[3]} == {"k3", "m3"} and m[2] == m[4]


def test_sobol_workers_and_the_nested_half_sample():
    pb = problem(("k1", "k3", "m3"), MODES, spread=2.0)
    one = sobol.analyze(pb, n_base=32, seed=1)
    two = sobol.analyze(pb, n_base=32, seed=1, workers=2)
    # independent deterministic evaluations: the same matrix whichever process evaluated a row
    assert np.array_equal(one.ST, two.ST) and np.array_equal(one.S1, two.S1)
    # Saltelli samples are nested: the first half of the 32-sample run is the 16-sample run
    half = sobol.analyze(pb, n_base=16, seed=1)
    assert np.array_equal(one.ST_half, half.ST)
    assert one.convergence == pytest.approx(np.max(np.abs(one.ST - half.ST), axis=1), abs=0)
    assert one.to_dict()["max_change_on_doubling"] == one.convergence.tolist()
    assert one.ST_conf.shape == one.ST.shape and np.all(one.ST_conf >= 0)


class _FailsWhereBIsLarge:
    """f = a, g = a + b; the evaluation fails for b > 0.7 (like a mode lost in a corner of a box)."""

    name = "fails"

    def __init__(self):
        from calib.problem.parameters import Parameter, ParameterSpace

        self.space = ParameterSpace((Parameter("a", "-", 0.5, 0.0, 1.0), Parameter("b", "-", 0.5, 0.0, 1.0)))

    @property
    def parameters(self):
        return self.space

    @property
    def features(self):
        return {"f": "-", "g": "-"}

    def evaluate(self, v):
        from core.errors import EvaluationFailure

        if v["b"] > 0.7:
            raise EvaluationFailure("b too large")
        return {"f": v["a"], "g": v["a"] + v["b"]}


def test_sobol_drops_the_blocks_of_failed_evaluations():
    from calib.problem.objective import Problem
    from calib.problem.targets import BoundTargets

    model = _FailsWhereBIsLarge()
    pb = Problem(model, model.space, BoundTargets(("f", "g"), ("f", "g"), ("-", "-"), (0.5, 1.0), (0.1, 0.1),
                                                  (1.0, 1.0), ("all", "all")))
    res = sobol.analyze(pb, n_base=64, seed=3)
    assert res.n_failed > 0 and 0 < res.n_blocks_used < 64
    # f depends on a alone: every A_B^(b) row repeats its A row, so ST(b) is exactly 0 on complete
    # blocks (a median fill of the failed rows made it positive)
    assert res.ST[0][1] == 0.0
    assert res.ST[0][0] == pytest.approx(1.0, abs=0.3)      # 1 up to the sampling noise of ~30 blocks
