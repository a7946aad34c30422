"""Stick-slip analysis of a sawtooth force (see :mod:`signals.stickslip`)."""
from __future__ import annotations

import numpy as np

from signals._cycles import NO_CYCLES as _NO_CYCLES
from signals._cycles import StickSlipResult
from signals._cycles import check_series as _check_series
from signals._cycles import check_transient as _check_transient
from signals._cycles import empty_result as _empty_result
from signals._cycles import settle as _settle


def _drop_crossings(t, f, level, band):
    """Interpolated downward crossings of ``level``, with hysteresis ``level +- band``."""
    out, armed = [], False
    last_above = None
    for i in range(f.size):
        if f[i] > level + band:
            armed = True
        if f[i] >= level:
            last_above = i
        if armed and f[i] < level - band and last_above is not None and last_above < f.size - 1:
            j = last_above
            out.append(t[j] + (f[j] - level) / (f[j] - f[j + 1]) * (t[j + 1] - t[j]))
            armed = False
    return np.asarray(out)


def analyze_force(t, force, *, transient=None, min_cycles: int = 2, settle_tolerance: float = 0.05,
                  min_rise_to_drop: float = 1.5, min_samples_per_cycle: int = 10) -> StickSlipResult:
    """Stick-slip analysis of a sawtooth force (stick = rising ramp, slip = sharp drop).

    Parameters
    ----------
    t : (n,) s, strictly increasing
    force : (n,) N, e.g. the rig's rod force
    transient : s, optional (see :func:`analyze_relative_velocity`)
    min_cycles, settle_tolerance : as in :func:`analyze_relative_velocity`
    min_rise_to_drop : a cycle is a sawtooth when its rise (stick) lasts at least this many times
        its drop (slip); a sine or a decaying ring (ratio ~1) is not stick-slip
    min_samples_per_cycle : shorter "cycles" are noise, not stick-slip

    Returns
    -------
    StickSlipResult, with ``slip_velocity_amplitude`` None and ``force_drop`` in N. Stick
    intervals run from the trough after a drop to the next peak; slip from the peak to the trough.
    The frequency is that of the velocity analysis of the same run, but the ratio is not: a
    spring force keeps rising briefly after slip starts (the mass still moves forward), so on the
    Octave SDOF reference the force gives stick:slip 3.48 where ``|v_rel| < 5e-4 m/s`` gives 3.01.
    """
    t, f = _check_series(t, force, "force")
    transient = _check_transient(transient, t)
    start = t[0] + (transient or 0.0)
    # the level comes from the second half of the window: a start-up ramp (the first stick loads
    # from rest) would otherwise pull the percentiles below the limit cycle
    sel = t >= start + 0.5 * (t[-1] - start)
    lo, hi = np.percentile(f[sel], [5.0, 95.0])
    if hi - lo <= 0:
        return _empty_result("force", "no stick-slip: the force is constant", start)
    level, band = 0.5 * (lo + hi), 0.25 * (hi - lo)
    crossings = _drop_crossings(t, f, level, band)
    crossings = crossings[crossings >= start]
    if crossings.size < 2:
        return _empty_result("force", "no stick-slip: the force has no repeated drops "
                             f"through its mid level {level:.6g} N", start)
    # phases inside each crossing-to-crossing span: trough (stick onset), then peak (slip onset)
    troughs, peaks = [], []
    for c_a, c_b in zip(crossings[:-1], crossings[1:]):
        idx = np.arange(np.searchsorted(t, c_a), np.searchsorted(t, c_b))
        if idx.size < 2:
            continue
        i_tr = idx[np.argmin(f[idx])]
        rest = idx[idx >= i_tr]
        troughs.append(i_tr)
        peaks.append(rest[np.argmax(f[rest])])
    troughs, peaks = np.asarray(troughs, int), np.asarray(peaks, int)
    stick = np.column_stack((t[troughs], t[peaks])) if troughs.size else np.zeros((0, 2))
    slip = (np.column_stack((t[peaks[:-1]], t[troughs[1:]])) if troughs.size > 1 else np.zeros((0, 2)))
    onsets = _settle(crossings, transient, t[0], settle_tolerance)
    n = max(onsets.size - 1, 0)
    dt = float(np.median(np.diff(t)))
    if n < min_cycles:
        why = _NO_CYCLES.format(need=min_cycles, n=n, total=max(crossings.size - 1, 0))
        return _empty_result("force", f"no sustained stick-slip: {why}",
                             start, stick, slip)
    periods = np.diff(onsets)
    if np.median(periods) < min_samples_per_cycle * dt:
        return _empty_result("force", f"no stick-slip: drops every {np.median(periods):.3g} s are "
                             f"fewer than {min_samples_per_cycle} samples apart (noise)", start, stick, slip)
    # a cycle [c_k, c_k+1] is: end of the drop, the stick ramp (trough_k -> peak_k), start of the
    # next drop; so its slip time is its period minus its stick time
    counted = (stick[:, 0] >= onsets[0]) & (stick[:, 1] <= onsets[-1])
    stick_time = float(np.sum(np.diff(stick[counted], axis=1)))
    slip_time = float(np.sum(periods)) - stick_time
    if slip_time <= 0 or stick_time < min_rise_to_drop * slip_time:
        ratio = stick_time / slip_time if slip_time > 0 else float("inf")
        return _empty_result("force", f"no stick-slip: the force oscillates but is not a sawtooth "
                             f"(rise/drop time ratio {ratio:.3g} < {min_rise_to_drop:g})", start, stick, slip)
    drops = [f[p] - f[q] for p, q in zip(peaks[:-1], troughs[1:])
             if onsets[0] <= t[p] and t[q] <= onsets[-1]]
    mean_period = float(np.mean(periods))
    spread = float(np.std(periods, ddof=1) / mean_period) if periods.size > 1 else 0.0
    return StickSlipResult(
        has_stick_slip=True, reason=f"{n} sawtooth cycles after t = {onsets[0]:.6g} s",
        signal="force", frequency_hz=1.0 / mean_period, period_s=mean_period, periods_s=periods,
        cycle_onsets_s=onsets, stick_intervals=stick, slip_intervals=slip,
        stick_slip_ratio=stick_time / slip_time, period_spread=spread,
        slip_velocity_amplitude=None, displacement_amplitude=None,
        force_drop=float(np.mean(drops)) if drops else None, phase_position=None, phase_velocity=None,
        n_cycles=n, analysis_start_s=float(start))
