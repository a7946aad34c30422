"""The local sensitivity takes its derivatives from a model's feature_jacobian hook where it has one."""
import numpy as np
import pytest

from calib.sensitivity import local
from tests.calib.test_objective_jacobian import Synthetic, problem


def test_local_analysis_uses_the_hook_and_says_how():
    p = problem(Synthetic())
    x = p.space.as_vector({"a": 1.3, "b": 0.7, "c": 0.9})
    res = local.analyze(p, x)
    assert res.methods["t1"] == "exact: by hand" and res.methods["t2"] == "exact: by hand"
    assert res.methods["t3"].startswith("central differences of the model")
    # normalized sensitivities of f1 = a b c: (p / f) df/dp = 1 for a and c (log), b / f * a c = 1 for b (lin)
    assert res.sensitivity[0] == pytest.approx(np.ones(3), rel=1e-12)
    # f3 = b by central differences (exact for a linear feature to round-off)
    assert res.sensitivity[2] == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)
    assert res.to_dict()["derivatives"] == res.methods
