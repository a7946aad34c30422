"""Simulated rig datasets: the rig simulation through the same virtual sensor chain as a measurement.

``simulate_dataset(model, ...)`` runs :func:`model.rig.sim.simulate.simulate_rig` and passes the
Table 3.1 signals (rig-frame accelerations at a1..a9, rod force, rod position, pressure) through
:func:`calib.data.sensors.apply_sensor_chain` (anti-alias, AC coupling, noise), so measured and
simulated data share one pipeline from here on. Channel positions are the rig file's sensor points.

``operating_overrides(spec, pressure, speed)`` turns an operating condition into parameter overrides:
brake pressure -> chamber force ``p * pi * r_p^2`` with the rig file's piston radius
(:meth:`model.rig.spec.types.Chamber.force_at`) and the transducer reading ``chamber.pressure = p``,
speed -> drive speed.
"""
from __future__ import annotations

import numpy as np

from calib.data.build import default_channels
from calib.data.dataset import OperatingCondition, RigDataset
from calib.data.sensors import SensorChain, apply_sensor_chain
from core.errors import InputError
from model.rig.sim.simulate import simulate_rig


def operating_overrides(spec, pressure: float, speed: float) -> dict:
    """{path: SI value} for a brake pressure (Pa) and a cylinder speed (m/s) on rig ``spec``
    (the chamber force from the rig's own chamber, module docstring)."""
    if not (np.isfinite(pressure) and pressure > 0):
        raise InputError("--pressure", "must be > 0 Pa", pressure, "give e.g. 8 bar")
    if not (np.isfinite(speed) and speed > 0):
        raise InputError("--speed", "must be > 0 m/s", speed, "give e.g. 4 mm/s")
    return {"chamber.force": spec.chamber.force_at(pressure), "chamber.pressure": float(pressure),
            "drive.speed": float(speed)}


def sensor_positions(spec) -> dict:
    """Sensor name -> (3,) m rig-frame position of the accelerometer points of the rig file."""
    out = {}
    for name, s in spec.sensors.items():
        at = s.at if s.at is not None else spec.endpoint_position(s.body)
        out[name] = tuple(float(v) for v in at)
    return out


def trajectory_dataset(traj, spec, *, chain: SensorChain = SensorChain(), seed: int = 0,
                       provenance: dict | None = None, directions: dict | None = None) -> RigDataset:
    """A :class:`RigDataset` from a simulated run ``traj`` (its sample rate must be >= the chain's);
    ``directions`` {channel: (3,)} sensing axes of a measurement to mimic (default the rig axes)."""
    acc = np.column_stack([traj.column(c) for c in traj.channels[:27]])
    condition = OperatingCondition(traj.pressure, traj.rig.speed)
    prov = {"source": f"model.rig.sim.simulate.simulate_rig, law {traj.law}, solver {traj.solver}, "
                      f"cut-off {traj.rig.cutoff_hz} Hz, {traj.rig.m} reduced coordinates, seed {seed}",
            "rig": str(spec.path), "bushings": str(spec.bushing_set)}
    if traj.rig.cutoff_hz is not None:   # the model setting it was made with (calib.common.baseline.SETTING_KEYS)
        prov["cutoff"] = f"{float(traj.rig.cutoff_hz)!r} Hz"
    prov.update(provenance or {})
    return apply_sensor_chain(traj.t, acc, traj.column("F"), traj.column("x"), traj.column("p"), condition=condition,
                              chain=chain, seed=seed, channels=default_channels(sensor_positions(spec), directions),
                              provenance=prov)


def simulate_dataset(model, duration: float, law=None, *, chain: SensorChain = SensorChain(), seed: int = 0,
                     **simulate_options):
    """Simulate ``model`` and return ``(dataset, trajectory)`` (see module docstring)."""
    simulate_options.setdefault("sample_rate", chain.sample_rate)
    traj = simulate_rig(model, duration, law, **simulate_options)
    return trajectory_dataset(traj, model.spec, chain=chain, seed=seed), traj
