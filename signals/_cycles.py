"""Shared pieces of the stick-slip analyses: the result type, input checks, transient rule."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError

NO_CYCLES = ("fewer than {need} complete stick-slip cycles after the transient (found {n}; "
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
def check_series(t, y, name: str):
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


def check_transient(transient, t):
    if transient is None:
        return None
    transient = float(transient)
    if not np.isfinite(transient) or transient < 0:
        raise InputError("transient", "must be a duration >= 0 s", transient, "give seconds, e.g. 0.5")
    if t[0] + transient >= t[-1]:
        raise InputError("transient", "must be shorter than the signal", transient,
                         f"give less than {t[-1] - t[0]:.6g} s")
    return transient


def settle(onsets: np.ndarray, transient, t0, settle_tolerance):
    """Cycle delimiters (s) that count: drop leading cycles (the first one, then unsettled ones) unless ``transient`` is explicit."""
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


def empty_result(signal, reason, start, stick=None, slip=None):
    """A result that says there is no stick-slip, and why (never a made-up number)."""
    empty = np.zeros((0, 2))
    return StickSlipResult(
        has_stick_slip=False, reason=reason, signal=signal, frequency_hz=None, period_s=None,
        periods_s=np.zeros(0), cycle_onsets_s=np.zeros(0),
        stick_intervals=empty if stick is None else stick, slip_intervals=empty if slip is None else slip,
        stick_slip_ratio=None, period_spread=None, slip_velocity_amplitude=None,
        displacement_amplitude=None, force_drop=None, phase_position=None, phase_velocity=None,
        n_cycles=0, analysis_start_s=float(start))
