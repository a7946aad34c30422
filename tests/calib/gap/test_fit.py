"""Residual layout, response surface and candidate fit against problems with known answers."""
from __future__ import annotations

import numpy as np
import pytest

from calib.gap.compare import Row
from calib.gap.fit import FLOOR_CORRELATION, Emulator, build_layout, fit_candidate


def _row(cond, key, measured, simulated, noise, floor):
    u = float(np.hypot(noise, floor))
    return Row(key.split("@")[0], cond, "F", key, "Hz", measured, simulated, u, (measured - simulated) / u, False,
               noise, floor)


def test_a_floor_shared_by_two_conditions_counts_less_than_twice():
    rows = [_row("c1", "stick_slip_frequency@F", 3.1, 3.0, 1e-6, 0.1),
            _row("c2", "stick_slip_frequency@F", 3.1, 3.0, 1e-6, 0.1)]
    lay = build_layout(rows, {})
    z = np.array([r.z for r in rows])
    zw = lay.whiten(z)
    # two rows, each z = 1, correlated 0.5 through the floor: chi2 2 / (1 + 0.5) = 4/3 witnesses, not 2
    assert float(zw @ zw) == pytest.approx(2.0 / (1.0 + FLOOR_CORRELATION), rel=1e-3)
    rows_indep = [_row("c1", "a@F", 3.1, 3.0, 0.1, 0.0), _row("c2", "a@F", 3.1, 3.0, 0.1, 0.0)]
    zw = build_layout(rows_indep, {}).whiten(np.array([1.0, 1.0]))
    assert float(zw @ zw) == pytest.approx(2.0, rel=1e-6)   # noise alone: independent


def test_emulator_reproduces_a_quadratic_exactly():
    em = Emulator(1)
    f = lambda s: np.array([1.0 + 2 * s - 0.5 * s * s, 3.0 - s])   # noqa: E731
    for s in (0.0, 1.0, 3.0, -1.0, 2.0):
        em.add([s], f(s))
    coef = em.coefficients()
    # five points, three terms: least squares with the 1e-3 curvature ridge; exact data to 0.5 %
    assert em.predict(coef, [1.7]) == pytest.approx(f(1.7), rel=5e-3)


def test_fit_recovers_a_known_direction_with_its_posterior():
    """Two features linear in s, measured at s = 1.3 with sigma 0.01: the fit returns s = 1.3 and
    sd = 1 / sqrt(sum (J / sigma)^2) (Gauss-Newton of a linear problem, exact)."""
    J = np.array([0.2, -0.1])
    v0 = np.array([10.0, 5.0])
    meas = v0 + 1.3 * J
    rows = [_row("c", f"stick_slip_frequency@F{i}", meas[i], v0[i], 0.01, 0.0) for i in range(2)]
    lay = build_layout(rows, {})
    em = Emulator(1)
    for s in (0.0, 1.0, 3.0):
        em.add([s], v0 + s * J)
    f = fit_candidate(lay, em, [(0.0, 10.0)], [(0.0, 4.5)])
    assert f.s[0] == pytest.approx(1.3, abs=1e-3)
    assert f.posterior_sd_s[0] == pytest.approx(1 / np.sqrt(np.sum((J / 0.01) ** 2)), rel=1e-2)
    assert f.chi2 == pytest.approx(0.0, abs=1e-3)
