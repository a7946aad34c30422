"""Filters designed once per rate pair and applied along time: decimation and Butterworth sections.

:func:`decimate` is :func:`scipy.signal.resample_poly` ``(x, 1, q)`` (its default linear-phase FIR,
``firwin(20 q + 1, 1/q, window=("kaiser", 5.0))``, group delay removed, zero padding) with the FIR
designed once per factor and the filter run along the contiguous axis of a channels-first copy:
the same numbers as ``resample_poly(x, 1, q, axis=0)`` bit for bit (tests/signals/test_filters.py),
~1.3-1.5x cheaper on (75000, 27) records (the polyphase filter itself is the cost; the design was
0.1 ms of it). :func:`butter_sos` caches :func:`scipy.signal.butter` second-order sections by
(order, band, type, rate): a simulated job designs the same five filters every time.
"""
from __future__ import annotations

import functools

import numpy as np
from scipy import signal

from core.errors import InputError


@functools.lru_cache(maxsize=32)
def _fir(q: int) -> np.ndarray:
    h = signal.firwin(2 * 10 * q + 1, 1.0 / q, window=("kaiser", 5.0))
    h.setflags(write=False)
    return h


def decimate(x: np.ndarray, q: int) -> np.ndarray:
    """``x`` (n, ...) sampled at ``fs`` -> (ceil(n / q), ...) at ``fs / q``: anti-aliased by resample_poly's
    FIR (module docstring); ``q`` = 1 returns a copy."""
    q = int(q)
    if q < 1:
        raise InputError("decimation factor", "must be an integer >= 1", q, "use fs_in // fs_out")
    x = np.asarray(x, dtype=float)
    if q == 1:
        return x.copy()
    flat = np.ascontiguousarray(x.reshape(x.shape[0], -1).T)      # (channels, n): time contiguous
    y = signal.resample_poly(flat, 1, q, axis=1, window=_fir(q))
    return np.ascontiguousarray(y.T).reshape((y.shape[1],) + x.shape[1:])


@functools.lru_cache(maxsize=64)
def _butter(order: int, band, btype: str, fs: float) -> np.ndarray:
    sos = signal.butter(order, band, btype=btype, fs=fs, output="sos")
    sos.setflags(write=False)
    return sos


def butter_sos(order: int, band, btype: str, fs: float) -> np.ndarray:
    """Second-order sections (n_sections, 6) of :func:`scipy.signal.butter` (order, band Hz (a float or
    (lo, hi)), btype, fs Hz), designed once per argument set; a copy (scipy's sosfilt wants it writable)."""
    key = tuple(float(b) for b in band) if np.ndim(band) else float(band)
    return _butter(int(order), key, str(btype), float(fs)).copy()
