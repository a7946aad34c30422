"""Frequency response from one measured input to many outputs (H1, Welch) and its resonances.

:func:`h1_frf` averages Hann-windowed segments (50 % overlap): ``H = S_xy / S_xx`` per output,
ordinary coherence ``|S_xy|^2 / (S_xx S_yy)``, and keeps the per-segment spectra so that every
estimate can be re-made with one segment left out (jackknife, :func:`jackknife`).

:func:`resonances` finds the peaks of a modal indicator, the coherence-weighted sum over the
outputs of ``|H|^2`` with each output scaled by its median ``|H|^2`` in the band (so a channel that
is loud everywhere does not decide alone), refines each peak frequency by a parabola through the
log-indicator at three bins, and measures its damping by the half-power bandwidth
``zeta = (f_2 - f_1) / (2 f_0)`` (``|H|^2`` falls to half), interpolated between bins. The Hann
window widens every peak by about ``HANN_HALF_POWER_BINS`` bins at half power (the width of its
main lobe's -3 dB points), removed in quadrature; a peak narrower than twice that is not
resolved and its damping is only an upper bound (``resolved`` False).

Uncertainty (:func:`resonance_uncertainties`): the jackknife over segments (``n-1/n sum (x_i -
x)^2``) of frequency and damping, in quadrature with the bias the 3-bin parabola leaves on a Hann
peak, at most ``PARABOLA_ERROR_BINS`` bins over peak positions within a bin (measured on the
expected, noise-free H1 of single modes in ``tests/signals/test_frf.py``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from core.errors import InputError

# Half-power (-3 dB) full width of the Hann window's main lobe in bins (1.44 bins, Harris 1978 table 1)
HANN_HALF_POWER_BINS = 1.44
# Largest error of the 3-bin log-parabola peak on the expected (noise-free) Hann-windowed H1 of a single
# mode, over peak positions within a bin and damping 0.3-4 %: 0.028 bins (RMS 0.016); test_frf.py checks it
PARABOLA_ERROR_BINS = 0.03


@dataclass(frozen=True, eq=False)
class FRF:
    """frequency_hz (n_f,); frf (n_f, n_out) complex, output unit per input unit; coherence
    (n_f, n_out); resolution_hz (bin spacing = 1 / segment); segment_xx (n_seg, n_f) and
    segment_xy (n_seg, n_f, n_out), segment_yy (n_seg, n_f, n_out): per-segment auto/cross spectra
    (unscaled, for the jackknife)."""

    frequency_hz: np.ndarray
    frf: np.ndarray
    coherence: np.ndarray
    resolution_hz: float
    segment_xx: np.ndarray
    segment_xy: np.ndarray
    segment_yy: np.ndarray

    @property
    def n_segments(self) -> int:
        return int(self.segment_xx.shape[0])


def h1_frf(x, y, sample_rate: float, segment_samples: int, f_max: float | None = None) -> FRF:
    """H1 estimate from ``x`` (n,) to ``y`` (n, n_out) with Hann segments of ``segment_samples``, 50 % overlap,
    at the bins up to ``f_max`` Hz (default all)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if x.ndim != 1 or y.shape[0] != x.size:
        raise InputError("frf input", "x must be (n,) and y (n, n_out)", (x.shape, y.shape), "pass matching records")
    nper = int(segment_samples)
    if not 16 <= nper <= x.size:
        raise InputError("segment", "must hold 16 samples up to the record length", nper,
                         f"use at most {x.size} samples")
    step = nper // 2
    starts = np.arange(0, x.size - nper + 1, step)
    w = signal.get_window("hann", nper)
    freq = np.fft.rfftfreq(nper, 1.0 / sample_rate)
    n_f = freq.size if f_max is None else int(np.searchsorted(freq, f_max, side="right")) + 1
    n_f = min(n_f, freq.size)
    xx, xy, yy = [], [], []
    for s in starts:
        xs = x[s:s + nper] - x[s:s + nper].mean()
        ys = y[s:s + nper] - y[s:s + nper].mean(axis=0)
        X = np.fft.rfft(w * xs)[:n_f]
        Y = np.fft.rfft(w[:, None] * ys, axis=0)[:n_f]
        xx.append(np.abs(X) ** 2)
        xy.append(np.conj(X)[:, None] * Y)
        yy.append(np.abs(Y) ** 2)
    xx, xy, yy = np.array(xx), np.array(xy), np.array(yy)
    h, coh = _h1(xx.sum(0), xy.sum(0), yy.sum(0))
    return FRF(freq[:n_f], h, coh, sample_rate / nper, xx, xy, yy)


