"""Event-driven switch model against closed forms and an independent slip-phase integration."""
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from core.errors import InputError
from model.friction import ExponentialLaw, SwitchLaw
from model.reference import SdofParameters, sdof_system
from model.solve import simulate_switch
from tests.model.leine import leine_reference


def closed_form_period(m, k, N, v, mu_s, mu_k):
    """Undamped mass on belt with Coulomb friction (issue 2 acceptance):
    T = 2D/v + (2 pi - 2 atan(D w / v))/w, D = (mu_s - mu_k) N / k, w = sqrt(k/m)."""
    D, w = (mu_s - mu_k) * N / k, math.sqrt(k / m)
    return 2 * D / v + (2 * math.pi - 2 * math.atan(D * w / v)) / w


def stick_onsets(trajectory):
    return np.array([t for t, kind in trajectory.events if kind == "stick"])


def test_sdof_thesis_values_period_equals_closed_form():
    # section 2.2.1: v = 1 m/s, m = 2 kg, k = 10 kN/m, N = 10 kN, mu 0.5 -> 0.4 (Case A as the text words it)
    trajectory = simulate_switch(sdof_system(), SwitchLaw(0.5, 0.4), 1.5)
    periods = np.diff(stick_onsets(trajectory))
    T = closed_form_period(2.0, 1e4, 1e4, 1.0, 0.5, 0.4)
    assert T == pytest.approx(1 / 4.0257, rel=1e-4)  # Octave README: 4.026 Hz for this closed form
    assert len(periods) >= 3
    # 1e-6 relative (issue acceptance); the integrator runs at rtol 1e-10, events located to ~1e-15 s
    np.testing.assert_allclose(periods, T, rtol=1e-6)
    assert not trajectory.stick[np.searchsorted(trajectory.t, 0.52)]  # slipping just after break-away
    assert np.all(trajectory.v_rel[trajectory.stick] == 0.0)          # stick is exact, not a band


@given(m=st.floats(0.1, 50), k=st.floats(1e2, 1e6), N=st.floats(1.0, 1e5), v=st.floats(1e-3, 5.0),
       mu_s=st.floats(0.1, 1.0), ratio=st.floats(0.1, 0.95))
@settings(max_examples=25, deadline=None)
def test_sdof_period_property(m, k, N, v, mu_s, ratio):
    mu_k = ratio * mu_s
    # keep the stick phase within 50 oscillation periods: the solver caps its step at 1/8 of the
    # shortest period, so a stick of 1e6 periods would only cost time, not test anything new
    assume(2 * (mu_s - mu_k) * N / k / v < 50 * 2 * math.pi * math.sqrt(m / k))
    # and resolvable: v_rel dips below 0 by ~v (D w / v)^2 / 2 before re-stick; at D w / v < 1e-2 that
    # dip (< 5e-5 v) approaches the integrator's error (rtol 1e-10 on x' plus event location)
    assume((mu_s - mu_k) * N / k * math.sqrt(k / m) / v > 1e-2)
    T = closed_form_period(m, k, N, v, mu_s, mu_k)
    # start stuck at k x = mu_k N (inside the stick band, D/v before break-away): ~3 cycles for every case
    system = replace(sdof_system(SdofParameters(v=v, m=m, k=k, N=N)), x0=np.array([mu_k * N / k]))
    t_end = (mu_s - mu_k) * N / k / v + 3.2 * T
    trajectory = simulate_switch(system, SwitchLaw(mu_s, mu_k), t_end, t_eval=np.linspace(0, t_end, 50))
    periods = np.diff(stick_onsets(trajectory))
    assert len(periods) >= 2
    np.testing.assert_allclose(periods, T, rtol=1e-6)


def test_leine_1998_benchmark():
    # Leine, van Campen, de Kraker, van den Steen (1998): m = k = 1, F_s = 1, delta = 3, v_dr = 0.2,
    # slip friction F_s/(1 + delta |v_rel|) sgn(v_rel), stick while |k x| <= F_s.
    # Reference: the slip phase integrated on its own (DOP853, rtol 1e-13) from break-away (x = F_s/k,
    # x' = v_dr) to the first v_rel = 0 root; stick then lasts (F_s/k - x_restick)/v_dr.
    v_dr, delta = 0.2, 3.0
    period, t_slip, x_restick = leine_reference(v_dr, delta)

    system = sdof_system(SdofParameters(v=v_dr, m=1.0, k=1.0, N=1.0))
    trajectory = simulate_switch(system, SwitchLaw(mu_s=1.0, mu_k=1.0, delta=delta), 40.0)
    events = trajectory.events
    slips = np.array([t for t, kind in events if kind == "slip"])
    sticks = stick_onsets(trajectory)
    assert [kind for _, kind in events[:4]] == ["slip", "stick", "slip", "stick"]
    assert slips[0] == pytest.approx(5.0, rel=1e-12)  # x = v_dr t reaches F_s/k = 1 at t = 5
    np.testing.assert_allclose(sticks - slips[:len(sticks)], t_slip, rtol=1e-7)
    np.testing.assert_allclose(np.diff(sticks), period, rtol=1e-7)
    i = np.searchsorted(trajectory.t, sticks[0])
    assert trajectory.x[i, 0] == pytest.approx(x_restick + v_dr * (trajectory.t[i] - sticks[0]), abs=1e-8)
    assert abs(x_restick) <= 1.0  # the spring force at re-stick is inside the static band
    # the numbers themselves, for the record (this reference): period 12.0010 s, slip 4.2960 s, x_r = -0.5410
    assert (period, t_slip, x_restick) == pytest.approx((12.0010, 4.2960, -0.5410), abs=2e-4)


def test_three_dof_switch_runs_and_conserves_stick_constraint():
    from model.reference import three_dof_system
    trajectory = simulate_switch(three_dof_system(), SwitchLaw(mu_s=1.25 * 0.402, mu_k=0.402), 0.3)
    stick = trajectory.stick
    np.testing.assert_allclose(trajectory.v[stick, 1], trajectory.v[stick, 2], atol=1e-9)
    assert trajectory.events[0][1] == "slip"
    # break-away when the quasi-static drive force reaches the static friction mu_s N:
    # 4310 sin(2 pi t) ~ 0.5025 * 7200 -> t ~ 0.157 s (inertia and the suspension shift it slightly)
    t_break = trajectory.events[0][0]
    assert 0.12 < t_break < 0.2


def test_switch_solver_rejects_a_smooth_law():
    with pytest.raises(InputError, match="event-driven integration needs the switch law"):
        simulate_switch(sdof_system(), ExponentialLaw(), 1.0)
