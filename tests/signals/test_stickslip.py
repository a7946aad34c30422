"""Stick-slip analysis against signals whose stick-slip is known by construction."""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from signals.stickslip import analyze_force, analyze_relative_velocity
from core.errors import InputError

DATA = Path(__file__).parents[1] / "data" / "octave_sdof"


def half_sine_stick_slip(t, stick, slip, amplitude, phase=0.0):
    """v_rel = 0 in stick, amplitude*sin(pi*s/slip) in slip; period = stick + slip; m/s."""
    s = np.mod(t + phase, stick + slip)
    return np.where(s < stick, 0.0, amplitude * np.sin(np.pi * np.clip(s - stick, 0, slip) / slip))


# synthetic truth: stick 0.18 s, slip 0.02 s, slip peak 0.1 m/s, tolerance 1 mm/s, 10 kHz
STICK, SLIP, AMP, TOL = 0.18, 0.02, 0.1, 1e-3
# with a tolerance the measured slip is shorter by 2*tau, tau = time the half sine spends below TOL
TAU = SLIP / np.pi * np.arcsin(TOL / AMP)


def test_known_periodic_stick_slip_is_recovered():
    t = np.arange(0, 2.0, 1e-4)
    v = half_sine_stick_slip(t, STICK, SLIP, AMP, phase=0.037)
    r = analyze_relative_velocity(t, v, TOL, crossing="linear")
    assert r.has_stick_slip
    # period 0.2 s by construction; the crossing is interpolated, so far better than 1e-4 s / 0.2 s
    # (sample quantisation); the residual is the half sine's curvature inside one sample (<1e-6)
    assert r.period_s == pytest.approx(STICK + SLIP, rel=1e-6)
    assert r.frequency_hz == pytest.approx(5.0, rel=1e-6)
    # stick:slip ratio (0.18 + 2 tau)/(0.02 - 2 tau); linear interpolation of a sine within one
    # sample of 1e-4 s where v ~ 1e-3 m/s: error < 1e-3 relative on the 0.02 s slip
    assert r.stick_slip_ratio == pytest.approx((STICK + 2 * TAU) / (SLIP - 2 * TAU), rel=1e-3)
    # peak |v_rel| in slip is the sampled maximum of the half sine: within 1 - cos(pi*dt/slip)
    assert r.slip_velocity_amplitude == pytest.approx(AMP, rel=1.5e-4)
    assert r.period_spread < 1e-6
    # 10 periods in 2 s, phase 0.037 s: 9 full cycles between the 10 onsets, minus the first
    assert r.n_cycles == 8
    durations = np.diff(r.stick_intervals, axis=1).ravel()
    np.testing.assert_allclose(durations, STICK + 2 * TAU, rtol=1e-4)
    np.testing.assert_allclose(np.diff(r.slip_intervals, axis=1).ravel(), SLIP - 2 * TAU, rtol=1e-3)


def test_log_crossing_falls_back_to_linear_at_exact_zeros():
    # stick samples of this signal are exactly 0 (as in a switch-law solution): log interpolation
    # needs both samples > 0, so both crossing rules must time every boundary identically
    t = np.arange(0, 2.0, 1e-4)
    v = half_sine_stick_slip(t, STICK, SLIP, AMP, phase=0.037)
    lin = analyze_relative_velocity(t, v, TOL, crossing="linear")
    log = analyze_relative_velocity(t, v, TOL, crossing="log")
    np.testing.assert_allclose(log.cycle_onsets_s, lin.cycle_onsets_s, rtol=0, atol=1e-12)


def test_log_crossing_is_exact_for_an_exponential_approach():
    # v_rel decays as exp(-(t - t_k)/tau) into stick: the tolerance is crossed at t_k + tau*ln(v0/tol)
    dt, tau, v0, period = 1e-4, 2e-3, 0.05, 0.1
    t = np.arange(0, 1.0, dt)
    s = np.mod(t, period)
    v = np.where(s < 0.02, v0 * np.exp(-s / tau), 1e-6)       # 'stick' floor 1e-6 m/s
    v = np.where(s > 0.095, v0, v)                             # jump back to slip
    r = analyze_relative_velocity(t, v, TOL, crossing="log")
    expected = tau * np.log(v0 / TOL)                          # 7.82e-3 s after each cycle start
    np.testing.assert_allclose(np.mod(r.cycle_onsets_s, period), expected, atol=1e-9)


