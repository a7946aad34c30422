"""Spectra, band-pass and peaks of thesis chapter 4 and Appendix C, amplitude-correct (arrays in, SI).

What Appendix C does and what is done here instead (conclusions, see also ``docs/dataset.md``):

* Window scaling. Appendix C multiplies by ``Hw / sqrt(mean(Hw.^2))`` (RMS, i.e. power/energy
  correction, right for broadband noise) and then divides the FFT by a fixed 10 and doubles it
  (``2*Yds``). The doubling is the correct one-sided factor, but ``/10`` is not ``/n``: the
  printed amplitudes grow with the record length and have no unit meaning (ODS shapes are relative,
  so the thesis's plots are unaffected). Here :func:`amplitude_spectrum` divides by ``sum(window)``
  and doubles the one-sided bins (not DC/Nyquist): a sine of amplitude A shows a peak of A at its
  bin (amplitude correct), for any record length.
* Filter. ``fdesign.bandpass('N,F3dB1,F3dB2', 8, 20, 4000, fs)`` is a band-pass of order 8, i.e.
  a 4th-order Butterworth prototype (scipy ``butter(4, ..., 'bandpass')`` has order 8). The thesis
  filters after windowing with a causal filter (same phase lag on every channel, so ODS phase
  differences survive); :func:`bandpass` filters the raw signal, causal by default, with a
  ``zero_phase`` option (forward-backward: no lag, magnitude squared).
* Frequency axis. ``f = fs/2*linspace(0, 1, nFFT/2)`` spaces bins by ``fs/(nFFT-2)`` instead of
  ``fs/nFFT`` (bin k is labelled ``k*nFFT/(nFFT-2)`` times too high), and ``find(f > fchosen, 1)``
  takes the first bin above the requested frequency, not the nearest. Here ``rfftfreq`` is used and
  the nearest bin is taken.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from core.errors import InputError


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum.

    frequency_hz : (n_bins,) Hz; amplitude : (n_bins, n_channels) complex, in the signal's unit
    (peak amplitude of a sinusoid at its bin; phase relative to the window start);
    resolution_hz : bin spacing; n_fft : transform length (>= record length)
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    resolution_hz: float
    n_fft: int
    channels: tuple[str, ...] = ()

    def nearest_bin(self, frequency: float) -> int:
        return int(np.argmin(np.abs(self.frequency_hz - frequency)))


def _as_2d(x, name="x"):
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 8:
        raise InputError(name, "must be (n_samples,) or (n_samples, n_channels) with n_samples >= 8",
                         x.shape, "pass a longer record")
    if not np.all(np.isfinite(x)):
        raise InputError(name, "must be finite", "NaN or inf", "clean the signal first")
    return x


def amplitude_spectrum(x, sample_rate: float, *, window: str = "hann", n_fft: int | None = None,
                       detrend: bool = True, channels: tuple[str, ...] = ()) -> Spectrum:
    """Windowed, amplitude-correct one-sided spectrum of ``x`` : (n,) or (n, n_channels).

    ``n_fft`` > n zero-pads (interpolates the spectrum; resolution stays ``sample_rate / n``
    in the sense of separating two lines). Scaling: ``2 * rfft(x * w) / sum(w)``.
    """
    x = _as_2d(x)
    n = x.shape[0]
    if detrend:
        x = x - x.mean(axis=0)
    w = signal.get_window(window, n, fftbins=False)
    n_fft = int(n_fft or n)
    if n_fft < n:
        raise InputError("n_fft", "must be >= the record length", n_fft, f"use at least {n}")
    spec = np.fft.rfft(x * w[:, None], n=n_fft, axis=0) / np.sum(w)
    spec[1:] *= 2.0
    if n_fft % 2 == 0:
        spec[-1] /= 2.0
    return Spectrum(frequency_hz=np.fft.rfftfreq(n_fft, 1.0 / sample_rate), amplitude=spec,
                    resolution_hz=sample_rate / n, n_fft=n_fft, channels=tuple(channels))


@dataclass(frozen=True)
class Spectrogram:
    """frequency_hz : (n_f,) Hz; time_s : (n_t,) s (segment centres); amplitude : (n_f, n_t)."""

    frequency_hz: np.ndarray
    time_s: np.ndarray
    amplitude: np.ndarray


def spectrogram(x, sample_rate: float, *, segment_s: float = 0.5, overlap: float = 0.75,
                window: str = "hann") -> Spectrogram:
    """Amplitude spectrogram of a single channel (same scaling as :func:`amplitude_spectrum`)."""
    x = _as_2d(x)[:, 0]
    nper = int(round(segment_s * sample_rate))
    if not 8 <= nper <= x.size:
        raise InputError("segment_s", "must give 8 samples up to the record length", segment_s,
                         f"use at most {x.size / sample_rate:g} s")
    if not 0 <= overlap < 1:
        raise InputError("overlap", "must be in [0, 1)", overlap, "use e.g. 0.75")
    f, t, s = signal.spectrogram(x, fs=sample_rate, window=window, nperseg=nper,
                                 noverlap=int(overlap * nper), scaling="spectrum", mode="magnitude",
                                 detrend="constant")
    s = s.copy()
    s[1:] *= 2.0  # scipy's 'spectrum' magnitude is |X|/sum(w); one-sided amplitude doubles it
    if nper % 2 == 0:
        s[-1] /= 2.0
    return Spectrogram(frequency_hz=f, time_s=t, amplitude=s)


def bandpass(x, sample_rate: float, *, low_hz: float = 20.0, high_hz: float = 4000.0, order: int = 8,
             zero_phase: bool = False) -> np.ndarray:
    """Butterworth band-pass of total ``order`` (8: MATLAB ``fdesign.bandpass`` 'N' as in
    Appendix C; scipy prototype order ``order // 2``), second-order sections, along axis 0.

    Causal by default (as Appendix C's ``filter``); ``zero_phase`` runs it forward and backward
    (``sosfiltfilt``: zero lag, magnitude response squared, -6 dB at the cut-offs).
    """
    x = np.asarray(x, dtype=float)
    if order < 2 or order % 2:
        raise InputError("order", "band-pass order must be even and >= 2", order, "use 8 (Appendix C)")
    nyq = 0.5 * sample_rate
    if not 0 < low_hz < high_hz < nyq:
        raise InputError("band", f"must satisfy 0 < low < high < Nyquist ({nyq:g} Hz)",
                         (low_hz, high_hz), "use e.g. 20-4000 Hz at 12.5 kHz")
    sos = signal.butter(order // 2, [low_hz, high_hz], btype="bandpass", fs=sample_rate, output="sos")
    return signal.sosfiltfilt(sos, x, axis=0) if zero_phase else signal.sosfilt(sos, x, axis=0)


@dataclass(frozen=True)
class Peak:
    frequency_hz: float
    amplitude: float


def spectral_peaks(frequency_hz, amplitude, *, n: int = 5, f_min: float = 0.0, f_max: float | None = None,
                   min_prominence: float = 0.05) -> list[Peak]:
    """The ``n`` most prominent peaks of ``|amplitude|`` : (n_bins,) in [f_min, f_max].

    Peak frequencies are refined by a parabola through the log-amplitudes of the three bins
    around the maximum (accurate to a few % of a bin for a Hann window). ``min_prominence``
    is relative to the largest amplitude in the band.
    """
    f = np.asarray(frequency_hz, dtype=float)
    a = np.abs(np.asarray(amplitude))
    band = (f >= f_min) & (f <= (f_max if f_max is not None else f[-1]))
    idx = np.flatnonzero(band)
    if idx.size < 3:
        return []
    sub = a[idx]
    found, props = signal.find_peaks(sub, prominence=min_prominence * sub.max())
    order = np.argsort(props["prominences"])[::-1][:n]
    peaks = []
    for k in found[order]:
        i = idx[k]
        if 0 < i < f.size - 1 and np.all(a[i - 1:i + 2] > 0):
            l0, l1, l2 = np.log(a[i - 1:i + 2])
            denom = l0 - 2 * l1 + l2
            delta = 0.5 * (l0 - l2) / denom if denom != 0 else 0.0
            peaks.append(Peak(float(f[i] + delta * (f[1] - f[0])), float(np.exp(l1 - 0.25 * (l0 - l2) * delta))))
        else:
            peaks.append(Peak(float(f[i]), float(a[i])))
    return sorted(peaks, key=lambda p: p.frequency_hz)
