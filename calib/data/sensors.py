"""Virtual sensors: turn simulated signals into the dataset a rig measurement would give.

The chain, per channel, in the order the hardware applies it:

1. anti-alias low-pass (8th-order Butterworth, causal like an analogue filter) at
   ``anti_alias_fraction * sample_rate`` and resampling onto the dataset's uniform grid;
2. AC coupling of the accelerometers: a causal Butterworth high-pass at ``ac_corner_hz``
   (default 10 Hz: the thesis, section 6.1, says its signals are unsound below 10 Hz);
   the DC channels (p, F, x) are not high-passed;
3. additive white sensor noise, per quantity, from an explicit seed.

Input is plain arrays so any simulator plugs in: times ``t`` (n,) s on a uniform grid,
accelerations (n, 27) m/s^2 at the Table 3.1 sensors in the rig frame (a1x, a1y, a1z, ..., a9z),
rod force (n,) N, rod position (n,) m, pressure (n,) Pa. Accelerations are projected on the
channel directions of the layout, so a skewed sensor sees what it would see.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from calib.data.build import build_dataset, default_channels
from calib.data.channels import ACCELERATION_CHANNELS
from calib.data.dataset import OperatingCondition, RigDataset
from core.errors import InputError
from signals.filters import butter_sos


@dataclass(frozen=True)
class SensorChain:
    """Sensor chain settings. Noise levels are RMS in SI units (m/s^2, N, m, Pa)."""

    sample_rate: float = 12_500.0
    ac_corner_hz: float = 10.0
    ac_order: int = 1
    anti_alias_fraction: float = 0.4
    acceleration_noise: float = 0.02
    force_noise: float = 1.0
    position_noise: float = 1e-6
    pressure_noise: float = 100.0


def _uniform_rate(t) -> float:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 16:
        raise InputError("t", "must be a 1-D time vector with >= 16 samples", t.shape, "pass the simulation times")
    dt = np.diff(t)
    if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * np.mean(dt):
        raise InputError("t", "must be uniformly spaced", "non-uniform steps",
                         "sample the simulation output on a uniform grid (t_eval)")
    return 1.0 / float(np.mean(dt))


def apply_sensor_chain(t, accelerations, rod_force, rod_position, pressure, *, condition: OperatingCondition,
                       chain: SensorChain = SensorChain(), seed: int | np.random.Generator = 0,
                       channels=None, provenance: dict | None = None) -> RigDataset:
    """Simulated signals -> :class:`~calib.data.dataset.RigDataset` (see module docstring).

    Parameters
    ----------
    t : (n,) s, uniform, at a rate >= ``chain.sample_rate``
    accelerations : (n, 27) m/s^2, rig-frame components at the 9 accelerometers
    rod_force : (n,) N; rod_position : (n,) m; pressure : (n,) Pa
    condition : the operating condition of the run
    seed : seed or Generator of the sensor noise
    channels : layout (default :func:`calib.data.build.default_channels`)
    """
    fs_in = _uniform_rate(t)
    fs = chain.sample_rate
    if fs_in < fs * (1 - 1e-9):
        raise InputError("t", f"sample rate must be >= the dataset rate {fs:g} Hz", f"{fs_in:g} Hz",
                         "simulate with a finer output grid")
    acc = np.asarray(accelerations, dtype=float)
    n = np.asarray(t).size
    if acc.shape != (n, 27):
        raise InputError("accelerations", "must be (n_samples, 27) m/s^2 (a1x..a9z)", acc.shape,
                         "pass the rig-frame components at the 9 accelerometers")
    scalars = []
    for name, arr in (("pressure", pressure), ("rod_force", rod_force), ("rod_position", rod_position)):
        arr = np.asarray(arr, dtype=float)
        if arr.shape != (n,):
            raise InputError(name, "must be (n_samples,)", arr.shape, "pass one value per time")
        scalars.append(arr)
    channels = channels or default_channels()
    # project rig-frame vectors on each accelerometer channel's sensing direction
    raw = np.empty((n, 30))
    by_name = {c.name: c for c in channels}
    for j, name in enumerate(ACCELERATION_CHANNELS):
        s = 3 * (j // 3)
        raw[:, j] = acc[:, s:s + 3] @ by_name[name].direction
    raw[:, 27:] = np.column_stack(scalars)
    # 1. anti-alias and resample
    cutoff = chain.anti_alias_fraction * fs
    if cutoff < 0.5 * fs_in:
        sos = butter_sos(8, cutoff, "lowpass", fs_in)
        zi = signal.sosfilt_zi(sos)[:, :, None] * raw[0][None, None, :]  # start settled
        raw, _ = signal.sosfilt(sos, raw, axis=0, zi=zi)
    t = np.asarray(t, dtype=float)
    n_out = int(np.floor((t[-1] - t[0]) * fs + 1e-9)) + 1
    t_out = t[0] + np.arange(n_out) / fs
    if abs(fs_in - fs) > 1e-9 * fs:
        raw = np.column_stack([np.interp(t_out, t, raw[:, j]) for j in range(raw.shape[1])])
    # 2. AC coupling of the accelerometers (causal, as the charge amplifier)
    sos_hp = butter_sos(chain.ac_order, chain.ac_corner_hz, "highpass", fs)
    raw[:, :27] = signal.sosfilt(sos_hp, raw[:, :27], axis=0)
    # 3. noise
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    if tuple(c.name for c in channels[27:]) != ("p", "F", "x"):
        raise InputError("channels", "must end with p, F, x (Table 3.1 order)",
                         [c.name for c in channels[27:]], "use default_channels()")
    levels = np.r_[np.full(27, chain.acceleration_noise), chain.pressure_noise, chain.force_noise,
                   chain.position_noise]
    out = raw + rng.normal(size=raw.shape) * levels[None, :]
    prov = {"chain": (f"anti-alias 8th-order Butterworth at {cutoff:g} Hz; AC high-pass order "
                      f"{chain.ac_order} at {chain.ac_corner_hz:g} Hz; noise rms acc {chain.acceleration_noise:g} "
                      f"m/s^2, F {chain.force_noise:g} N, x {chain.position_noise:g} m, p {chain.pressure_noise:g} Pa")}
    prov.update(provenance or {})
    return build_dataset(out, sample_rate=fs, condition=condition, channels=channels, provenance=prov,
                         start_time=float(t_out[0]))
