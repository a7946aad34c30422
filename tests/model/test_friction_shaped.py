"""Velocity-shaped friction laws: closed forms, derivatives against finite differences, casadi = numpy."""
import casadi as ca
import numpy as np
import pytest

from core.errors import InputError
from model.friction import AdamsStepLaw, ExponentialLaw
from model.friction.shaped import OPERATING_SPEED, StribeckStepLaw, VelocityDecayLaw

ADAMS = AdamsStepLaw(0.34, 0.26, 0.06e-3, 1.8e-3)
EXPONENTIAL = ExponentialLaw(mag=0.26, fr=0.34 / 0.26, alfa=3 / 1.8e-3, beta=5 / 0.06e-3, epsi=1.0)
# speeds away from the laws' kinks (|v| = v_s, v_d, the onset) so central differences are smooth there
SPEEDS = np.array([-2.5e-2, -3e-3, -1e-3, -2e-5, 1e-5, 4e-5, 0.5e-3, 1.2e-3, 2.5e-3, 1e-2, 0.2])
LAWS = [VelocityDecayLaw(ADAMS, 40.0), VelocityDecayLaw(EXPONENTIAL, 40.0),
        StribeckStepLaw(0.34, 0.26, 0.06e-3, 2e-3, 0.05)]


@pytest.mark.parametrize("law", LAWS, ids=["decay-adams", "decay-exponential", "stribeck-step"])
def test_derivative_equals_finite_differences_and_casadi_equals_numpy(law):
    h = 1e-9   # m/s; central-difference truncation ~ h^2 mu''' , round-off ~ 1e-16/h: 1e-6 relative is ample
    fd = (law.mu(SPEEDS + h) - law.mu(SPEEDS - h)) / (2 * h)
    np.testing.assert_allclose(law.dmu_dv(SPEEDS), fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())
    v = ca.SX.sym("v")
    f = ca.Function("f", [v], [law.mu(v), law.dmu_dv(v)])
    for s in SPEEDS:
        mu, dmu = (float(x) for x in f(s))
        assert mu == pytest.approx(float(law.mu(s)), rel=1e-14, abs=1e-18)
        assert dmu == pytest.approx(float(law.dmu_dv(s)), rel=1e-12, abs=1e-12)


def test_decay_keeps_the_peak_and_decays_beyond_it():
    law = VelocityDecayLaw(EXPONENTIAL, 40.0)
    v_p, mu_p = EXPONENTIAL.peak()
    assert law.onset == v_p and law.peak() == (v_p, mu_p)
    below = np.linspace(-v_p, v_p, 9)
    np.testing.assert_array_equal(law.mu(below), EXPONENTIAL.mu(below))
    s = np.array([1e-3, 1e-2, 0.1])
    np.testing.assert_allclose(law.mu(s), EXPONENTIAL.mu(s) / (1 + 40.0 * (s - v_p)), rtol=1e-15)
    grid = np.linspace(0, 0.05, 20001)
    assert law.mu(grid).max() <= mu_p * (1 + 1e-12)
    with pytest.raises(InputError) as err:
        VelocityDecayLaw(ADAMS, -1.0)
    assert str(err.value) == "friction parameter 'delta': must be >= 0 s/m, got -1.0; use a decay in s/m, e.g. 20"


def test_stribeck_step_law_shape():
    law = StribeckStepLaw(0.34, 0.26, 0.06e-3, 2e-3, 0.05)
    assert float(law.mu(0.06e-3)) == pytest.approx(0.34, rel=1e-15)        # continuous at v_s
    assert float(law.mu(-0.06e-3)) == pytest.approx(-0.34, rel=1e-15)
    x = 20e-3   # m/s beyond v_s: the drop has decayed e^-10, the viscous rise is 0.05 s/m * x
    assert float(law.mu(0.06e-3 + x)) == pytest.approx(0.26 + 0.08 * np.exp(-10.0) + 0.05 * x, rel=1e-14)
    assert law.peak() == (0.06e-3, 0.34)
    steep = StribeckStepLaw(0.34, 0.26, 0.06e-3, 2e-3, 0.2)   # 0.26 + 0.2 (1 - 6e-5) > 0.34 at 1 m/s
    assert steep.peak() == (OPERATING_SPEED, pytest.approx(0.26 + 0.2 * (1 - 0.06e-3), rel=1e-12))
