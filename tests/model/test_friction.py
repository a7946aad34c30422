"""Friction laws: odd symmetry, limits, continuity, peaks, derivatives against finite differences."""
import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.errors import InputError
from model.friction import AdamsStepLaw, ExponentialLaw, GaussianStribeckLaw, LuGreLaw, SwitchLaw, adams_step

SMOOTH = [ExponentialLaw(), ExponentialLaw(mag=0.4, fr=1.25, alfa=5, beta=100, epsi=1), AdamsStepLaw(),
          GaussianStribeckLaw()]
# LuGre's steady-state curve jumps at 0 like the switch law (its smoothness lives in the bristle state)
ALL = SMOOTH + [LuGreLaw(), SwitchLaw(), SwitchLaw(1.0, 1.0, 3.0)]
speeds = st.floats(min_value=1e-7, max_value=10.0, allow_nan=False)


@pytest.mark.parametrize("law", ALL, ids=lambda l: type(l).__name__)
@given(v=speeds)
@settings(max_examples=60, deadline=None)
def test_odd_and_dissipative(law, v):
    # the project convention: mu has the sign of v_rel, so mu(v)*v >= 0 and mu(-v) = -mu(v) exactly
    assert float(law.mu(-v)) == pytest.approx(-float(law.mu(v)), abs=1e-15)
    assert float(law.mu(v)) * v >= 0


@pytest.mark.parametrize("law,limit", [
    (ExponentialLaw(mag=0.402), 0.402),          # Appendix B: -> mag at large speed
    (AdamsStepLaw(), 0.26),                      # eq. (5.2): mu_d beyond v_d
    (GaussianStribeckLaw(a1=0.08, a4=0.26), 0.26),
    (LuGreLaw(mu_c=0.26), 0.26),
    (SwitchLaw(0.5, 0.4), 0.4),
], ids=lambda x: type(x).__name__ if not isinstance(x, float) else str(x))
def test_limit_at_large_speed(law, limit):
    assert float(law.mu(5.0)) == pytest.approx(limit, rel=1e-9)


@pytest.mark.parametrize("law", SMOOTH, ids=lambda l: type(l).__name__)
@given(v=st.floats(min_value=-5e-2, max_value=5e-2, allow_nan=False))
@settings(max_examples=80, deadline=None)
def test_derivative_matches_central_difference(law, v):
    h = 1e-9
    if isinstance(law, AdamsStepLaw) and min(abs(abs(v) - law.v_s), abs(abs(v) - law.v_d)) < 10 * h:
        return  # STEP's second derivative jumps at its ends; the first is continuous (tested below)
    fd = (float(law.mu(v + h)) - float(law.mu(v - h))) / (2 * h)
    scale = max(1.0, abs(fd))
    assert float(law.dmu_dv(v)) == pytest.approx(fd, abs=2e-4 * scale)


@pytest.mark.parametrize("law", SMOOTH, ids=lambda l: type(l).__name__)
def test_continuous_through_zero_and_breakpoints(law):
    # continuity: a jump would show as a step larger than slope*dv on a fine grid
    v = np.linspace(-3e-3, 3e-3, 600_001)
    mu = np.asarray(law.mu(v))
    slope = np.max(np.abs(np.asarray(law.dmu_dv(v))))
    assert np.max(np.abs(np.diff(mu))) <= slope * (v[1] - v[0]) * 1.01


def test_exponential_peak_is_not_fr_times_mag():
    # Octave README (shared/reference): with alfa=50, beta=1000 rise and decay overlap; peak 0.4747 (SDOF
    # mag 0.4) and 0.4771 (3-DOF mag 0.402), i.e. 1.187*mag, not fr*mag = 1.25*mag. Tolerance: the Octave
    # values are printed to 4 digits.
    assert ExponentialLaw(mag=0.4).peak()[1] == pytest.approx(0.4747, abs=5e-5)
    assert ExponentialLaw(mag=0.402).peak()[1] == pytest.approx(0.4771, abs=5e-5)
    v_pk, mu_pk = ExponentialLaw(mag=0.4).peak()
    grid = np.linspace(0, 5 * v_pk, 100_001)
    assert mu_pk == pytest.approx(np.max(ExponentialLaw(mag=0.4).mu(grid)), rel=1e-9)


def test_exponential_printed_eq_2_2_differs_from_code():
    # eq. (2.2) as printed: mu_k*[1 - e^{-beta s}(1 + (fr-1) e^{-alfa s})] -> mu_k*(1-fr) < 0 just above 0;
    # the code's law (implemented) is >= 0 there.
    law = ExponentialLaw(mag=0.4, fr=1.25)
    s = abs(law.epsi * 1e-9)
    printed = 0.4 * (1 - np.exp(-law.beta * s) * (1 + 0.25 * np.exp(-law.alfa * s)))
    assert printed < 0 < float(law.mu(1e-9))


