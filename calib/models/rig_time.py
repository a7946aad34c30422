"""Time-domain features of the rig model from the driven stick-slip simulation.

From one run of :func:`model.rig.sim.simulate.simulate_rig` (smooth eq. 5.2 law of the rig file, or with
``options = { friction = "switch" }`` the switch law with elasto-plastic pad stick) over
``duration`` s, cycles counted after ``transient`` s (:func:`model.rig.sim.analysis.stick_slip`):

- ``stick_slip_frequency`` Hz, ``stick_slip_ratio`` - (mean stick / mean slip duration) and
  ``stick_fraction`` - (= ratio / (1 + ratio)): from the disc's slip relative to the caliper (mean of
  the two pads), the quantity of Fig. 6.2 behind the thesis's "1-to-9 in favour of stick". Not from
  the rod force: its sawtooth detector counts the ringing after a slip as extra drops (measured with
  the simulation branch's code: 5.4 .. 18 Hz under 1e-15 .. 1e-6 parameter changes), which is also
  why the simulation's own summary reports the disc-vs-caliper frequency;
- ``peak_rod_force`` N: the largest wire tension after the transient (Fig. 4.1: ~1100 N).

A run without stick-slip, or an integrator failure, is an :class:`~core.errors.EvaluationFailure`
with the analysis' reason - never a number. Without ``model.rig.sim.simulate`` (written on the
``rigsim`` branch) every call fails with :data:`MISSING`.
"""
from __future__ import annotations

import numpy as np

from core.errors import EvaluationFailure

MISSING = ("time-domain features (stick_slip_frequency, stick_slip_ratio, stick_fraction, peak_rod_force) need "
           "model.rig.sim.simulate.simulate_rig, the rig time simulation, which is not installed on this branch")


TIME_LAWS = ("adams", "switch")


def time_law(model, name: str):
    """The friction law of the driven run: ``"adams"`` the rig file's eq. 5.2, ``"switch"`` Coulomb
    mu_s / mu_d of the same file with the pads' elasto-plastic stick springs; the compiled model's
    effects applied (:func:`model.rig.friction.rig_friction_law`)."""
    from core.errors import InputError
    from model.rig.friction import rig_friction_law

    if name not in TIME_LAWS:
        raise InputError("time-domain friction", f"must be one of {TIME_LAWS}", name, 'use "adams" or "switch"')
    return rig_friction_law(model.spec, name, model.effects)


def time_domain_features(model, duration: float, transient: float, law: str = "adams", pads: str = "separate") -> dict:
    """Features (module docstring) of a ``duration`` s run of the compiled rig ``model`` with the
    friction ``law`` (:func:`time_law`), ``pads`` separate or combined (one equivalent contact)."""
    try:
        from model.rig.sim.analysis import stick_slip
        from model.rig.sim.simulate import simulate_rig
    except ImportError:
        raise EvaluationFailure(MISSING) from None
    traj = simulate_rig(model, duration, time_law(model, law), pads=pads)
    ss = stick_slip(traj, transient=transient)
    if not ss.disc.has_stick_slip:
        raise EvaluationFailure(f"no stick-slip of the disc against the caliper in a {duration:g} s run: {ss.disc.reason}")
    ratio = float(ss.disc.stick_slip_ratio)
    after = traj.t >= traj.t[0] + transient
    return {"stick_slip_frequency": float(ss.disc.frequency_hz), "stick_slip_ratio": ratio,
            "stick_fraction": ratio / (1.0 + ratio), "peak_rod_force": float(np.max(traj.wire_tension[after]))}


def caliper_spectrum_at(model, duration: float, transient: float, channel: str = "a1z", law: str = "adams",
                        pads: str = "separate") -> dict:
    """Caliper z acceleration spectrum (thesis Fig. 6.5) of a ``duration`` s run of the compiled rig
    ``model``, after ``transient`` s: ``{channel: (frequency (n,) Hz, amplitude (n,) m/s^2)}``."""
    try:
        from model.rig.sim.analysis import caliper_spectrum
        from model.rig.sim.simulate import simulate_rig
    except ImportError:
        raise EvaluationFailure(MISSING) from None
    traj = simulate_rig(model, duration, time_law(model, law), pads=pads)
    spectrum = caliper_spectrum(traj, channel, t_start=traj.t[0] + transient)
    return {channel: (spectrum.frequency_hz, spectrum.amplitude)}
