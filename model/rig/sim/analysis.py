"""Analyses of a simulated rig run (pure functions of a :class:`~model.rig.sim.simulate.RigTrajectory`).

* :func:`stick_slip` -- stick-slip frequency and stick:slip ratio from the rod force (what the rig
  measures, :func:`signals.stickslip.analyze_force`) and from the pads' slip velocities
  (:func:`signals.stickslip.analyze_relative_velocity`): per pad and for the disc relative
  to the caliper (the mean of the two pads' slip, thesis Fig. 6.2's "stick" of the disc).
* :func:`caliper_spectrum` -- caliper z acceleration spectrum (Fig. 6.5) with the dataset
  functions of :mod:`signals.spectra`.
* :func:`energy_balance` -- eq. (6.1)'s idea checked exactly: over [t0, t1] the work of the wire,
  of friction and of damping equals the change of kinetic + potential energy.
* :func:`gross_slips` -- the slip intervals of the disc relative to the caliper.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from signals.stickslip import StickSlipResult, analyze_force, analyze_relative_velocity
from core.errors import InputError


@dataclass(frozen=True)
class RigStickSlip:
    """force : from the rod force F; disc : disc vs caliper (mean pad slip velocity); pads : per pad."""
    force: StickSlipResult
    disc: StickSlipResult
    pads: tuple[StickSlipResult, ...]

    def summary(self) -> dict:
        def one(r):
            return {"has_stick_slip": r.has_stick_slip, "frequency_hz": r.frequency_hz,
                    "stick_slip_ratio": r.stick_slip_ratio, "n_cycles": r.n_cycles, "period_spread": r.period_spread,
                    "reason": r.reason}
        return {"rod_force": one(self.force), "disc_vs_caliper": one(self.disc), "pads": [one(p) for p in self.pads]}


def stick_slip(traj, transient: float | None = None, stick_tolerance: float | None = None,
               gross_tolerance: float = 2e-3) -> RigStickSlip:
    """Stick-slip of a run (see module docstring); ``stick_tolerance`` m/s (per pad) defaults to the
    run's. The disc-vs-caliper analysis uses ``gross_tolerance`` (2 mm/s, just above eq. 5.2's
    v_d = 1.8 mm/s where friction is fully dynamic): the pads ring after every gross slip and
    cross a finer band many times (micro-slips), which is not the stick-slip cycle of Fig. 6.2."""
    tol = traj.stick_tolerance if stick_tolerance is None else stick_tolerance
    force = analyze_force(traj.t, traj.wire_tension, transient=transient)
    disc = analyze_relative_velocity(traj.t, traj.slip_velocity.mean(axis=1), gross_tolerance, transient=transient,
                                     position=traj.caliper_angle)
    pads = tuple(analyze_relative_velocity(traj.t, traj.slip_velocity[:, i], tol, transient=transient)
                 for i in range(traj.slip_velocity.shape[1]))
    return RigStickSlip(force, disc, pads)


def gross_slips(traj, gross_tolerance: float = 2e-3) -> np.ndarray:
    """(n, 2) s: [start, end] of every complete slip of the disc relative to the caliper
    (mean pad slip velocity above ``gross_tolerance`` m/s, see :func:`stick_slip`)."""
    r = analyze_relative_velocity(traj.t, traj.slip_velocity.mean(axis=1), gross_tolerance, transient=0.0,
                                  min_cycles=1)
    return r.slip_intervals


@dataclass(frozen=True)
class CaliperSpectrum:
    """frequency_hz (n_f,) Hz; amplitude (n_f,) m/s^2; resolution_hz; peaks [(f Hz, amplitude)]; window s."""
    channel: str
    frequency_hz: np.ndarray
    amplitude: np.ndarray
    resolution_hz: float
    peaks: tuple
    window: tuple[float, float]


def caliper_spectrum(traj, channel: str = "a1z", t_start: float | None = None, t_end: float | None = None,
                     f_max: float = 200.0) -> CaliperSpectrum:
    """Hann amplitude spectrum of a caliper acceleration channel (Fig. 6.5: caliper Z), band-passed
    20 Hz..min(4 kHz, 0.45 fs) as Appendix C; default window: the second half of the run."""
    from signals.spectra import amplitude_spectrum, bandpass, spectral_peaks

    t = traj.t
    a = t[0] + 0.5 * (t[-1] - t[0]) if t_start is None else t_start
    b = t[-1] if t_end is None else t_end
    sel = (t >= a) & (t <= b)
    if sel.sum() < 64:
        raise InputError("spectrum window", "must hold at least 64 samples", (a, b), "simulate longer or widen the window")
    x = bandpass(traj.column(channel)[sel], traj.sample_rate, high_hz=min(4000.0, 0.45 * traj.sample_rate))
    sp = amplitude_spectrum(x, traj.sample_rate, channels=(channel,))
    amp = np.abs(sp.amplitude[:, 0])
    peaks = spectral_peaks(sp.frequency_hz, amp, n=6, f_min=max(sp.resolution_hz, 5.0), f_max=f_max)
    return CaliperSpectrum(channel, sp.frequency_hz, amp, sp.resolution_hz,
                           tuple((p.frequency_hz, p.amplitude) for p in peaks), (float(a), float(b)))


@dataclass(frozen=True)
class EnergyBalance:
    """Over [t0, t1] (s), J: wire work, friction work (<= 0), damping work (<= 0), change of kinetic
    and of potential energy; residual = work total - energy change; relative = residual / scale,
    scale = max(|terms|)."""
    t0: float
    t1: float
    wire_work: float
    friction_work: float
    damping_work: float
    kinetic_change: float
    potential_change: float
    residual: float
    relative: float


def energies(traj) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and potential energy (n,) J of the reduced structure (M = I; potential of the linear
    stiffness without the wire and of the constant force f0)."""
    rig = traj.rig
    kinetic = 0.5 * np.einsum("ij,ij->i", traj.qd, traj.qd @ rig.M.T)
    potential = 0.5 * np.einsum("ij,ij->i", traj.q, traj.q @ rig.K.T) - traj.q @ rig.f0
    return kinetic, potential


def energy_balance(traj, t0: float, t1: float) -> EnergyBalance:
    """Energy balance over [t0, t1] from the integrated work of a run made with ``energy=True``."""
    if traj.work is None:
        raise InputError("trajectory", "must carry the work integrals", None, "simulate with energy=True (cvodes)")
    K = traj.rig.K
    if not np.allclose(K, K.T, rtol=0, atol=1e-9 * np.abs(K).max()):
        raise InputError("reduced stiffness", "must be symmetric for a potential energy", "non-symmetric", "check the model")
    i0, i1 = int(np.searchsorted(traj.t, t0)), int(np.searchsorted(traj.t, t1))
    i1 = min(i1, traj.t.size - 1)
    kin, pot = energies(traj)
    dW = traj.work[i1] - traj.work[i0]
    dK, dP = kin[i1] - kin[i0], pot[i1] - pot[i0]
    residual = float(dW.sum() - dK - dP)
    scale = float(max(np.abs(dW).max(), abs(dK), abs(dP)))
    return EnergyBalance(float(traj.t[i0]), float(traj.t[i1]), float(dW[0]), float(dW[1]), float(dW[2]), float(dK),
                         float(dP), residual, residual / scale if scale > 0 else 0.0)