def _h1(sxx, sxy, syy):
    with np.errstate(divide="ignore", invalid="ignore"):
        h = sxy / sxx[:, None]
        coh = np.abs(sxy) ** 2 / (sxx[:, None] * syy)
    return np.nan_to_num(h), np.clip(np.nan_to_num(coh), 0.0, 1.0)


def leave_one_out(frf: FRF, i: int) -> FRF:
    """The estimate without segment ``i`` (no per-segment spectra kept)."""
    keep = np.arange(frf.n_segments) != i
    h, coh = _h1(frf.segment_xx[keep].sum(0), frf.segment_xy[keep].sum(0), frf.segment_yy[keep].sum(0))
    empty = np.zeros((0,) + frf.segment_xx.shape[1:])
    return FRF(frf.frequency_hz, h, coh, frf.resolution_hz, empty, np.zeros((0,) + frf.segment_xy.shape[1:]),
               np.zeros((0,) + frf.segment_yy.shape[1:]))


@dataclass(frozen=True, eq=False)
class Resonance:
    """One peak of the modal indicator.

    frequency_hz; damping_ratio (half-power, window width removed; an upper bound when not
    ``resolved``); bandwidth_hz (measured half-power width); shape (n_out,) complex H at the peak
    bin, unit norm, largest entry real positive; coherence : mean coherence around the peak (5 bins);
    prominence_db : of the indicator peak over its surroundings."""

    frequency_hz: float
    damping_ratio: float
    bandwidth_hz: float
    resolved: bool
    shape: np.ndarray
    coherence: float
    prominence_db: float


def modal_indicator(frf: FRF, f_min: float, f_max: float) -> np.ndarray:
    """(n_f,) coherence-weighted sum of ``|H|^2 / median_band |H|^2`` over the outputs (module docstring)."""
    f = frf.frequency_hz
    band = (f >= f_min) & (f <= f_max)
    p = np.abs(frf.frf) ** 2
    scale = np.median(p[band], axis=0) if band.any() else np.ones(p.shape[1])
    scale = np.where(scale > 0, scale, 1.0)
    return np.sum(frf.coherence * p / scale[None, :], axis=1)


def _parabola(f, a, i):
    """Log-parabola vertex through bins i-1, i, i+1 of ``a`` (frequency, value)."""
    l0, l1, l2 = np.log(a[i - 1:i + 2])
    den = l0 - 2 * l1 + l2
    d = 0.5 * (l0 - l2) / den if den < 0 else 0.0
    d = float(np.clip(d, -0.5, 0.5))
    return float(f[i] + d * (f[1] - f[0])), float(np.exp(l1 - 0.25 * (l0 - l2) * d))


def _half_power(f, a, i, top):
    """Interpolated frequencies where ``a`` falls to ``top / 2`` on both sides of bin ``i`` (None if not found)."""
    half = 0.5 * top
    lo = i
    while lo > 0 and a[lo] > half:
        lo -= 1
    hi = i
    while hi < a.size - 1 and a[hi] > half:
        hi += 1
    if a[lo] > half or a[hi] > half:
        return None
    f1 = f[lo] + (half - a[lo]) / (a[lo + 1] - a[lo]) * (f[lo + 1] - f[lo])
    f2 = f[hi - 1] + (a[hi - 1] - half) / (a[hi - 1] - a[hi]) * (f[hi] - f[hi - 1])
    return float(f1), float(f2)


def peak_at(frf: FRF, indicator: np.ndarray, i: int, prominence_db: float = float("nan")) -> Resonance:
    """The :class:`Resonance` at bin ``i`` of ``indicator`` (a local maximum)."""
    f = frf.frequency_hz
    df = frf.resolution_hz
    f0, top = _parabola(f, indicator, i)
    hp = _half_power(f, indicator, i, top)
    window = HANN_HALF_POWER_BINS * df
    if hp is None:
        bw, zeta, resolved = float("nan"), float("nan"), False
    else:
        bw = hp[1] - hp[0]
        resolved = bw > 2.0 * window
        zeta = 0.5 * np.sqrt(max(bw ** 2 - window ** 2, (0.5 * window) ** 2)) / f0
    shape = frf.frf[i].copy()
    k = int(np.argmax(np.abs(shape)))
    if abs(shape[k]) > 0:
        shape = shape * np.exp(-1j * np.angle(shape[k])) / np.linalg.norm(shape)
    lo, hi = max(i - 2, 0), min(i + 3, f.size)
    return Resonance(f0, float(zeta), float(bw), bool(resolved), shape, float(frf.coherence[lo:hi].mean()),
                     float(prominence_db))


