"""Wire identification (section 4.2) and eq. (4.10): printed numbers and corrected ones."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.wire import (half_power_from_frf, static_friction_from_torque, wire_damping,
                             wire_from_two_resonances)
from core.errors import InputError


def test_printed_stiffness_scaling_is_reproduced():
    k = wire_from_two_resonances()   # thesis defaults: 26.5 Hz, 39.4 Hz, 10 kg, L_B = 0.33 m
    assert k.omega_b == pytest.approx(247.56, abs=0.005)          # printed "247.56 rad/s"
    assert k.axial_stiffness == pytest.approx(2.02e5, rel=0.005)  # eq. (4.5), printed to 3 digits
    assert k.k_b == pytest.approx(247.5575 ** 2 * 10, rel=1e-6)   # closed form omega^2 m
    # take A is consistent with k ~ 1/L only for L_A = k_B L_B / k_A = (39.4/26.5)^2 * 0.33 m
    assert k.length_a == pytest.approx((39.4 / 26.5) ** 2 * 0.33, rel=1e-12)
    assert k.length_a == pytest.approx(0.7295, abs=5e-5)
    # eq. (4.5) at the rig's 0.57 m (section 5.2)
    assert k.stiffness(0.57) == pytest.approx(2.0224e5 / 0.57, rel=1e-4)


def test_printed_damping_constant_lacks_the_mass():
    d = wire_damping()    # f1 38.5, f2 40.7, f0 39.4 Hz (section 4.2)
    assert d.eta == pytest.approx(2.2 / 39.4, rel=1e-12)           # eq. (4.8) = 0.05584
    # printed eq. (4.9): 25.08 L^-0.5 = eta*sqrt(AE), no mass (0.12 % off: rounding of eta/AE)
    assert d.printed_coefficient == pytest.approx(25.08, rel=2e-3)
    # eq. (4.7) gamma = eta sqrt(m k) with k = AE/L: the constant is sqrt(10) times larger
    assert d.gamma_coefficient == pytest.approx(25.08 * np.sqrt(10), rel=2e-3)
    assert d.gamma_coefficient == pytest.approx(79.41, abs=0.01)
    # the value for the rig model at 0.57 m, and what the printed law would have given
    assert d.damping(0.57) == pytest.approx(105.18, abs=0.01)
    assert d.printed_coefficient / np.sqrt(0.57) == pytest.approx(33.26, abs=0.01)


def test_eq_4_10_gives_0_328_not_0_34():
    mu = static_friction_from_torque()   # F 1100 N, p 7.8e5 Pa, r_p 30 mm, r_d 0.18 m, r_e 0.137 m
    assert mu == pytest.approx(1100 * 0.18 / (2 * np.pi * 0.03 ** 2 * 7.8e5 * 0.137), rel=1e-12)
    assert mu == pytest.approx(0.3277, abs=1e-4)
    assert abs(mu - 0.34) > 0.01     # the printed 0.34 is 3.7 % high
    # 0.34 would need F = 1141 N
    assert static_friction_from_torque(force=1141.4) == pytest.approx(0.34, abs=1e-4)


def test_two_known_lengths_fit_a_series_compliance():
    ae, cs = 2.0e5, 1.0e-6   # N, m/N: truth
    m = 10.0
    f = lambda L: np.sqrt(1 / (L / ae + cs) / m) / (2 * np.pi)
    k = wire_from_two_resonances(f(0.8), f(0.33), mass=m, length_b=0.33, length_a=0.8)
    assert k.axial_stiffness == pytest.approx(ae, rel=1e-10)
    assert k.series_compliance == pytest.approx(cs, rel=1e-8)
    assert k.stiffness(0.57) == pytest.approx(1 / (0.57 / ae + cs), rel=1e-10)


def test_half_power_from_an_sdof_frf():
    m, k = 10.0, 6.1285e5
    zeta = 0.028
    c = 2 * zeta * np.sqrt(k * m)
    f = np.linspace(30, 50, 20001)
    w = 2 * np.pi * f
    h = 1.0 / (-m * w ** 2 + 1j * w * c + k)
    hp = half_power_from_frf(f, h)
    # viscous SDOF: half-power points exact roots of |H|^2 = |H|max^2 / 2; eta = 2 zeta to O(zeta^2)
    wn = np.sqrt(k / m) / (2 * np.pi)
    assert hp.f0_hz == pytest.approx(wn * np.sqrt(1 - 2 * zeta ** 2), rel=1e-6)
    assert hp.eta == pytest.approx(2 * zeta, rel=2 * zeta ** 2 + 1e-4)
    # and eq. (4.7) then gives back the viscous damping: gamma = eta sqrt(m k)
    assert hp.eta * np.sqrt(m * k) == pytest.approx(c, rel=2e-3)


def test_bad_wire_input():
    with pytest.raises(InputError, match="half-power points: must satisfy f1 < f0 < f2"):
        wire_damping(41.0, 40.7, 39.4)
    with pytest.raises(InputError, match="mass: must be > 0 kg"):
        wire_from_two_resonances(mass=-1)
