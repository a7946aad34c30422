"""The ringing-robust sawtooth cycle detector against sawtooth forces built with known cycles."""
from __future__ import annotations

import numpy as np
import pytest

from core.errors import InputError
from signals.sawtooth import sawtooth_cycles
from signals.stickslip import analyze_force

FS = 12_500.0
# synthetic truth: stick 0.25 s rising 800 -> 1100 N, slip 0.02 s falling back, then a 40 Hz ring of
# 0.6 of the drop's half-amplitude decaying in 0.05 s (the rod force of docs/rig_simulation.md rings
# at 30-50 Hz by +-50..100 N after a ~300 N drop)
STICK, SLIP, LOW, HIGH, RING_HZ = 0.25, 0.02, 800.0, 1100.0, 40.0


def ringing_sawtooth(duration=4.0, ring=0.6, noise=1.0, seed=0):
    t = np.arange(0, duration, 1 / FS)
    period = STICK + SLIP
    s = np.mod(t, period)
    f = np.where(s < STICK, LOW + (HIGH - LOW) * s / STICK, HIGH - (HIGH - LOW) * (s - STICK) / SLIP)
    after = np.mod(t - STICK - SLIP, period)     # time since the end of the last slip
    f = f + ring * 0.5 * (HIGH - LOW) * np.exp(-after / 0.05) * np.sin(2 * np.pi * RING_HZ * after) * (t > period)
    return t, f + noise * np.random.default_rng(seed).normal(size=t.size)


def test_ringing_is_not_counted_and_the_period_is_recovered():
    t, f = ringing_sawtooth()
    c = sawtooth_cycles(t, f)
    assert c.has_cycles
    # period 0.27 s by construction; the drop is timed by an interpolated crossing on a 300 N/20 ms
    # ramp with 1 N noise: ~1e-6 s per crossing, so the mean period to 1e-4 relative
    assert np.mean(c.period_s) == pytest.approx(STICK + SLIP, rel=1e-4)
    assert c.n_cycles == pytest.approx((4.0 - 1.0) / (STICK + SLIP), abs=1.5)
    # the raw peak is the ramp's top (1100 N) plus the noise of the largest sample near it (<= 4 sigma)
    assert np.all(np.abs(c.peak_n - HIGH) < 5.0)


def test_a_level_crossing_detector_counts_the_same_ringing_as_cycles():
    """Why the zig-zag exists: analyze_force (mid-level crossings) on a stronger ring sees extra drops."""
    t, f = ringing_sawtooth(ring=1.6)
    c = sawtooth_cycles(t, f)
    r = analyze_force(t, f, transient=1.0)
    assert np.mean(c.period_s) == pytest.approx(STICK + SLIP, rel=1e-3)
    assert not r.has_stick_slip or r.frequency_hz > 1.2 / (STICK + SLIP)


def test_stick_phases_lie_between_trough_and_next_peak():
    t, f = ringing_sawtooth()
    c = sawtooth_cycles(t, f)
    assert np.all(c.trough_time_s < c.peak_time_s)
    assert np.all(c.trough_time_s >= c.start_s - 1e-9)
    assert np.all(c.peak_time_s <= c.start_s + c.period_s + 1e-9)


def test_a_sine_is_not_stick_slip_and_says_why():
    t = np.arange(0, 3.0, 1 / FS)
    c = sawtooth_cycles(t, 1000 + 100 * np.sin(2 * np.pi * 3.5 * t))
    # a sine falls as long as it rises: rise/fall ~1 < 1.5 (0.96: trough and peak found on samples)
    assert not c.has_cycles
    assert c.reason.startswith("no stick-slip: the force oscillates but is not a sawtooth (rise/fall time ratio 0.9")


def test_bad_cut_off_is_an_input_error():
    t, f = ringing_sawtooth(duration=2.0)
    with pytest.raises(InputError, match="lowpass_hz: must be in"):
        sawtooth_cycles(t, f, lowpass_hz=1e5)