def test_position_gives_displacement_amplitude_and_phase_plot():
    t = np.arange(0, 1.0, 1e-4)
    v = half_sine_stick_slip(t, STICK, SLIP, AMP)
    x = 0.01 * np.sin(2 * np.pi * 5 * t)  # a known 10 mm amplitude carried along
    r = analyze_relative_velocity(t, v, TOL, position=x)
    # the window covers whole periods of the 5 Hz sine: (max - min)/2 = 10 mm to sampling
    assert r.displacement_amplitude == pytest.approx(0.01, rel=1e-4)
    assert r.phase_position.shape == r.phase_velocity.shape
    assert r.phase_position.size > 0.19 * r.n_cycles / 1e-4


def stick_slip_sequence(t, phases, amplitude=AMP):
    """v_rel for consecutive (stick s, slip s) phases from t = 0, half-sine slips; m/s.

    Returns v and the true stick onsets at tolerance TOL (end of each slip minus the time the
    half sine spends below TOL).
    """
    v, onsets, t0 = np.zeros_like(t), [], 0.0
    for stick, slip in phases:
        a = t0 + stick
        inside = (t >= a) & (t < a + slip)
        v[inside] = amplitude * np.sin(np.pi * (t[inside] - a) / slip)
        onsets.append(a + slip - slip / np.pi * np.arcsin(TOL / amplitude))
        t0 = a + slip
    return v, np.array(onsets)


def test_start_transient_is_discarded_until_periods_settle():
    # a start from rest: long stick, then two unsettled cycles (0.29 s, 0.25 s), then 0.2 s
    phases = [(0.5, 0.03), (0.26, 0.03), (0.23, 0.02)] + [(STICK, SLIP)] * 9
    t = np.arange(0, 2.6, 1e-4)
    v, onsets = stick_slip_sequence(t, phases)
    onsets = onsets[onsets < t[-1]]
    r = analyze_relative_velocity(t, v, TOL, crossing="linear")
    assert r.has_stick_slip
    # default: the first cycle is dropped, then the 0.25 s one (25 % off the median): only the
    # limit cycle is counted, starting at the third true onset
    assert r.cycle_onsets_s[0] == pytest.approx(onsets[2], abs=1e-7)
    np.testing.assert_allclose(r.periods_s, 0.2, rtol=1e-6)
    # an explicit transient of 0 keeps every cycle (0.29 and 0.25 s at the start)
    r0 = analyze_relative_velocity(t, v, TOL, transient=0.0, crossing="linear")
    np.testing.assert_allclose(r0.cycle_onsets_s, onsets, atol=1e-7)
    assert r0.period_spread > 0.1
    # an explicit transient of 1.0 s: counting starts at the first true onset after 1.0 s
    r1 = analyze_relative_velocity(t, v, TOL, transient=1.0, crossing="linear")
    assert r1.cycle_onsets_s[0] == pytest.approx(onsets[onsets >= 1.0][0], abs=1e-7)


def test_decaying_oscillation_has_no_stick_slip_and_says_why():
    t = np.arange(0, 3.0, 1e-4)
    v = 0.2 * np.exp(-t / 0.5) * np.sin(2 * np.pi * 8 * t)   # zero crossings, no dwell
    r = analyze_relative_velocity(t, v, TOL)
    assert not r.has_stick_slip
    assert r.frequency_hz is None and r.period_s is None and r.stick_slip_ratio is None
    # it ends inside the tolerance band (amplitude 0.2*exp(-6) < 1e-3): stuck for good
    # every zero crossing is a pass-through (no dwell); the only stick is the final one
    assert r.reason == "no sustained stick-slip: the contact ends stuck after at most one slip"


def test_continuous_slip_and_permanent_stick():
    t = np.arange(0, 1.0, 1e-4)
    r = analyze_relative_velocity(t, 0.5 + 0.1 * np.sin(2 * np.pi * 10 * t), TOL)
    assert not r.has_stick_slip
    assert r.reason.startswith("no stick: |v_rel| never stays below")
    r = analyze_relative_velocity(t, np.zeros_like(t), TOL)
    assert not r.has_stick_slip and r.reason.startswith("no slip")


