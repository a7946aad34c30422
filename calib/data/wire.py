"""Wire identification of thesis section 4.2 and the static friction of eq. (4.10).

What the printed numbers give (pinned in ``tests/calib/data/test_wire.py``):

* eq. (4.4)-(4.5): ``omega_0,B = 2*pi*39.4 = 247.56 rad/s`` (correct), ``k_B = omega^2 m =
  612.9 kN/m``, ``k_B L_B = 2.022e5 N`` with L_B = 0.33 m: eq. (4.5) ``k_x = 2.02e5 / L_x`` is
  self-consistent (N/m with L in m).
* Take A (26.5 Hz) is never used in print. With the same mass, ``k_A = 277.2 kN/m`` and the
  scaling ``k L = AE`` imply ``L_A = k_B L_B / k_A = 0.7295 m`` -- the two resonances are
  consistent with eq. (4.3) only if take A was that long; the thesis does not print L_A. With
  L_A known, :func:`wire_from_two_resonances` also fits a series compliance (fixtures, beam).
* eq. (4.8): ``eta_0 = (40.7 - 38.5)/39.4 = 0.05584``.
* eq. (4.9) is wrong by ``sqrt(m)``: ``gamma = eta_0 sqrt(m k)`` with ``k = 2.022e5/L`` gives
  ``gamma_x = eta_0 sqrt(m * 2.022e5) L^-0.5 = 79.4 L^-0.5`` N s/m; the printed 25.08 equals
  ``eta_0 sqrt(2.022e5)`` (25.11), i.e. the 10 kg was dropped. The exponent -0.5 is right.
* At the rig's 0.57 m (section 5.2): ``k = 354.8 kN/m`` (354.8 N/mm) and
  ``gamma = 105.2 N s/m`` (the printed law would give 33.2 N s/m). Use these in the rig model.
  Note that the viscous equivalent ``gamma = eta k / omega_0`` is exact only at the test
  resonance with the 10 kg mass; in the rig the wire sees another mass, so the damping is a
  best estimate, not a measurement.
* eq. (4.10): ``F r_d / (2 pi r_p^2 p r_e) = 1100*0.18/(2*2205.4*0.137) = 0.328``, printed 0.34
  (3.7 % high; 0.34 would need F = 1141 N or r_e = 0.132 m). The text calls it mu_k but the
  maximum force before slip gives the *static* coefficient (section 5.3 uses it as mu_s = 0.34).
  The rig model should use 0.328 unless the thesis's 0.34 is wanted for comparison with its
  ADAMS runs.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError


def _positive(name, value, unit):
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise InputError(name, f"must be > 0 {unit}", value, f"give {name} in {unit}")
    return value


@dataclass(frozen=True)
class WireStiffness:
    """k_b N/m at length_b m; axial_stiffness = k_b * L_b = A E, N; series_compliance m/N (0
    unless fitted from two known lengths); length_a m implied by take A (or given)."""

    frequency_a_hz: float
    frequency_b_hz: float
    mass: float
    length_b: float
    omega_b: float
    k_a: float
    k_b: float
    axial_stiffness: float
    length_a: float
    series_compliance: float

    def stiffness(self, length) -> float:
        """k N/m of a wire of ``length`` m: ``1 / (L / AE + series_compliance)``."""
        length = _positive("length", length, "m")
        return 1.0 / (length / self.axial_stiffness + self.series_compliance)


def wire_from_two_resonances(f_a: float = 26.5, f_b: float = 39.4, *, mass: float = 10.0,
                             length_b: float = 0.33, length_a: float | None = None) -> WireStiffness:
    """Eq. (4.4)-(4.5): ``k = (2 pi f)^2 m`` and ``k L = A E``.

    Without ``length_a`` the scaling uses take B (as the thesis) and reports the length of take A
    that the scaling implies. With ``length_a`` both takes fit ``1/k = L/AE + c_s`` (a series
    compliance c_s of the fixtures).
    """
    f_a, f_b = _positive("f_a", f_a, "Hz"), _positive("f_b", f_b, "Hz")
    mass, length_b = _positive("mass", mass, "kg"), _positive("length_b", length_b, "m")
    w_a, w_b = 2 * np.pi * f_a, 2 * np.pi * f_b
    k_a, k_b = w_a ** 2 * mass, w_b ** 2 * mass
    if length_a is None:
        ae = k_b * length_b
        return WireStiffness(f_a, f_b, mass, length_b, w_b, k_a, k_b, ae, ae / k_a, 0.0)
    length_a = _positive("length_a", length_a, "m")
    if np.isclose(length_a, length_b):
        raise InputError("length_a", "must differ from length_b", length_a, "give the length of take A")
    inv_ae = (1 / k_a - 1 / k_b) / (length_a - length_b)
    if inv_ae <= 0:
        raise InputError("length_a", "longer wire must resonate lower", (length_a, f_a),
                         "check which take is which")
    return WireStiffness(f_a, f_b, mass, length_b, w_b, k_a, k_b, 1 / inv_ae, length_a,
                         1 / k_b - length_b * inv_ae)


@dataclass(frozen=True)
class WireDamping:
    """eta_0 (-) from the half-power band; gamma_coefficient N s/m * m^0.5 so that
    ``gamma(L) = gamma_coefficient * L**-0.5`` (eq. 4.7 with k = AE/L); printed_coefficient is
    the thesis's formula without the mass (eq. 4.9 as printed), for comparison only."""

    eta: float
    f1_hz: float
    f2_hz: float
    f0_hz: float
    mass: float
    gamma_coefficient: float
    printed_coefficient: float

    def damping(self, length) -> float:
        """gamma N s/m of a wire of ``length`` m."""
        return self.gamma_coefficient / np.sqrt(_positive("length", length, "m"))


