"""Resonances of the rig from the rod-force-to-acceleration FRF.

The spectrum of a stick-slip run is a comb of stick-slip harmonics (3.49 Hz apart in the thesis),
so its peaks sit on harmonics, not on the modes: a peak of the plain spectrum near a 25 Hz mode
can be 0.5 Hz or more away from it. The rod force is measured (channel F) and is the excitation,
so the H1 estimate ``H = S_Fa / S_FF`` (Welch averages) divides the comb out and peaks at the
resonances. :func:`frf_resonances` sums ``|H|^2`` over the accelerometer channels (a modal
indicator) and refines each peak with a parabola through three log-values.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from calib.data.channels import AXES, ODS_SENSORS
from signals.spectra import Peak, spectral_peaks
from calib.data.processing import time_window
from core.errors import InputError


@dataclass(frozen=True)
class FRFResult:
    """frequency_hz (n_f,) Hz; frf : (n_f, n_channels) complex, (m/s^2)/N; coherence (n_f, n_channels);
    indicator : (n_f,) sum of |H|^2; resolution_hz; peaks : refined maxima of the indicator."""

    frequency_hz: np.ndarray
    frf: np.ndarray
    coherence: np.ndarray
    indicator: np.ndarray
    resolution_hz: float
    peaks: list[Peak]
    channels: tuple[str, ...]


def frf_resonances(dataset, *, excitation: str = "F", sensors: tuple[str, ...] = ODS_SENSORS,
                   segment_s: float = 2.6, f_min: float = 10.0, f_max: float = 200.0, n_peaks: int = 5,
                   t_start: float | None = None, t_end: float | None = None) -> FRFResult:
    """H1 FRF from ``excitation`` to the accelerations of ``sensors`` and its resonance peaks.

    ``segment_s`` sets the Welch segment (resolution ``1/segment_s``); the default 2.6 s
    (2^15 samples at 12.5 kHz, 0.38 Hz) resolves modes 1.5 % damped at 25 Hz (bandwidth 0.75 Hz).
    """
    fs = dataset.sample_rate
    window = time_window(dataset, t_start, t_end)
    nper = int(2 ** np.round(np.log2(segment_s * fs)))
    n = window.stop - window.start
    if nper > n:
        raise InputError("segment_s", "must be shorter than the analysed record", segment_s,
                         f"use at most {n / fs:.3g} s or a longer record")
    names = tuple(f"{s}{a}" for s in sensors for a in AXES if f"{s}{a}" in dataset.channel_names)
    if excitation not in dataset.channel_names:
        raise InputError("FRF", f"needs the excitation channel '{excitation}' (the rod force of Table 3.1)",
                         ", ".join(dataset.channel_names), "import the rod force as channel F")
    if not names:
        raise InputError("FRF", "needs accelerometer channels of a1..a8", ", ".join(dataset.channel_names),
                         "import the acceleration channels")
    x = dataset.column(excitation)[window]
    y = np.column_stack([dataset.column(c) for c in names])[window]
    f, pxx = signal.welch(x, fs, nperseg=nper)
    _, pxy = signal.csd(x[:, None], y, fs, nperseg=nper, axis=0)
    _, pyy = signal.welch(y, fs, nperseg=nper, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = pxy / pxx[:, None]
        coh = np.abs(pxy) ** 2 / (pxx[:, None] * pyy)
    h = np.nan_to_num(h)
    indicator = np.sum(np.abs(h) ** 2, axis=1)
    peaks = spectral_peaks(f, np.sqrt(indicator), n=n_peaks, f_min=f_min, f_max=f_max)
    return FRFResult(frequency_hz=f, frf=h, coherence=np.nan_to_num(coh), indicator=indicator,
                     resolution_hz=fs / nper, peaks=peaks, channels=names)