def test_oscillation_with_zero_crossings_forever_is_not_stick():
    t = np.arange(0, 2.0, 1e-4)
    r = analyze_relative_velocity(t, 0.05 * np.sin(2 * np.pi * 7 * t), TOL)
    assert not r.has_stick_slip
    assert r.reason.startswith("no stick")


def test_noise_in_stick_and_at_transitions_does_not_change_the_period():
    rng = np.random.default_rng(7)
    t = np.arange(0, 2.0, 1e-4)
    v = half_sine_stick_slip(t, STICK, SLIP, AMP, phase=0.011) + rng.normal(0, 0.3 * TOL, t.size)
    r = analyze_relative_velocity(t, v, TOL, crossing="linear")
    assert r.has_stick_slip and r.n_cycles == 8
    # noise of 0.3 mm/s at a slope of pi*AMP/SLIP = 15.7 m/s^2 moves a crossing by ~2e-5 s;
    # the mean of 8 periods (telescoping: last - first onset) is within 1e-4 relative
    assert r.period_s == pytest.approx(0.2, rel=1e-4)


def test_pure_noise_is_not_stick_slip():
    rng = np.random.default_rng(3)
    t = np.arange(0, 1.0, 1e-4)
    r = analyze_relative_velocity(t, rng.normal(0, TOL, t.size), TOL)
    assert not r.has_stick_slip and r.frequency_hz is None


def test_octave_sdof_reference_case_a():
    """Case A of section 2.2.1 run by Octave (row A_thesis of sdof_octave.csv)."""
    t, x, v_rel = np.loadtxt(DATA / "sdof_case_a_ref.csv.gz", delimiter=",", skiprows=1).T
    with open(DATA / "sdof_octave.csv") as fh:
        row = next(r for r in csv.DictReader(fh) if r["case"] == "A_thesis")
    f_ref, ratio_ref = float(row["freq_hz"]), float(row["stick_slip_ratio"])  # 5.019291, 3.0075
    # stick := |v - x'| < 50/(beta*epsi) = 5e-4 m/s, as sdof_metrics.m
    r = analyze_relative_velocity(t, v_rel, 50 / 1e5, position=x)
    assert r.has_stick_slip
    # Octave times maxima over all 7 cycles, we time stick onsets over the 6 after the first;
    # the solver's own cycle-to-cycle scatter is 1.7e-4 (std/mean), so means over 6 vs 7 cycles
    # differ by up to ~1e-4 relative
    assert r.frequency_hz == pytest.approx(f_ref, rel=1e-4)
    assert r.period_spread < 5e-4
    # Octave counts 1e-5 s samples (bias up to one sample per boundary: 2e-5 s per cycle on a
    # 0.05 s slip -> 1.2e-3 on the ratio); we interpolate at 1e-4 s
    assert r.stick_slip_ratio == pytest.approx(ratio_ref, abs=1.5e-3)
    # the Fig. 2.3-type limit cycle: x between ~0.324 and ~0.476 m (read off the reference data)
    assert r.displacement_amplitude == pytest.approx(0.5 * (0.47601 - 0.32392), rel=1e-3)
    # the rod-spring force k*x is the sawtooth of the same cycle
    rf = analyze_force(t, 1e4 * x)
    assert rf.has_stick_slip
    assert rf.frequency_hz == pytest.approx(f_ref, rel=1e-4)


def sawtooth(t, rise, drop, low=100.0, high=1100.0, phase=0.0):
    """Linear ramp low->high over ``rise`` s, linear drop over ``drop`` s; N."""
    s = np.mod(t + phase, rise + drop)
    up = low + (high - low) * s / rise
    down = high - (high - low) * (s - rise) / drop
    return np.where(s < rise, up, down)


