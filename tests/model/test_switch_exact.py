"""The exact (closed-form) switch-law path on the thesis's SDOF mass on belt: closed forms and the Leine benchmark."""
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from core.errors import InputError
from model.friction import SwitchLaw
from model.reference import SdofParameters, sdof_system, three_dof_system
from model.solve.switch_exact import from_reference, simulate_exact
from tests.model.leine import leine_reference


@pytest.fixture(autouse=True)
def _one_thread():
    with threadpool_limits(1):
        yield


def closed_form_period(m, k, N, v, mu_s, mu_k):
    """Undamped mass on belt, Coulomb friction: T = 2D/v + (2 pi - 2 atan(D w / v))/w,
    D = (mu_s - mu_k) N / k, w = sqrt(k/m) (the same closed form as tests/model/test_event_driven.py)."""
    D, w = (mu_s - mu_k) * N / k, math.sqrt(k / m)
    return 2 * D / v + (2 * math.pi - 2 * math.atan(D * w / v)) / w


def _run(system, law, t_end, n=1001):
    cs, fr, X0 = from_reference(system, law)
    return simulate_exact(cs, fr, np.linspace(0.0, t_end, n), X0)


def test_sdof_period_equals_the_closed_form_to_round_off():
    # sec. 2.2.1: m = 2 kg, k = 10 kN/m, N = 10 kN, v = 1 m/s, mu 0.5 -> 0.4 (4.026 Hz). The exact path has
    # no integrator: 1e-11 relative (the event roots are located to ~1e-14 s; the integrator path of
    # model.solve.event_driven is held to 1e-6 for the same case)
    run = _run(sdof_system(), SwitchLaw(0.5, 0.4), 1.5)
    sticks = np.array([e.t for e in run.events if e.kind == "stick"])
    slips = np.array([e.t for e in run.events if e.kind == "slip"])
    T = closed_form_period(2.0, 1e4, 1e4, 1.0, 0.5, 0.4)
    assert len(sticks) >= 3
    np.testing.assert_allclose(np.diff(sticks), T, rtol=1e-11)
    # break-away when k x = mu_s N with x = v t from rest at x = 0: t = mu_s N / (k v) = 0.5 s (closed form)
    assert slips[0] == pytest.approx(0.5, abs=1e-12)
    # stuck samples move with the belt exactly: x' = v (constraint, not a band)
    stuck = run.modes[:, 0] == 0
    np.testing.assert_allclose(run.X[stuck, 1] / math.sqrt(2.0), 1.0, rtol=0, atol=1e-12)


@given(m=st.floats(0.1, 50), k=st.floats(1e2, 1e6), N=st.floats(1.0, 1e5), v=st.floats(1e-3, 5.0),
       mu_s=st.floats(0.1, 1.0), ratio=st.floats(0.1, 0.95))
@settings(max_examples=25, deadline=None)
def test_sdof_period_property(m, k, N, v, mu_s, ratio):
    # the same ranges as the integrator path's property test, 1e-9 relative instead of 1e-6 (the re-stick dip
    # rule there, D w / v > 1e-2, is kept: below it the dip is shallower than 5e-5 v, still resolved here,
    # but the closed-form period's atan term then cancels to that level)
    mu_k = ratio * mu_s
    assume(2 * (mu_s - mu_k) * N / k / v < 50 * 2 * math.pi * math.sqrt(m / k))
    assume((mu_s - mu_k) * N / k * math.sqrt(k / m) / v > 1e-2)
    T = closed_form_period(m, k, N, v, mu_s, mu_k)
    system = replace(sdof_system(SdofParameters(v=v, m=m, k=k, N=N)), x0=np.array([mu_k * N / k]))
    t_end = (mu_s - mu_k) * N / k / v + 3.2 * T
    run = _run(system, SwitchLaw(mu_s, mu_k), t_end, n=50)
    sticks = np.array([e.t for e in run.events if e.kind == "stick"])
    assert len(sticks) >= 3
    np.testing.assert_allclose(np.diff(sticks), T, rtol=1e-9)


def test_leine_1998_decaying_friction_benchmark():
    # Leine, van Campen, de Kraker, van den Steen (1998): m = k = 1, F_s = 1, delta = 3, v_dr = 0.2, slip
    # friction F_s/(1 + delta |v_rel|). Reference: the slip phase integrated on its own (DOP853, rtol 1e-13)
    # from break-away (x = F_s/k, x' = v_dr) to v_rel = 0; stick then lasts (F_s/k - x_restick)/v_dr (as in
    # tests/model/test_event_driven.py). Through the new path: stick phases closed form, the decaying slip
    # phases integrated at rtol 1e-12 (model.solve.switch_decay); 1e-9 relative (measured 4e-13).
    v_dr, delta = 0.2, 3.0
    period, t_slip, x_restick = leine_reference(v_dr, delta)
    run = _run(sdof_system(SdofParameters(v=v_dr, m=1.0, k=1.0, N=1.0)), SwitchLaw(mu_s=1.0, mu_k=1.0, delta=delta), 40.0)
    kinds = [e.kind for e in run.events]
    slips = np.array([e.t for e in run.events if e.kind == "slip"])
    sticks = np.array([e.t for e in run.events if e.kind == "stick"])
    assert kinds[:4] == ["slip", "stick", "slip", "stick"]
    assert slips[0] == pytest.approx(5.0, abs=1e-11)        # x = v_dr t reaches F_s/k = 1 at t = 5 (stick: closed form)
    np.testing.assert_allclose(sticks - slips[:len(sticks)], t_slip, rtol=1e-9)
    np.testing.assert_allclose(np.diff(sticks), period, rtol=1e-9)
    # the re-stick position: x at the first stick onset (mass-normalised q = x here, m = 1)
    first = next(e for e in run.events if e.kind == "stick")
    assert first.X_plus[0] == pytest.approx(x_restick, abs=1e-9)


def test_exact_path_refuses_a_time_varying_drive():
    with pytest.raises(InputError, match="constant force and surface speed"):
        from_reference(three_dof_system(), SwitchLaw(0.5, 0.4))      # the 3-DOF drive force is a sine ramp
