"""Stick-slip cycles of a sawtooth force that rings: one record per cycle, ringing not counted.

The rig's rod force (thesis Fig. 4.1 (c)) rises slowly while the pads stick, drops sharply when
they slip, and then rings for tens of ms at the structure's 25-50 Hz modes, often by +-50..100 N
(docs/rig_simulation.md). A level-crossing detector on the raw force counts those oscillations
as extra drops. Here the cycles are found on a zero-phase low-pass copy of the force (cut-off
``lowpass_hz``, default 15 Hz: order-2 Butterworth run forward and backward, -48 dB per octave
above, so ringing at 30 Hz is attenuated ~16x and at 45 Hz ~80x), by a zig-zag: a drop is a fall
of the filtered force by at least ``min_drop_fraction`` of its typical peak-to-trough swing from
the running maximum since the last trough, and the next drop needs the filtered force to rise
again by the same amount (hysteresis relative to the cycle's own drop, not to the force level).

Each detected drop is then timed and measured on the *raw* force, near the filtered peak:

- ``peak``: the raw maximum within one low-pass period before the filtered drop (the force that
  overcame static friction, eq. 4.10);
- ``trough``: the filtered minimum after the drop (the raw minimum is the ringing's undershoot);
- ``drop_time``: the interpolated raw crossing of ``peak - 0.5 (peak - trough)`` after the peak
  (the steepest, best-timed point of the cycle);
- ``fall_time``: from the filtered peak to the filtered trough: the slip's duration as the
  force sees it, widened by the filter by about half a low-pass period (the same for every run; on
  the raw force the fall is cut short at random by the ringing, measured: stick:slip 6 .. 73 for
  one model).

A cycle ``k`` runs from drop ``k`` to drop ``k+1``; its slip is fall ``k`` and its stick the
rest. Cycles starting before ``transient`` s (default 1 s; a run from rest loads its first
stick from the static preload) are not counted. A force without at least ``min_cycles`` such
cycles gets no numbers, only a reason.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from core.errors import InputError
from signals._cycles import check_series

DEFAULT_LOWPASS_HZ = 15.0


@dataclass(frozen=True)
class SawtoothCycles:
    """Per-cycle records of a sawtooth force (all arrays (n_cycles,)).

    has_cycles : at least ``min_cycles`` counted cycles; reason : one sentence;
    start_s : drop time that opens each cycle, s; period_s : to the next drop, s;
    fall_s : slip (fall) duration at the start of the cycle, s; peak_n : raw peak force that
    ends the cycle's stick, N; trough_n : filtered trough after the opening drop, N;
    drop_times_s : (n_cycles + 1,) every counted drop, s; lowpass_hz : detection cut-off;
    trough_time_s : filtered trough after the opening drop, s; peak_time_s : raw peak that ends the
    cycle's stick, s (the stick phase of cycle k is [trough_time_s[k], peak_time_s[k]]).
    """

    has_cycles: bool
    reason: str
    start_s: np.ndarray
    period_s: np.ndarray
    fall_s: np.ndarray
    peak_n: np.ndarray
    trough_n: np.ndarray
    drop_times_s: np.ndarray
    lowpass_hz: float
    trough_time_s: np.ndarray = None
    peak_time_s: np.ndarray = None

    @property
    def n_cycles(self) -> int:
        return int(self.period_s.size)

    @property
    def stick_s(self) -> np.ndarray:
        """(n_cycles,) s: stick duration of each cycle (period minus its fall)."""
        return self.period_s - self.fall_s


def _zigzag(f: np.ndarray, threshold: float) -> list[tuple[int, int]]:
    """(peak index, trough index) of every fall of ``f`` by more than ``threshold`` from its running
    maximum, each followed by a rise of more than ``threshold`` before the next counts."""
    out = []
    seeking_drop = True
    i_ext = 0          # index of the running extreme (max while seeking a drop, min after one)
    for i in range(1, f.size):
        if seeking_drop:
            if f[i] > f[i_ext]:
                i_ext = i
            elif f[i_ext] - f[i] > threshold:
                peak = i_ext
                seeking_drop, i_ext = False, i
                out.append([peak, i])
        else:
            if f[i] < f[i_ext]:
                i_ext = i
                out[-1][1] = i
            elif f[i] - f[i_ext] > threshold:
                seeking_drop, i_ext = True, i
    return [tuple(p) for p in out]


def _crossing_after(t, f, start: int, level: float, stop: int) -> float | None:
    """Interpolated time of the first downward crossing of ``level`` in ``f[start:stop]``."""
    seg = f[start:stop]
    below = np.flatnonzero(seg < level)
    if below.size == 0 or below[0] == 0:
        return None
    j = start + below[0]
    return float(t[j - 1] + (f[j - 1] - level) / (f[j - 1] - f[j]) * (t[j] - t[j - 1]))


def _empty(reason, lowpass_hz, drops=None) -> SawtoothCycles:
    z = np.zeros(0)
    return SawtoothCycles(False, reason, z, z, z, z, z, z if drops is None else drops, float(lowpass_hz), z, z)


def sawtooth_cycles(t, force, *, lowpass_hz: float = DEFAULT_LOWPASS_HZ, transient: float = 1.0,
                    min_drop_fraction: float = 0.3, min_cycles: int = 3,
                    min_rise_to_fall: float = 1.5) -> SawtoothCycles:
    """Cycles of a ringing sawtooth force (see the module docstring).

    Parameters
    ----------
    t : (n,) s, uniform; force : (n,) N
    lowpass_hz : Hz, cut-off of the detection copy; must lie below the ringing and above the
        stick-slip fundamental (15 Hz: fundamentals up to ~8 Hz, ringing from ~25 Hz)
    transient : s after ``t[0]`` before which no cycle is counted
    min_drop_fraction : a drop must fall by this fraction of the filtered force's 2..98 %
        range (over the analysed part) from its running maximum
    min_cycles : fewer counted cycles give no numbers
    min_rise_to_fall : a sawtooth rises (sticks) at least this much longer than it falls; a sine or
        a ring (ratio ~1) is not stick-slip
    """
    t, f = check_series(t, force, "force")
    dt = float(np.median(np.diff(t)))
    fs = 1.0 / dt
    if not (np.isfinite(lowpass_hz) and 0 < lowpass_hz < 0.45 * fs):
        raise InputError("lowpass_hz", f"must be in (0, {0.45 * fs:g}) Hz", lowpass_hz, "use e.g. 15 Hz")
    if not (np.isfinite(transient) and 0 <= transient < t[-1] - t[0]):
        raise InputError("transient", "must be >= 0 s and shorter than the record", transient,
                         f"give less than {t[-1] - t[0]:.4g} s")
    if not 0 < min_drop_fraction < 1:
        raise InputError("min_drop_fraction", "must be in (0, 1)", min_drop_fraction, "use e.g. 0.3")
    if f.size < 3 * int(fs / lowpass_hz):
        return _empty("no stick-slip: the record is shorter than three low-pass periods", lowpass_hz)
    sos = signal.butter(2, lowpass_hz, btype="lowpass", fs=fs, output="sos")
    lp = signal.sosfiltfilt(sos, f)
    start = t[0] + transient
    sel = t >= start
    lo, hi = np.percentile(lp[sel], [2.0, 98.0])
    if not hi - lo > 0:
        return _empty("no stick-slip: the force is constant", lowpass_hz)
    pairs = _zigzag(lp, min_drop_fraction * (hi - lo))
    w = max(int(round(fs / lowpass_hz)), 2)   # one low-pass period, samples
    drops, falls, peaks, troughs, t_troughs, t_peaks = [], [], [], [], [], []
    for i_pk, i_tr in pairs:
        a = max(i_pk - w, 0)
        j_pk = a + int(np.argmax(f[a:i_pk + w // 2 + 1]))
        peak, trough = float(f[j_pk]), float(lp[i_tr])
        swing = peak - trough
        if swing <= 0:
            continue
        stop = min(i_tr + w, f.size)
        t_drop = _crossing_after(t, f, j_pk, peak - 0.5 * swing, stop)
        if t_drop is None:
            continue
        drops.append(t_drop)
        falls.append(t[i_tr] - t[i_pk])
        peaks.append(peak)
        troughs.append(trough)
        t_troughs.append(t[i_tr])
        t_peaks.append(t[j_pk])
    drops, falls, peaks, troughs, t_troughs, t_peaks = map(np.asarray, (drops, falls, peaks, troughs, t_troughs,
                                                                         t_peaks))
    keep = drops >= start
    drops, falls, peaks, troughs = drops[keep], falls[keep], peaks[keep], troughs[keep]
    t_troughs, t_peaks = t_troughs[keep], t_peaks[keep]
    n = drops.size - 1
    if n < min_cycles:
        return _empty(f"no sustained stick-slip: {max(n, 0)} complete sawtooth cycles after {start:.3g} s "
                      f"(need {min_cycles}; drops are falls of the {lowpass_hz:g} Hz low-passed force by "
                      f"{min_drop_fraction:g} of its range)", lowpass_hz, drops)
    period = np.diff(drops)
    ratio = (period.sum() - falls[:-1].sum()) / max(falls[:-1].sum(), 1e-300)
    if ratio < min_rise_to_fall:
        return _empty(f"no stick-slip: the force oscillates but is not a sawtooth (rise/fall time ratio {ratio:.3g} "
                      f"< {min_rise_to_fall:g})", lowpass_hz, drops)
    return SawtoothCycles(True, f"{n} sawtooth cycles after t = {drops[0]:.4g} s", drops[:-1], period, falls[:-1],
                          peaks[1:], troughs[:-1], drops, float(lowpass_hz), t_troughs[:-1], t_peaks[1:])
