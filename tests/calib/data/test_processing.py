"""Spectra, spectrogram, band-pass and peaks against closed forms."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from signals.spectra import amplitude_spectrum, bandpass, spectral_peaks, spectrogram
from core.errors import InputError

FS = 12_500.0


def test_hann_spectrum_is_amplitude_correct_on_bin_for_any_length():
    for n in (5000, 20000):   # Appendix C's /10 would make the peak grow 4x between these
        t = np.arange(n) / FS
        f0 = 25.0 * round(n / FS * 25.0) / (n / FS * 25.0)   # exactly on a bin
        x = 3.0 * np.sin(2 * np.pi * f0 * t) + 0.5 * np.cos(2 * np.pi * 8 * f0 * t)
        sp = amplitude_spectrum(x, FS)
        k = sp.nearest_bin(f0)
        # a sine of amplitude A on a bin reads A (window coherent gain divided out); 1e-5: the
        # symmetric Hann (as MATLAB's hanning) is not exactly periodic, its image leaks ~1/n
        assert abs(sp.amplitude[k, 0]) == pytest.approx(3.0, rel=1e-5)
        assert abs(sp.amplitude[sp.nearest_bin(8 * f0), 0]) == pytest.approx(0.5, rel=1e-5)
        assert sp.resolution_hz == pytest.approx(FS / n)


def test_spectrum_phase_of_a_cosine_is_zero_at_the_window_centre_reference():
    n = 12500
    t = np.arange(n) / FS
    sp = amplitude_spectrum(np.cos(2 * np.pi * 40 * t), FS)
    # the FFT phase reference is t = 0: a cosine has phase 0 (to the leakage of the symmetric window)
    assert abs(np.angle(sp.amplitude[sp.nearest_bin(40), 0])) < 1e-3


def test_spectrogram_reads_the_amplitude_of_a_sine():
    t = np.arange(int(2 * FS)) / FS
    sg = spectrogram(2.0 * np.sin(2 * np.pi * 50 * t), FS, segment_s=0.2)   # 50 Hz on a 5 Hz grid
    k = int(np.argmin(np.abs(sg.frequency_hz - 50)))
    # scipy 'spectrum'/'magnitude' is |X|/sum(w) one-sided-halved; doubled here: 2.0 to rounding
    np.testing.assert_allclose(sg.amplitude[k], 2.0, rtol=1e-9)


def test_bandpass_order_8_has_3db_at_the_cutoffs_and_unit_passband():
    impulse = np.zeros(2 ** 16)
    impulse[0] = 1.0
    h = bandpass(impulse, FS)   # causal, Appendix C's fdesign order 8
    f = np.fft.rfftfreq(h.size, 1 / FS)
    mag = np.abs(np.fft.rfft(h))
    at = lambda f0: np.interp(f0, f, mag)
    # Butterworth: |H| = 1/sqrt(2) at both cut-offs, 1 at the geometric centre
    assert at(20.0) == pytest.approx(2 ** -0.5, rel=2e-3)     # 2e-3: 0.19 Hz FFT grid near a steep edge
    assert at(4000.0) == pytest.approx(2 ** -0.5, rel=2e-3)
    assert at(np.sqrt(20 * 4000)) == pytest.approx(1.0, rel=1e-6)
    # 8th-order band-pass = 4 poles per edge: -24 dB/octave well below the low cut-off
    assert at(2.5) / at(5.0) == pytest.approx(2 ** -4, rel=0.02)


def test_zero_phase_bandpass_has_no_lag_and_squares_the_magnitude():
    t = np.arange(int(4 * FS)) / FS
    x = np.sin(2 * np.pi * 30 * t)
    y = bandpass(x, FS, zero_phase=True)
    mid = slice(int(FS), int(3 * FS))
    # forward-backward: zero phase, gain |H(30 Hz)|^2 of the causal filter
    sos = signal.butter(4, [20, 4000], "bandpass", fs=FS, output="sos")
    _, h = signal.sosfreqz(sos, worN=[30.0], fs=FS)
    np.testing.assert_allclose(y[mid], abs(h[0]) ** 2 * x[mid], atol=1e-6)


def test_spectral_peaks_refine_off_bin_frequencies():
    n = 12500
    t = np.arange(n) / FS
    x = np.sin(2 * np.pi * 25.3 * t) + 0.4 * np.sin(2 * np.pi * 41.7 * t)   # 1 Hz bins, off-bin
    sp = amplitude_spectrum(x, FS)
    peaks = spectral_peaks(sp.frequency_hz, sp.amplitude[:, 0], n=2, f_max=100)
    # Hann + log-parabola: bias below 2 % of a bin (known for Hann, e.g. Gasior & Gonzalez 2004)
    assert [p.frequency_hz for p in peaks] == pytest.approx([25.3, 41.7], abs=0.02)
    assert peaks[0].amplitude == pytest.approx(1.0, rel=0.02)


def test_bad_band_and_order_are_input_errors():
    with pytest.raises(InputError, match="must satisfy 0 < low < high < Nyquist"):
        bandpass(np.zeros(100), 8000.0, high_hz=4000.0)
    with pytest.raises(InputError, match="band-pass order must be even"):
        bandpass(np.zeros(100), FS, order=7)


def test_static_friction_of_a_run_reproduces_eq_4_10():
    from calib.data.dataset import OperatingCondition
    from calib.data.processing import static_friction
    from calib.data.synthetic import generate_synthetic

    # rod force peaks at 1100 N, p = 7.8e5 Pa: eq. (4.10) gives 0.3277 (see test_wire)
    ds, _ = generate_synthetic(seed=3, duration=3.0, force_high=1100.0, condition=OperatingCondition(7.8e5, 4e-3))
    sf = static_friction(ds)
    # sampled peaks of a 1100 N ramp with 1 N noise: within 0.3 % (one sample of a 2.8 kN/s ramp
    # is 0.2 N; the peak sample carries the noise)
    assert sf.mu_s_mean_peak == pytest.approx(0.3277, rel=3e-3)
    assert sf.pressure == pytest.approx(7.8e5, rel=1e-5)
    assert sf.peak_forces.size >= 8
