"""Dataset-level processing of thesis chapter 4: stick-slip from the rod force, time windows, eq. (4.10).

The array-level spectra, band-pass and peak functions (and what Appendix C does differently) live
in :mod:`signals.spectra`; the stick-slip cycle analysis in :mod:`signals.stickslip`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError
from signals.stickslip import StickSlipResult, analyze_force


def stick_slip_from_rod_force(dataset, *, channel: str = "F", transient: float | None = None) -> StickSlipResult:
    """Stick-slip of a rig run from the rod-force sawtooth (thesis Fig. 4.1 (c), section 6.1)."""
    return analyze_force(dataset.time, dataset.column(channel), transient=transient)


def time_window(dataset, t_start: float | None, t_end: float | None) -> slice:
    """Sample slice of ``[t_start, t_end)`` s (Appendix C analyses t1 = 4 s to t2 = 5.8 s)."""
    t = dataset.time
    a = t[0] if t_start is None else t_start
    b = t[-1] + 1.0 / dataset.sample_rate if t_end is None else t_end
    if not (t[0] <= a < b) or a >= t[-1]:
        raise InputError("time window", f"must lie inside the record [{t[0]:g}, {t[-1]:g}] s",
                         (t_start, t_end), "choose t_start < t_end inside the record")
    i0, i1 = np.searchsorted(t, a), np.searchsorted(t, b)
    if i1 - i0 < 8:
        raise InputError("time window", "must contain at least 8 samples", (t_start, t_end), "widen it")
    return slice(int(i0), int(i1))


@dataclass(frozen=True)
class StaticFriction:
    """mu_s from eq. (4.10) with the mean cycle-peak rod force (mu_s_mean_peak) and with the
    largest one (mu_s_max, what the thesis did with F = 1100 N "as seen in Figure 4.1");
    peak_forces : (n_cycles,) N; pressure Pa (mean of channel p)."""

    mu_s_mean_peak: float
    mu_s_max: float
    peak_forces: np.ndarray
    pressure: float


def static_friction(dataset, *, piston_radius: float = 0.030, disc_radius: float = 0.18,
                    effective_radius: float = 0.137, transient: float | None = None) -> StaticFriction:
    """Static friction coefficient of a run by torque equilibrium (eq. 4.10) at each slip onset.

    The rod force at the end of every stick (the sawtooth peak) is the force that overcame
    static friction; geometry defaults are the thesis's (section 4.3.2), m.
    """
    from calib.data.wire import static_friction_from_torque

    result = stick_slip_from_rod_force(dataset, transient=transient)
    if not result.has_stick_slip:
        raise InputError("rod force", "must show stick-slip to give a static friction", result.reason,
                         "check channel F or the time window")
    t = dataset.time
    counted = result.stick_intervals[(result.stick_intervals[:, 0] >= result.cycle_onsets_s[0])
                                     & (result.stick_intervals[:, 1] <= result.cycle_onsets_s[-1])]
    idx = np.clip(np.round((counted[:, 1] - t[0]) * dataset.sample_rate).astype(int), 0, t.size - 1)
    peaks = dataset.column("F")[idx]
    p = float(np.mean(dataset.column("p")))
    geometry = dict(pressure=p, piston_radius=piston_radius, disc_radius=disc_radius,
                    effective_radius=effective_radius)
    return StaticFriction(mu_s_mean_peak=static_friction_from_torque(float(np.mean(peaks)), **geometry),
                          mu_s_max=static_friction_from_torque(float(np.max(peaks)), **geometry),
                          peak_forces=peaks, pressure=p)
