"""Appendix C's spectrum exactly as printed, to compare with the thesis's figures.

Use :func:`signals.spectra.amplitude_spectrum` for analysis; this module exists so that
the thesis's numbers can be reproduced and the quirks measured (``tests/calib/data/test_appendix_c.py``):

* ``Hw = hanning(n)`` (MATLAB: symmetric, no zero end points, ``0.5*(1 - cos(2 pi k/(n+1)))``),
  ``Hwsc = sqrt(sum(Hw.^2)/n)`` and ``yhw = a .* Hw / Hwsc`` (RMS, i.e. energy, normalisation);
* the band-pass is applied *after* the window with MATLAB's causal ``filter``;
* ``Yds = fft(yfhw, nFFT)/10`` with ``nFFT = 2^nextpow2(n)``, ``AA = 2*Yds(1:nFFT/2)``;
* ``f = fs/2*linspace(0, 1, nFFT/2)`` and the ODS bin ``find(f > fchosen, 1)``.

For a sine of amplitude A near a bin the printed spectrum reads about
``A * sum(Hw) / (10 * Hwsc) = A * n / (20 * sqrt(3/8)) ~ A * n / 12.25``: with the 1.8 s window of
Appendix C (n = 22500) that is 1837 A. The unit of the thesis's Fig. 4.2/4.3 amplitudes is
therefore not m/s^2, and it changes with the window length.
"""
from __future__ import annotations

import numpy as np
from scipy import signal


def matlab_hanning(n: int) -> np.ndarray:
    """MATLAB ``hanning(n)``: symmetric Hann without the zero end points."""
    k = np.arange(1, n + 1)
    return 0.5 * (1.0 - np.cos(2 * np.pi * k / (n + 1)))


def appendix_c_spectrum(x, sample_rate: float = 12_500.0, *, low_hz: float = 20.0, high_hz: float = 4000.0):
    """(f, AA) as Appendix C computes them for ``x`` : (n,) or (n, k); f (nFFT/2,) Hz, AA complex."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    hw = matlab_hanning(n)
    hwsc = np.sqrt(np.sum(hw ** 2) / n)
    sos = signal.butter(4, [low_hz, high_hz], btype="bandpass", fs=sample_rate, output="sos")
    yfhw = signal.sosfilt(sos, x * (hw / hwsc)[:, None], axis=0)
    n_fft = int(2 ** np.ceil(np.log2(n)))
    yds = np.fft.fft(yfhw, n=n_fft, axis=0) / 10.0
    aa = 2.0 * yds[: n_fft // 2]
    f = sample_rate / 2 * np.linspace(0.0, 1.0, n_fft // 2)
    return f, aa


def appendix_c_bin(f: np.ndarray, chosen_hz: float) -> int:
    """``find(f > fchosen, 1)`` (0-based): the first bin strictly above the chosen frequency."""
    return int(np.flatnonzero(f > chosen_hz)[0])
