import math

import numpy as np
import pytest

from calib.problem.parameters import Parameter, ParameterSpace
from core.errors import InputError


def space():
    return ParameterSpace((Parameter("k", "N/m", 1e4, 1e3, 1e5, "log"), Parameter("mu", "dimensionless", 0.4, 0.1, 1.0)),
                          ties={"k2": "k"})


def test_vector_round_trip_log_and_lin():
    s = space()
    values = {"k": 2.5e4, "mu": 0.3}
    x = s.as_vector(values)
    # log parameter is ln(value) internally (definition), linear one is the value itself
    assert x[0] == pytest.approx(math.log(2.5e4), rel=1e-15)
    assert x[1] == 0.3
    back = s.with_values(x)
    assert back == pytest.approx({"k": 2.5e4, "mu": 0.3, "k2": 2.5e4}, rel=1e-13)


def test_bounds_internal_and_si():
    lo, hi = space().bounds()
    np.testing.assert_allclose(lo, [math.log(1e3), 0.1])
    np.testing.assert_allclose(space().bounds(internal=False)[1], [1e5, 1.0])


def test_tie_follows_leader():
    assert space().nominal()["k2"] == 1e4


def test_log_scale_needs_positive_lower_bound():
    with pytest.raises(InputError, match="a log-scale parameter needs lower > 0"):
        Parameter("c", "N*s/m", 1.0, 0.0, 10.0, "log")


def test_tie_to_unknown_leader_is_named():
    with pytest.raises(InputError, match="the leader must be a free parameter"):
        ParameterSpace((Parameter("a", "N", 1, 0, 2),), ties={"b": "zz"})


def test_wrong_vector_length():
    with pytest.raises(InputError, match=r"must have shape \(2,\)"):
        space().with_values([1.0])
