"""The Leine et al. (1998) decaying-friction SDOF benchmark's reference, shared by the tests of both
switch-law paths (the integrator, tests/model/test_event_driven.py; the exact path,
tests/model/test_switch_exact.py).

m = k = 1, F_s = 1, slip friction F_s / (1 + delta |v_rel|) sgn(v_rel), stick while |k x| <= F_s, belt
speed v_dr. The slip phase is integrated on its own (DOP853, rtol 1e-13) from break-away (x = F_s/k,
x' = v_dr) to the first v_rel = 0 root; stick then lasts (F_s/k - x_restick) / v_dr.
"""
from __future__ import annotations

from scipy.integrate import solve_ivp


def leine_reference(v_dr: float = 0.2, delta: float = 3.0) -> tuple[float, float, float]:
    """(period s, slip duration s, x at re-stick) of the benchmark's limit cycle."""
    def slip(t, y):
        return [y[1], -y[0] + 1.0 / (1.0 + delta * (v_dr - y[1]))]

    def restick(t, y):
        return y[1] - v_dr
    restick.terminal, restick.direction = True, 1
    ref = solve_ivp(slip, (0, 50), [1.0, v_dr], method="DOP853", rtol=1e-13, atol=1e-15, events=restick,
                    first_step=1e-3)
    t_slip, x_restick = ref.t_events[0][0], ref.y_events[0][0][0]
    return t_slip + (1.0 - x_restick) / v_dr, t_slip, x_restick