def resonances(frf: FRF, *, f_min: float = 10.0, f_max: float = 200.0, max_peaks: int = 6,
               min_prominence_db: float = 6.0, min_coherence: float = 0.5) -> list[Resonance]:
    """The most prominent resonances in [f_min, f_max] Hz, ascending frequency (module docstring).

    A peak counts when the indicator stands ``min_prominence_db`` above the higher of its two
    flanking minima and the mean coherence around it is at least ``min_coherence``."""
    f = frf.frequency_hz
    ind = modal_indicator(frf, f_min, f_max)
    band = np.flatnonzero((f >= f_min) & (f <= f_max))
    if band.size < 5:
        return []
    sub = 10 * np.log10(np.maximum(ind[band], 1e-300))
    found, props = signal.find_peaks(sub, prominence=min_prominence_db)
    order = np.argsort(props["prominences"])[::-1]
    out = []
    for k in order:
        i = band[found[k]]
        if not 0 < i < f.size - 1:
            continue
        r = peak_at(frf, ind, i, float(props["prominences"][k]))
        if r.coherence >= min_coherence:
            out.append(r)
        if len(out) == max_peaks:
            break
    return sorted(out, key=lambda r: r.frequency_hz)


def nearest_peak_bin(indicator: np.ndarray, frequency_hz: np.ndarray, f0: float, half_width_bins: int = 2) -> int | None:
    """Bin of the indicator's local maximum within ``half_width_bins`` of ``f0`` (None at the edge)."""
    i0 = int(np.argmin(np.abs(frequency_hz - f0)))
    lo, hi = max(i0 - half_width_bins, 1), min(i0 + half_width_bins + 1, indicator.size - 1)
    if hi <= lo:
        return None
    i = lo + int(np.argmax(indicator[lo:hi]))
    return i if 0 < i < indicator.size - 1 else None


def jackknife(values: np.ndarray) -> float:
    """Jackknife standard error from the leave-one-out estimates ``values`` (n,), NaNs dropped."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = v.size
    if n < 2:
        return float("nan")
    return float(np.sqrt((n - 1) / n * np.sum((v - v.mean()) ** 2)))


def resonance_uncertainties(frf: FRF, found: list[Resonance], f_min: float, f_max: float) -> list[tuple[float, float]]:
    """[(sigma frequency Hz, sigma damping ratio)] of each resonance in ``found`` (module docstring)."""
    loo = []
    for i in range(frf.n_segments):
        est = leave_one_out(frf, i)
        loo.append((est, modal_indicator(est, f_min, f_max)))
    out = []
    for resonance in found:
        fs_, zs = [], []
        for est, ind in loo:
            j = nearest_peak_bin(ind, est.frequency_hz, resonance.frequency_hz)
            if j is None:
                continue
            r = peak_at(est, ind, j)
            fs_.append(r.frequency_hz)
            zs.append(r.damping_ratio)
        out.append(_combine(frf, resonance, jackknife(np.array(fs_)), jackknife(np.array(zs))))
    return out


def _combine(frf: FRF, resonance: Resonance, sf: float, sz: float) -> tuple[float, float]:
    floor_f = PARABOLA_ERROR_BINS * frf.resolution_hz
    sigma_f = float(np.hypot(sf if np.isfinite(sf) else frf.resolution_hz, floor_f))
    # damping: the bandwidth is read between bins: one tenth of a bin on each half-power point
    floor_z = 0.1 * np.sqrt(2.0) * frf.resolution_hz / (2.0 * resonance.frequency_hz)
    if not resonance.resolved:   # only an upper bound: the whole window width is unknown
        floor_z = max(floor_z, 0.5 * HANN_HALF_POWER_BINS * frf.resolution_hz / resonance.frequency_hz)
    sigma_z = float(np.hypot(sz if np.isfinite(sz) else floor_z, floor_z))
    return sigma_f, sigma_z


def peaks_between(frf: FRF, f_lo: float, f_hi: float, f_min: float, f_max: float,
                  min_prominence_db: float = 3.0) -> list[Resonance]:
    """Every local maximum of the modal indicator (band ``f_min``..``f_max``) between ``f_lo`` and
    ``f_hi`` Hz standing ``min_prominence_db`` above its flanks, as :class:`Resonance` records (no
    coherence rule: for matching a known resonance, not for finding new ones)."""
    f = frf.frequency_hz
    ind = modal_indicator(frf, f_min, f_max)
    band = np.flatnonzero((f >= max(f_lo, f_min)) & (f <= min(f_hi, f_max)))
    if band.size < 3:
        return []
    lo, hi = max(band[0] - 1, 0), min(band[-1] + 2, f.size)
    sub = 10 * np.log10(np.maximum(ind[lo:hi], 1e-300))
    found, props = signal.find_peaks(sub, prominence=min_prominence_db)
    out = []
    for k, prom in zip(found, props["prominences"]):
        i = lo + k
        if band[0] <= i <= band[-1] and 0 < i < f.size - 1:
            out.append(peak_at(frf, ind, i, float(prom)))
    return out
