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

import numpy as np

from signals._cycles import NO_CYCLES as _NO_CYCLES
from signals._cycles import StickSlipResult
from signals._cycles import check_series as _check_series
from signals._cycles import check_transient as _check_transient
from signals._cycles import empty_result as _empty_result
from signals._cycles import settle as _settle
from signals.stickslip_force import analyze_force
from core.errors import InputError

__all__ = ["StickSlipResult", "analyze_force", "analyze_relative_velocity"]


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
    stick_tolerance : m/s, stick is ``|v_rel| < stick_tolerance``; choose it above the noise
        (>= 3x its rms) or noise in stick is read as slip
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
