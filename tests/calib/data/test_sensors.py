"""Virtual sensor chain: AC coupling, anti-alias + resampling, seeded noise, layout."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.channels import CHANNEL_NAMES
from calib.data.dataset import OperatingCondition
from calib.data.sensors import SensorChain, apply_sensor_chain
from core.errors import InputError

COND = OperatingCondition(8e5, 4e-3)
QUIET = SensorChain(acceleration_noise=0.0, force_noise=0.0, position_noise=0.0, pressure_noise=0.0)


def _run(freq, fs_in=12500.0, duration=4.0, chain=QUIET, seed=0):
    t = np.arange(int(duration * fs_in)) / fs_in
    acc = np.zeros((t.size, 27))
    acc[:, 2] = np.sin(2 * np.pi * freq * t)      # a1z
    force = 500 + 100 * t
    return apply_sensor_chain(t, acc, force, 4e-3 * t, np.full(t.size, 8e5), condition=COND, chain=chain, seed=seed)


def _gain(ds, freq):
    y = ds.column("a1z")[ds.n_samples // 2:]
    t = ds.time[ds.n_samples // 2:]
    basis = np.column_stack([np.sin(2 * np.pi * freq * t), np.cos(2 * np.pi * freq * t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(np.hypot(*coef))


def test_ac_coupling_is_a_10_hz_high_pass_on_accelerations_only():
    ds = _run(10.0)
    # first-order high-pass at its corner: 1/sqrt(2) (bilinear warping at 10 Hz/12.5 kHz ~ 1e-6)
    assert _gain(ds, 10.0) == pytest.approx(2 ** -0.5, rel=1e-3)
    # well above the corner: |H| = 1/sqrt(1 + (10/100)^2) at 100 Hz
    assert _gain(_run(100.0), 100.0) == pytest.approx(1 / np.sqrt(1 + 0.01), rel=1e-3)
    # DC channels are not high-passed: the rod force ramp survives, delayed by the anti-alias
    # filter's group delay at DC (under 2 samples for an 8th-order Butterworth at 0.4 fs)
    np.testing.assert_allclose(ds.column("F"), 500 + 100 * ds.time, atol=100 * 2 / 12500)
    np.testing.assert_allclose(ds.column("p"), 8e5, rtol=1e-12)
    assert ds.channel_names == CHANNEL_NAMES and ds.sample_rate == 12500.0


def test_simulation_at_a_higher_rate_is_anti_aliased_and_resampled():
    fs_in = 50000.0
    ds = _run(9000.0, fs_in=fs_in, duration=0.5)   # above the 6.25 kHz Nyquist: aliases to 3.5 kHz
    assert ds.sample_rate == 12500.0
    assert ds.n_samples == int(0.5 * 12500)
    # the digital 8th-order Butterworth at 5 kHz (bilinear, fs_in = 50 kHz) passes
    # 1/sqrt(1 + (tan(pi 9/50)/tan(pi 5/50))^16) = 0.00472 of 9 kHz; exactly that reaches the
    # alias at 12.5 - 9 = 3.5 kHz (decimation by 4 picks samples)
    expected = 1 / np.sqrt(1 + (np.tan(np.pi * 9 / 50) / np.tan(np.pi * 5 / 50)) ** 16)
    assert _gain(ds, 3500.0) == pytest.approx(expected, rel=1e-3)
    passband = _run(100.0, fs_in=fs_in, duration=0.5)
    assert _gain(passband, 100.0) == pytest.approx(1 / np.sqrt(1.01), rel=2e-3)


def test_noise_is_seeded_and_at_the_set_level():
    chain = SensorChain(acceleration_noise=0.05)
    a, b, c = (_run(50.0, chain=chain, seed=s) for s in (7, 7, 8))
    np.testing.assert_array_equal(a.signals, b.signals)
    assert not np.array_equal(a.signals, c.signals)
    noise = a.column("a2x")      # a2 is not excited: pure noise
    # sample std of 50000 normal draws: within 3 sigma = 3*0.05/sqrt(2*50000)
    assert np.std(noise) == pytest.approx(0.05, abs=3 * 0.05 / np.sqrt(1e5))


def test_chain_input_errors():
    t = np.arange(1000) / 12500.0
    with pytest.raises(InputError, match=r"accelerations: must be \(n_samples, 27\)"):
        apply_sensor_chain(t, np.zeros((1000, 24)), t, t, t, condition=COND)
    with pytest.raises(InputError, match="sample rate must be >= the dataset rate 12500 Hz"):
        t2 = np.arange(1000) / 5000.0
        apply_sensor_chain(t2, np.zeros((1000, 27)), t2, t2, t2, condition=COND)
    with pytest.raises(InputError, match="t: must be uniformly spaced"):
        t3 = np.sort(np.random.default_rng(0).uniform(0, 1, 1000))
        apply_sensor_chain(t3, np.zeros((1000, 27)), t3, t3, t3, condition=COND)