def wire_damping(f1: float = 38.5, f2: float = 40.7, f0: float = 39.4, *,
                 stiffness: WireStiffness | None = None) -> WireDamping:
    """Eq. (4.7)-(4.8): ``eta_0 = (f2 - f1)/f0`` and ``gamma = eta_0 sqrt(m k)``, k = AE/L."""
    f1, f2, f0 = (_positive(n, v, "Hz") for n, v in (("f1", f1), ("f2", f2), ("f0", f0)))
    if not f1 < f0 < f2:
        raise InputError("half-power points", "must satisfy f1 < f0 < f2", (f1, f0, f2),
                         "give the -3 dB points either side of the peak")
    stiffness = stiffness or wire_from_two_resonances()
    eta = (f2 - f1) / f0
    ae = stiffness.axial_stiffness
    return WireDamping(eta, f1, f2, f0, stiffness.mass, eta * np.sqrt(stiffness.mass * ae), eta * np.sqrt(ae))


@dataclass(frozen=True)
class WireIdentification:
    """What ``calib wire-id`` reports: the wire ``stiffness`` and ``damping`` fitted to the two takes,
    evaluated at ``length`` m, and eq. (4.10)'s static friction with the printed inputs (``mu_s``)."""

    stiffness: WireStiffness
    damping: WireDamping
    length: float
    mu_s: float

    def to_dict(self) -> dict:
        """The ``calib wire-id --json`` document (SI values)."""
        k, c = self.stiffness, self.damping
        return {"omega_b_rad_per_s": k.omega_b, "k_a_n_per_m": k.k_a, "k_b_n_per_m": k.k_b,
                "axial_stiffness_n": k.axial_stiffness, "implied_length_a_m": k.length_a,
                "series_compliance_m_per_n": k.series_compliance, "eta_0": c.eta,
                "gamma_coefficient_ns_per_m_sqrt_m": c.gamma_coefficient,
                "printed_gamma_coefficient_without_mass": c.printed_coefficient,
                "length_m": self.length, "k_n_per_m": k.stiffness(self.length),
                "gamma_ns_per_m": c.damping(self.length), "mu_s_eq_4_10": self.mu_s}


def identify_wire(f_a: float, f_b: float, f1: float, f2: float, *, mass: float, length_b: float,
                  length_a: float | None, length: float) -> WireIdentification:
    """Section 4.2 from the two takes' resonances ``f_a``, ``f_b`` (Hz) and take B's half-power points
    ``f1``, ``f2`` (Hz), evaluated at ``length`` m (see :func:`wire_from_two_resonances`,
    :func:`wire_damping`)."""
    k = wire_from_two_resonances(f_a, f_b, mass=mass, length_b=length_b, length_a=length_a)
    c = wire_damping(f1, f2, k.frequency_b_hz, stiffness=k)
    return WireIdentification(k, c, length, static_friction_from_torque())


@dataclass(frozen=True)
class HalfPower:
    """From an FRF magnitude: f0 (peak, parabolic), f1, f2 (-3 dB, interpolated), eta = (f2-f1)/f0."""

    f0_hz: float
    f1_hz: float
    f2_hz: float
    eta: float


def half_power_from_frf(frequency_hz, frf) -> HalfPower:
    """Half-power points of the largest peak of ``|frf|`` : (n,) over ``frequency_hz`` : (n,) Hz."""
    f = np.asarray(frequency_hz, dtype=float)
    a = np.abs(np.asarray(frf))
    if f.shape != a.shape or f.size < 5 or np.any(np.diff(f) <= 0):
        raise InputError("frf", "needs >= 5 points on an increasing frequency axis", f.shape,
                         "pass matching frequency and FRF arrays")
    k = int(np.argmax(a))
    if k == 0 or k == f.size - 1:
        raise InputError("frf", "peak must lie inside the frequency range", float(f[k]),
                         "widen the frequency range around the resonance")
    level = a[k] / np.sqrt(2.0)
    lo = np.flatnonzero(a[:k] < level)
    hi = np.flatnonzero(a[k:] < level)
    if lo.size == 0 or hi.size == 0:
        raise InputError("frf", "both half-power points must be inside the range", None,
                         "widen the frequency range around the resonance")
    i, j = lo[-1], k + hi[0]
    f1 = np.interp(level, [a[i], a[i + 1]], [f[i], f[i + 1]])
    f2 = np.interp(level, [a[j], a[j - 1]], [f[j], f[j - 1]])
    l0, l1, l2 = np.log(a[k - 1:k + 2])
    denom = l0 - 2 * l1 + l2
    delta = 0.5 * (l0 - l2) / denom if denom != 0 else 0.0
    f0 = f[k] + delta * 0.5 * (f[k + 1] - f[k - 1])
    return HalfPower(float(f0), float(f1), float(f2), float((f2 - f1) / f0))


def static_friction_from_torque(force: float = 1100.0, pressure: float = 7.8e5, piston_radius: float = 0.030,
                                disc_radius: float = 0.18, effective_radius: float = 0.137) -> float:
    """Eq. (4.10): ``mu_s = F r_d / (2 (pi r_p^2 p) r_e)`` (two pad faces). Units N, Pa, m."""
    force = _positive("force", force, "N")
    pressure = _positive("pressure", pressure, "Pa")
    r_p = _positive("piston_radius", piston_radius, "m")
    r_d = _positive("disc_radius", disc_radius, "m")
    r_e = _positive("effective_radius", effective_radius, "m")
    return 0.5 * force * r_d / (np.pi * r_p ** 2 * pressure * r_e)