def test_force_sawtooth_known_truth():
    t = np.arange(0, 3.0, 1e-4)
    f = sawtooth(t, rise=0.25, drop=0.03, phase=0.1)
    r = analyze_force(t, f)
    assert r.has_stick_slip and r.signal == "force"
    # period 0.28 s by construction; the mid-level crossing of a linear drop is interpolated exactly
    assert r.period_s == pytest.approx(0.28, rel=1e-9)
    # stick (trough -> peak) is quantised to the sample grid: +-1e-4 s on 0.25 s and 0.03 s
    assert r.stick_slip_ratio == pytest.approx(0.25 / 0.03, rel=1e-2)
    assert r.force_drop == pytest.approx(1000.0, rel=1e-2)


def test_force_sawtooth_with_transient_and_noise():
    rng = np.random.default_rng(11)
    t = np.arange(0, 4.0, 1e-4)
    f = np.where(t < 0.6, 2000.0 * t, sawtooth(t, 0.25, 0.03))  # a load ramp first
    f = f + rng.normal(0, 10.0, t.size)   # 1 % of the 1000 N drop
    r = analyze_force(t, f)
    assert r.has_stick_slip
    # noise of 10 N on a 33 kN/s drop shifts a crossing by ~3e-4 s; the mean period of ~11
    # cycles is (last - first)/n: sqrt(2)*3e-4/(11*0.28) = 1.4e-4 relative, 3.5 sigma below
    assert r.period_s == pytest.approx(0.28, rel=5e-4)


@pytest.mark.parametrize("name, force, reason", [
    ("sine", lambda t: 500 * np.sin(2 * np.pi * 4 * t), "not a sawtooth"),
    ("decaying ring", lambda t: 500 * np.exp(-t) * np.sin(2 * np.pi * 4 * t), "not a sawtooth"),
    ("constant", lambda t: np.full_like(t, 300.0), "the force is constant"),
    ("noise", lambda t: np.random.default_rng(5).normal(0, 1, t.size), "noise"),
])
def test_force_without_stick_slip(name, force, reason):
    t = np.arange(0, 3.0, 1e-4)
    r = analyze_force(t, force(t))
    assert not r.has_stick_slip, name
    assert r.frequency_hz is None
    assert reason in r.reason


def test_bad_input_gets_one_clear_message():
    t = np.arange(0, 1, 1e-3)
    with pytest.raises(InputError, match=r"v_rel: must be a 1-D array with the same length as t"):
        analyze_relative_velocity(t, t[:-1], 1e-3)
    bad = t.copy()
    bad[5] = np.nan
    with pytest.raises(InputError, match=r"must be finite"):
        analyze_relative_velocity(t, bad, 1e-3)
    with pytest.raises(InputError, match=r"stick_tolerance: must be > 0 m/s, got -1"):
        analyze_relative_velocity(t, t, -1)
    with pytest.raises(InputError, match=r"transient: must be shorter than the signal"):
        analyze_force(t, t, transient=5.0)
    with pytest.raises(InputError, match=r"t: must be strictly increasing"):
        analyze_force(t[::-1], t)


def test_octave_3dof_run_has_no_sustained_stick_slip():
    """Appendix B 3-DOF as printed: three slips during the ramp, then the disc runs away."""
    t, v_rel = np.loadtxt(Path(__file__).parents[1] / "data" / "octave_3dof" / "vrel_0.1_0.4s.csv",
                          delimiter=",", skiprows=1).T
    r = analyze_relative_velocity(t, v_rel, 1e-3)     # ssmetrics.m: stick := |v_rel| < 1 mm/s
    assert not r.has_stick_slip and r.frequency_hz is None
    assert r.reason == ("no sustained stick-slip: fewer than 2 complete stick-slip cycles after the "
                        "transient (found 0; 1 in the whole signal)")
    # octave_summary.txt: onsets as the first sample of the new state on the 1e-5 s grid; ours are
    # interpolated on the 1e-4 s grid of the extract: they must fall in the same 1e-4 s interval
    np.testing.assert_allclose(r.stick_intervals[:, 0], [0.147081, 0.168122], atol=1e-4)
    np.testing.assert_allclose(r.slip_intervals[:, 0], [0.138521, 0.158992], atol=1e-4)
    np.testing.assert_allclose(r.stick_intervals[:, 1], [0.158992, 0.176322], atol=1e-4)
