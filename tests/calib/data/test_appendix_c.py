"""Appendix C's printed spectrum reproduced, and its quirks measured against amplitude-correct."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.appendix_c import appendix_c_bin, appendix_c_spectrum, matlab_hanning
from signals.spectra import amplitude_spectrum

FS = 12_500.0


def test_matlab_hanning_definition():
    # MATLAB doc: hanning(3) = [0.5; 1; 0.5] (no zero end points, unlike hann(3) = [0; 1; 0])
    np.testing.assert_allclose(matlab_hanning(3), [0.5, 1.0, 0.5], atol=1e-15)


def test_printed_scaling_grows_with_the_window_and_is_about_n_over_12():
    for n in (11250, 22500):            # 0.9 s and Appendix C's 1.8 s (t1 = 4 s, t2 = 5.8 s)
        t = np.arange(n) / FS
        amp = 2.0
        n_fft = int(2 ** np.ceil(np.log2(n)))
        f0 = 300 * FS / n_fft            # on a bin of the zero-padded FFT (~114 Hz)
        x = amp * np.sin(2 * np.pi * f0 * t)
        f, aa = appendix_c_spectrum(x, FS)
        k = int(round(f0 / (FS / n_fft)))
        hw = matlab_hanning(n)
        expected = amp * hw.sum() / (10 * np.sqrt(np.mean(hw ** 2)))   # closed form of the listing
        # band-pass gain at 114 Hz of the 20-4000 Hz Butterworth: 1 within 1e-3; causal start-up
        assert abs(aa[k, 0]) == pytest.approx(expected, rel=5e-3)
        assert expected == pytest.approx(amp * n / 12.247, rel=1e-3)   # n / (20 sqrt(3/8))
        # the amplitude-correct spectrum reads the amplitude itself
        sp = amplitude_spectrum(x, FS, n_fft=n_fft)
        assert abs(sp.amplitude[k, 0]) == pytest.approx(amp, rel=1e-3)


def test_printed_frequency_axis_and_bin_choice():
    n_fft = 32768
    f = FS / 2 * np.linspace(0.0, 1.0, n_fft // 2)
    # bin k is labelled k*fs/(nFFT-2), not k*fs/nFFT
    assert f[1000] == pytest.approx(1000 * FS / (n_fft - 2), rel=1e-12)
    assert f[1000] / (1000 * FS / n_fft) - 1 == pytest.approx(2 / (n_fft - 2), rel=1e-9)
    # Appendix C's window (n = 22500 -> nFFT = 32768): 'find(f > 25, 1)' is bin 66 (0-based),
    # whose true frequency is 66*12500/32768 = 25.18 Hz: the thesis's "25 Hz" ODS is at 25.18 Hz
    k = appendix_c_bin(f, 25.0)
    assert k == 66
    assert k * FS / n_fft == pytest.approx(25.177, abs=1e-3)
