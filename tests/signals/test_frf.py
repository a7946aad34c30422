"""H1 FRF, resonance peaks and their uncertainty against single modes with known frequency and damping."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from signals.frf import FRF, PARABOLA_ERROR_BINS, h1_frf, jackknife, resonance_uncertainties, resonances


def expected_h1(f0, zeta, nper=2048, fs=1000.0):
    """The noise-free H1 of a white-noise-driven mode: H smoothed by the Hann segment's |W|^2 kernel."""
    df = fs / nper
    w = signal.get_window("hann", nper)
    fine = 16
    W = np.fft.fftshift(np.abs(np.fft.fft(w, nper * fine)) ** 2)
    W /= W.sum()
    nu = (np.arange(nper * fine) - nper * fine // 2) / fine
    keep = np.abs(nu) < 8
    fb = np.arange(0, 120, df)
    H = np.array([[np.sum(W[keep] * 1 / (f0 ** 2 - (fc + nu[keep] * df) ** 2 + 2j * zeta * f0 * (fc + nu[keep] * df)))]
                  for fc in fb])
    return FRF(fb, H, np.ones(H.shape), df, np.ones((1, fb.size)), H[None], np.ones((1, fb.size, 1)))


def test_parabola_error_bound_holds_and_is_not_loose():
    """PARABOLA_ERROR_BINS against the expected H1 of modes placed across a bin, 0.3-4 % damped."""
    # the |H| peak of a mode is at f0 sqrt(1 - 2 zeta^2); compare in bins
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(60):
        zeta = rng.choice([0.003, 0.006, 0.01, 0.02, 0.04])
        f0 = 30 + rng.uniform(0, 1) * 1000 / 2048
        fr = expected_h1(f0, zeta)
        r = min(resonances(fr, f_min=10, f_max=100), key=lambda r: abs(r.frequency_hz - f0))
        worst = max(worst, abs(r.frequency_hz - f0 * np.sqrt(1 - 2 * zeta ** 2)) / fr.resolution_hz)
    assert worst <= PARABOLA_ERROR_BINS
    assert worst > 0.5 * PARABOLA_ERROR_BINS      # the constant is the measured bound, not a loose one


def test_white_noise_through_a_mode_gives_its_frequency_within_the_stated_uncertainty():
    fs, f0, zeta = 2000.0, 25.3, 0.02
    rng = np.random.default_rng(5)
    x = rng.normal(size=int(60 * fs))
    wp = 2 * fs * np.tan(np.pi * f0 / fs)              # prewarped bilinear SDOF
    b, a = signal.bilinear([wp ** 2], [1, 2 * zeta * wp, wp ** 2], fs)
    y = signal.lfilter(b, a, x) + 1e-3 * rng.normal(size=x.size)
    fr = h1_frf(x, y, fs, int(4 * fs), f_max=100)
    r = min(resonances(fr, f_min=10, f_max=80), key=lambda r: abs(r.frequency_hz - f0))
    (sf, sz), = resonance_uncertainties(fr, [r], 10, 80)
    true_peak = f0 * np.sqrt(1 - 2 * zeta ** 2)
    # 29 segments of 4 s (0.25 Hz bins): the mode is resolved (bandwidth 1 Hz); 4 sigma covers the truth
    assert r.resolved
    assert abs(r.frequency_hz - true_peak) < 4 * sf
    assert abs(r.damping_ratio - zeta) < 4 * sz + 0.1 * zeta


def test_jackknife_of_leave_one_out_means_is_the_standard_error():
    x = np.random.default_rng(1).normal(size=40)
    loo = np.array([np.delete(x, i).mean() for i in range(x.size)])
    # closed form: the jackknife of the mean equals s / sqrt(n) exactly
    assert jackknife(loo) == pytest.approx(x.std(ddof=1) / np.sqrt(x.size), rel=1e-12)