def test_adams_law_has_the_listed_properties():
    # eq. (5.2) properties as listed under it, in ADAMS's sign: mu(-v_s)=mu_s, mu(v_s)=-mu_s, mu(0)=0,
    # mu(-v_d)=mu_d, mu(v_d)=-mu_d
    law = AdamsStepLaw()
    vs, vd = law.v_s, law.v_d
    got = law.mu_adams(np.array([-vs, vs, 0.0, -vd, vd]))
    np.testing.assert_allclose(got, [0.34, -0.34, 0.0, 0.26, -0.26], atol=1e-15)
    assert law.peak() == (vs, 0.34)
    assert np.max(law.mu(np.linspace(0, 5 * vd, 10001))) <= 0.34 + 1e-15


def test_adams_step_matches_its_definition():
    # STEP(x, x0, h0, x1, h1) = h0 + (h1-h0) d^2 (3-2d), d = (x-x0)/(x1-x0): midpoint gives the mean
    val, der = adams_step(np.array([0.0, 0.5, 1.0, 2.0]), 0.0, 1.0, 1.0, 3.0)
    np.testing.assert_allclose(val, [1.0, 2.0, 3.0, 3.0])
    np.testing.assert_allclose(der, [0.0, 3.0, 0.0, 0.0])  # d/dx at midpoint: (h1-h0)*6*0.25 = 3


@pytest.mark.parametrize("law", ALL, ids=lambda l: type(l).__name__)
def test_casadi_expression_equals_numpy(law):
    v = ca.SX.sym("v")
    f = ca.Function("f", [v], [law.mu(v), law.dmu_dv(v)])
    for value in (-2e-3, -5e-5, 1e-5, 3e-4, 0.1):
        mu, dmu = f(value)
        assert float(mu) == pytest.approx(float(law.mu(value)), rel=1e-12, abs=1e-15)
        assert float(dmu) == pytest.approx(float(law.dmu_dv(value)), rel=1e-9, abs=1e-12)


def test_switch_law_is_set_valued_at_zero():
    assert SwitchLaw(0.5, 0.4).mu_set(0.0) == (-0.5, 0.5)
    assert SwitchLaw(0.5, 0.4).mu_set(0.1) == (0.4, 0.4)


def test_lugre_steady_state_is_the_curve():
    # at steady sliding dz/dt = 0: z = g(v)/sigma0 * sign(v), so mu_state = g(v)*sign(v) + sigma2*v = mu(v)
    law = LuGreLaw(sigma2=0.01)
    for v in (-2e-3, 1e-4, 5e-3):
        z = np.sign(v) * law.g(v) / law.sigma0
        assert law.dz_dt(v, z) == pytest.approx(0.0, abs=1e-12)
        assert law.mu_state(v, z) == pytest.approx(float(law.mu(v)), rel=1e-12)


@pytest.mark.parametrize("make,message", [
    (lambda: ExponentialLaw(fr=0.9), "friction parameter 'fr': must be >= 1 (static >= kinetic), got 0.9;"),
    (lambda: AdamsStepLaw(v_s=2e-3), "friction parameter 'v_d': must be > v_s = 0.002 m/s, got 0.0018;"),
    (lambda: SwitchLaw(0.3, 0.4), "friction parameter 'mu_k': must be in [0, mu_s = 0.3], got 0.4;"),
])
def test_bad_parameters_are_named(make, message):
    with pytest.raises(InputError) as err:
        make()
    assert str(err.value).startswith(message)


def test_lugre_presliding_is_elastic_and_steady_slope_matches_fd():
    # pre-sliding: from z = 0 a small displacement dx gives z ~ dx, so mu ~ sigma0*dx (no slip yet)
    law = LuGreLaw(sigma1=0.0)
    z, v, dt = 0.0, 1e-6, 1e-6
    for _ in range(100):       # dx = 1e-10 m
        z += law.dz_dt(v, z) * dt
    assert law.mu_state(v, z) == pytest.approx(law.sigma0 * 1e-10, rel=1e-3)
    for v in (2e-4, 1e-3, 4e-3):  # steady curve slope away from 0, central difference
        h = 1e-9
        fd = (float(law.mu(v + h)) - float(law.mu(v - h))) / (2 * h)
        assert float(law.dmu_dv(v)) == pytest.approx(fd, rel=1e-5, abs=1e-7)  # FD round-off ~ 3e-8
