"""Stick-slip analysis of a time series: relative velocity at a contact, or a sawtooth force.

Two entry points, one result type:

* :func:`analyze_relative_velocity` -- stick is ``|v_rel| < stick_tolerance``. Phase boundaries are
  located by linear interpolation of ``|v_rel|`` at the tolerance (sub-sample accuracy), so the
  period of a sampled limit cycle is not quantised to the sample interval.
* :func:`analyze_force` -- a sawtooth force such as the rig's rod force (thesis Fig. 4.1 (c)):
  stick is the slowly rising ramp, slip the sharp drop. Cycles are timed at the interpolated
  downward crossing of the mid level (the steepest, hence best-timed, part of a cycle).

Cycles are counted between successive stick onsets (slip -> stick); for the force the drop
crossing marks the same point of every cycle. By default the first complete cycle is discarded
(a start from rest is not on the limit cycle) and further leading cycles are discarded while their
period is more than ``settle_tolerance`` from the median of the rest ("until periods settle"). An
explicit ``transient`` (s) replaces that rule: only phases that begin at ``t[0] + transient`` or
later count.

A signal without stick-slip never gets a number: ``has_stick_slip`` is False, frequency, period,
ratio and spread are None, and ``reason`` says what was missing.

Three robustness rules are specific to velocity signals and are written here because they decide
results: (1) phases shorter than ``min_phase_samples`` samples are merged into their neighbours
(noise chattering across the tolerance at a transition); (2) an excursion out of the band that
never reaches ``min_slip_factor`` times the tolerance is noise, not slip; (3) a "stick" during which ``v_rel``
merely passes through zero -- shorter than ``pass_through_factor`` times the time a straight pass
through the band ``2*stick_tolerance`` would take at the entry slope -- is a zero crossing of an
oscillation, not stick, and is merged into the surrounding slip.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.errors import InputError

_NO_CYCLES = ("fewer than {need} complete stick-slip cycles after the transient (found {n}; "
              "{total} in the whole signal)")


@dataclass(frozen=True)
class StickSlipResult:
    """Stick-slip summary of one time series (all times in s, from the signal's own clock).

    Attributes
    ----------
    has_stick_slip : True when at least ``min_cycles`` complete cycles were found
    reason : why there is (or is not) stick-slip, one sentence
    signal : ``"relative_velocity"`` or ``"force"``
    frequency_hz, period_s : 1/mean(period) Hz and mean period s, or None
    periods_s : (n_cycles,) s, period of each counted cycle
    cycle_onsets_s : (n_cycles + 1,) s, the instants that delimit the counted cycles
    stick_intervals, slip_intervals : (n, 2) s, [start, end] of every complete phase that starts
        inside the analysis window
    stick_slip_ratio : total stick time / total slip time over the counted cycles, or None
    period_spread : std/mean of the periods (ddof=1; 0 for a single cycle), or None
    slip_velocity_amplitude : mean over counted cycles of the peak ``|v_rel|`` in slip, m/s
        (velocity analysis only)
    displacement_amplitude : mean over counted cycles of (max - min)/2 of ``position``, m
        (only when a position was given)
    force_drop : mean over counted cycles of peak minus trough force, N (force analysis only)
    phase_position, phase_velocity : (m,) m and m/s, position and v_rel over the counted cycles
        (the phase plot of thesis Fig. 2.7 / 6.4); None without a position
    n_cycles : number of counted cycles
    analysis_start_s : start of the analysis window after the transient, s
    """

    has_stick_slip: bool
    reason: str
    signal: str
    frequency_hz: float | None
    period_s: float | None
    periods_s: np.ndarray
    cycle_onsets_s: np.ndarray
    stick_intervals: np.ndarray
    slip_intervals: np.ndarray
    stick_slip_ratio: float | None
    period_spread: float | None
    slip_velocity_amplitude: float | None
    displacement_amplitude: float | None
    force_drop: float | None
    phase_position: np.ndarray | None
    phase_velocity: np.ndarray | None
    n_cycles: int
    analysis_start_s: float

    def summary(self) -> dict:
        """JSON-ready dictionary (SI values, keys with units)."""
        return {
            "has_stick_slip": self.has_stick_slip, "reason": self.reason, "signal": self.signal,
            "frequency_hz": self.frequency_hz, "period_s": self.period_s,
            "n_cycles": self.n_cycles, "stick_slip_ratio": self.stick_slip_ratio,
            "period_spread": self.period_spread,
            "slip_velocity_amplitude_m_per_s": self.slip_velocity_amplitude,
            "displacement_amplitude_m": self.displacement_amplitude,
            "force_drop_n": self.force_drop, "analysis_start_s": self.analysis_start_s,
            "stick_intervals_s": self.stick_intervals.tolist(),
            "slip_intervals_s": self.slip_intervals.tolist(),
        }


# ----------------------------------------------------------------------------- input checks
def _check_series(t, y, name: str):
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or y.shape != t.shape:
        raise InputError(name, "must be a 1-D array with the same length as t",
                         f"t {t.shape}, {name} {y.shape}", f"pass {name} sampled at the times t")
    if t.size < 4:
        raise InputError(name, "needs at least 4 samples", t.size, "pass a longer time series")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise InputError(name, "must be finite (no NaN or inf)", "non-finite samples",
                         "remove or interpolate the missing samples first")
    if np.any(np.diff(t) <= 0):
        raise InputError("t", "must be strictly increasing", "non-increasing samples",
                         "sort the samples by time and drop duplicates")
    return t, y


def _check_transient(transient, t):
    if transient is None:
        return None
    transient = float(transient)
    if not np.isfinite(transient) or transient < 0:
        raise InputError("transient", "must be a duration >= 0 s", transient, "give seconds, e.g. 0.5")
    if t[0] + transient >= t[-1]:
        raise InputError("transient", "must be shorter than the signal", transient,
                         f"give less than {t[-1] - t[0]:.6g} s")
    return transient


# ----------------------------------------------------------------------------- velocity analysis
def _runs(mask: np.ndarray):
    """Run-length encoding: (starts, ends exclusive, values)."""
    change = np.flatnonzero(np.diff(mask.astype(np.int8))) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [mask.size]))
    return starts, ends, mask[starts]


def _merge_short_runs(mask: np.ndarray, min_samples: int) -> np.ndarray:
    """Flip interior runs shorter than ``min_samples`` to the state of their neighbours."""
    mask = mask.copy()
    starts, ends, _ = _runs(mask)
    for s, e in zip(starts[1:-1], ends[1:-1]):
        if e - s < min_samples:
            mask[s:e] = not mask[s]
    return mask


def _crossing_time(t, a, i, tol, crossing):
    """Time where ``a`` (= |v_rel|) crosses ``tol`` between samples i and i+1.

    ``crossing="log"`` interpolates ``log|v_rel|`` (exact for an exponential approach to or
    departure from stick, which is what a steep regularized friction slope produces); it falls
    back to linear when a sample is exactly 0 (exact stick of a switch-law solution).
    """
    a0, a1 = a[i], a[i + 1]
    if crossing == "log" and a0 > 0 and a1 > 0 and a0 != a1:
        frac = np.log(a0 / tol) / np.log(a0 / a1)
    elif a0 != a1:
        frac = (a0 - tol) / (a0 - a1)
    else:
        frac = 0.5
    return t[i] + float(np.clip(frac, 0.0, 1.0)) * (t[i + 1] - t[i])


def _reject_pass_throughs(t, a, mask, tol, factor):
    """Merge stick runs that are zero crossings of an oscillation into the surrounding slip."""
    mask = mask.copy()
    starts, ends, values = _runs(mask)
    for s, e, stuck in zip(starts, ends, values):
        if not stuck or (s == 0 and e == mask.size):
            continue
        # the slope where |v_rel| enters the band (or leaves it, for a run at the start)
        k = s if s > 0 else e
        slope = abs(a[k] - a[k - 1]) / (t[k] - t[k - 1])
        t_pass = 2.0 * tol / slope if slope > 0 else np.inf
        if t[e - 1] - t[s] < factor * t_pass:
            mask[s:e] = False
    return mask


def _reject_noise_slips(a, mask, tol, factor):
    """Merge slip runs whose peak ``|v_rel|`` stays below ``factor * tol`` into stick (noise)."""
    mask = mask.copy()
    starts, ends, values = _runs(mask)
    for s, e, stuck in zip(starts, ends, values):
        if not stuck and np.max(a[s:e]) < factor * tol:
            mask[s:e] = True
    return mask


def _settle(onsets: np.ndarray, transient, t0, settle_tolerance):
    """Drop leading cycles (the first one, then unsettled ones) unless ``transient`` is explicit."""
    if transient is not None:
        return onsets[onsets >= t0 + transient]
    onsets = onsets[1:]  # the first complete cycle starts from rest, not on the limit cycle
    while onsets.size >= 4:
        periods = np.diff(onsets)
        ref = np.median(periods[1:])
        if abs(periods[0] - ref) <= settle_tolerance * ref:
            break
        onsets = onsets[1:]
    return onsets


def _empty_result(signal, reason, start, stick=None, slip=None):
    empty = np.zeros((0, 2))
    return StickSlipResult(
        has_stick_slip=False, reason=reason, signal=signal, frequency_hz=None, period_s=None,
        periods_s=np.zeros(0), cycle_onsets_s=np.zeros(0),
        stick_intervals=empty if stick is None else stick, slip_intervals=empty if slip is None else slip,
        stick_slip_ratio=None, period_spread=None, slip_velocity_amplitude=None,
        displacement_amplitude=None, force_drop=None, phase_position=None, phase_velocity=None,
        n_cycles=0, analysis_start_s=float(start))


def _intervals(starts, ends, t_from):
    """Pair each start with the first end after it; keep pairs starting at or after ``t_from``."""
    out = []
    for s in starts[starts >= t_from]:
        later = ends[ends > s]
        if later.size:
            out.append((s, later[0]))
    return np.asarray(out, dtype=float).reshape(-1, 2)


def _cycle_statistics(onsets, stick, slip):
    periods = np.diff(onsets)
    t_a, t_b = onsets[0], onsets[-1]
    inside = lambda iv: iv[(iv[:, 0] >= t_a - 1e-12) & (iv[:, 1] <= t_b + 1e-12)]
    stick_time = float(np.sum(np.diff(inside(stick), axis=1)))
    slip_time = float(np.sum(np.diff(inside(slip), axis=1)))
    ratio = stick_time / slip_time if slip_time > 0 else None
    spread = float(np.std(periods, ddof=1) / np.mean(periods)) if periods.size > 1 else 0.0
    return periods, ratio, spread


def analyze_relative_velocity(t, v_rel, stick_tolerance, *, position=None, transient=None,
                              min_cycles: int = 2, settle_tolerance: float = 0.05,
                              min_phase_samples: int = 3, pass_through_factor: float = 3.0,
                              min_slip_factor: float = 5.0, crossing: str = "log"
                              ) -> StickSlipResult:
    """Stick-slip analysis of a relative velocity at a contact.

    Parameters
    ----------
    t : (n,) s, strictly increasing
    v_rel : (n,) m/s (or rad/s), relative velocity at the contact
    stick_tolerance : m/s, stick is ``|v_rel| < stick_tolerance``
    position : (n,) m, optional; gives the displacement amplitude and the phase plot
    transient : s, optional; discard everything before ``t[0] + transient`` (default: discard
        the first cycle and then cycles until the periods settle, see the module docstring)
    min_cycles : complete cycles needed to report stick-slip
    settle_tolerance : relative period deviation that counts as "not settled yet"
    min_phase_samples : phases shorter than this many samples are merged (noise chatter)
    pass_through_factor : see the module docstring (zero crossings are not stick)
    min_slip_factor : a slip must reach ``|v_rel| >= min_slip_factor * stick_tolerance``;
        smaller excursions out of the band are noise and count as stick
    crossing : ``"log"`` (default) or ``"linear"`` interpolation of ``|v_rel|`` at the tolerance;
        log is exact for exponential transitions (regularized friction: on the Octave SDOF
        reference decimated to 0.1 ms it gives the stick:slip ratio of the 0.01 ms run to 0.02 %,
        linear is 0.2 % off), linear is exact for piecewise-linear signals

    Returns
    -------
    StickSlipResult
    """
    t, v = _check_series(t, v_rel, "v_rel")
    if position is not None:
        _, position = _check_series(t, position, "position")
    if crossing not in ("log", "linear"):
        raise InputError("crossing", 'must be "log" or "linear"', crossing, 'use crossing="log"')
    tol = float(stick_tolerance)
    if not np.isfinite(tol) or tol <= 0:
        raise InputError("stick_tolerance", "must be > 0 m/s", stick_tolerance, "give e.g. 1e-3 m/s")
    transient = _check_transient(transient, t)
    start = t[0] + (transient or 0.0)
    a = np.abs(v)
    mask = _merge_short_runs(a < tol, min_phase_samples)
    mask = _reject_noise_slips(a, mask, tol, min_slip_factor)
    mask = _reject_pass_throughs(t, a, mask, tol, pass_through_factor)
    mask = _merge_short_runs(mask, min_phase_samples)
    if not mask.any():
        return _empty_result("relative_velocity", f"no stick: |v_rel| never stays below the stick "
                             f"tolerance {tol:g} m/s (continuous slip)", start)
    if mask.all():
        return _empty_result("relative_velocity", f"no slip: |v_rel| never leaves the stick band "
                             f"(tolerance {tol:g} m/s; excursions below {min_slip_factor:g}x the "
                             "tolerance count as noise)", start)
    starts, _, values = _runs(mask)
    bounds = starts[1:]  # boundary between samples b-1 and b
    times = np.array([_crossing_time(t, a, b - 1, tol, crossing) for b in bounds])
    stick_on = times[values[1:]]       # slip -> stick
    slip_on = times[~values[1:]]       # stick -> slip
    stick = _intervals(stick_on, slip_on, start)
    slip = _intervals(slip_on, stick_on, start)
    onsets = _settle(stick_on, transient, t[0], settle_tolerance)
    n = max(onsets.size - 1, 0)
    if n < min_cycles:
        if stick_on.size == 0:
            why = "the contact never re-sticks after slipping"
        elif values[-1] and stick_on.size + slip_on.size <= 2:
            why = "the contact ends stuck after at most one slip"
        else:
            why = _NO_CYCLES.format(need=min_cycles, n=n, total=max(stick_on.size - 1, 0))
        return _empty_result("relative_velocity", f"no sustained stick-slip: {why}", start, stick, slip)
    periods, ratio, spread = _cycle_statistics(onsets, stick, slip)
    window = (t >= onsets[0]) & (t <= onsets[-1])
    peaks, disp = [], []
    for t_a, t_b in zip(onsets[:-1], onsets[1:]):
        cyc = slice(np.searchsorted(t, t_a), np.searchsorted(t, t_b, side="right"))
        slipping = a[cyc][~mask[cyc]]
        peaks.append(np.max(slipping) if slipping.size else 0.0)
        if position is not None:
            disp.append(0.5 * (np.max(position[cyc]) - np.min(position[cyc])))
    mean_period = float(np.mean(periods))
    return StickSlipResult(
        has_stick_slip=True,
        reason=f"{n} stick-slip cycles after t = {onsets[0]:.6g} s",
        signal="relative_velocity", frequency_hz=1.0 / mean_period, period_s=mean_period,
        periods_s=periods, cycle_onsets_s=onsets, stick_intervals=stick, slip_intervals=slip,
        stick_slip_ratio=ratio, period_spread=spread,
        slip_velocity_amplitude=float(np.mean(peaks)),
        displacement_amplitude=float(np.mean(disp)) if disp else None, force_drop=None,
        phase_position=None if position is None else position[window],
        phase_velocity=None if position is None else v[window],
        n_cycles=n, analysis_start_s=float(start))


# ----------------------------------------------------------------------------- force analysis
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
