"""Build a :class:`~calib.data.dataset.RigDataset` from plain SI arrays (simulations, importers)."""
from __future__ import annotations

import numpy as np

from calib.data.channels import (ACCELERATION_CHANNELS, ACCELEROMETERS, CHANNEL_NAMES, DC_CHANNELS,
                                 ILLUSTRATIVE_DC_POSITION_M, ILLUSTRATIVE_POSITIONS_M, ROD_DIRECTION,
                                 SI_UNITS, axis_vector, sensor_of)
from calib.data.dataset import ChannelInfo, OperatingCondition, RigDataset
from core.errors import InputError

_PLACEMENT = dict(ACCELEROMETERS)


def default_channels(positions: dict | None = None, directions: dict | None = None) -> tuple[ChannelInfo, ...]:
    """The 30 channels of Table 3.1 with positions (m) and directions in the rig frame.

    positions : sensor name ("a1".."a9") -> (3,) m; default the illustrative layout of
        :mod:`calib.data.channels` (not measured)
    directions : channel name ("a1x", ...) -> (3,) sensing axis; default the rig axes
    """
    positions = {**ILLUSTRATIVE_POSITIONS_M, **(positions or {})}
    directions = directions or {}
    out = []
    for name in CHANNEL_NAMES:
        if name in ACCELERATION_CHANNELS:
            sensor = sensor_of(name)
            quantity, coupling, placement = "acceleration", "AC", _PLACEMENT[sensor]
            pos = positions[sensor]
            default_dir = axis_vector(name)
        else:
            sensor, (quantity, placement), coupling = name, DC_CHANNELS[name], "DC"
            pos = positions.get(name, ILLUSTRATIVE_DC_POSITION_M)
            default_dir = np.asarray(ROD_DIRECTION)
        d = np.asarray(directions.get(name, default_dir), dtype=float)
        norm = np.linalg.norm(d)
        if d.shape != (3,) or not np.isfinite(norm) or norm == 0:
            raise InputError(f"channel '{name}' direction", "must be a non-zero 3-vector", d.tolist(),
                             "give the sensing axis in the rig frame, e.g. [1, 0, 0]")
        out.append(ChannelInfo(name=name, quantity=quantity, unit=SI_UNITS[quantity], coupling=coupling,
                               sensor=sensor, placement=placement, position=np.asarray(pos, dtype=float),
                               direction=d / norm))
    return tuple(out)


def build_dataset(signals, *, sample_rate: float, condition: OperatingCondition,
                  channels: tuple[ChannelInfo, ...] | None = None, provenance: dict | None = None,
                  start_time: float = 0.0) -> RigDataset:
    """signals : (n_samples, 30) SI values in the order of :data:`CHANNEL_NAMES` (or ``channels``)."""
    channels = channels or default_channels()
    signals = np.asarray(signals, dtype=float)
    if signals.ndim != 2 or signals.shape[1] != len(channels):
        raise InputError("signals", f"must be an (n_samples, {len(channels)}) array", signals.shape,
                         "pass one column per channel of Table 3.1")
    if not np.all(np.isfinite(signals)):
        raise InputError("signals", "must be finite", "NaN or inf present", "clean the signals first")
    if not (np.isfinite(sample_rate) and sample_rate > 0):
        raise InputError("sample_rate", "must be > 0 Hz", sample_rate, "give e.g. 12500")
    return RigDataset(signals=signals, channels=tuple(channels), sample_rate=float(sample_rate),
                      condition=condition, provenance=dict(provenance or {}), start_time=float(start_time))
