"""Synthetic rig datasets with known truth: modal synthesis driven by a stick-slip sawtooth.

The rod force is a sawtooth (stick: linear rise from ``force_low`` to ``force_high`` over
``stick_fraction`` of a cycle; slip: linear drop over the rest) whose cycle periods scatter by
``period_jitter`` (std/mean, from the seed), as the thesis's measured cycles do (section 6.1).
Each mode r obeys ``q_r'' + 2 zeta_r w_r q_r' + w_r^2 q_r = participation_r * F(t)`` (started at
its static equilibrium, so there is no start-up ring), discretised by the bilinear transform
(frequency warping at 50 Hz and 12.5 kHz: 1e-4 relative, far below any spectral resolution used).
Accelerations at the sensors are ``sum_r q_r'' shape_r``; rod position is ``ramp_speed * t``
and pressure the brake pressure. The result goes through :func:`calib.data.sensors.apply_sensor_chain`.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import signal

from calib.common.baseline import BASELINE
from calib.data.channels import ACCELEROMETERS, ILLUSTRATIVE_POSITIONS_M
from calib.data.dataset import OperatingCondition, RigDataset, save_dataset
from calib.data.sensors import SensorChain, apply_sensor_chain
from core.errors import InputError


@dataclass(frozen=True)
class Mode:
    """frequency_hz Hz; damping_ratio -; shape : (9, 3) rig-frame displacement per unit modal
    coordinate at a1..a9; participation : modal force per rod force, 1/kg."""

    frequency_hz: float
    damping_ratio: float
    shape: np.ndarray
    participation: float = 0.01
    name: str = ""


@dataclass(frozen=True)
class SyntheticTruth:
    """What the generator put in: periods_s (n_cycles,), drop_times_s (mid-level crossing of each
    drop), stick_slip_frequency_hz = 1/mean(periods), the modes, the seed."""

    stick_slip_frequency_hz: float
    periods_s: np.ndarray
    drop_times_s: np.ndarray
    modes: tuple[Mode, ...]
    seed: int


def thesis_like_modes(translational_hz: float = 25.0, rotational_hz: float = 41.0,
                      pivot: tuple[float, float] = (1.62, 0.36), damping_ratio: float = 0.015) -> tuple[Mode, Mode]:
    """Two modes like Table 4.1 on the illustrative layout: A translates the structure along x,
    B rotates it in the x-z plane about ``pivot`` (x, z) m (the knuckle bottom by default)."""
    pos = np.array([ILLUSTRATIVE_POSITIONS_M[s] for s, _ in ACCELEROMETERS])
    a = np.zeros((9, 3))
    a[:, 0] = 1.0
    a[:, 2] = 0.05 * (pos[:, 0] - pos[:, 0].mean()) / np.ptp(pos[:, 0])   # a little non-rigidity
    b = np.zeros((9, 3))
    b[:, 0] = -(pos[:, 2] - pivot[1])
    b[:, 2] = pos[:, 0] - pivot[0]
    b /= np.abs(b).max()
    return (Mode(translational_hz, damping_ratio, a, 0.01, "A translational"),
            Mode(rotational_hz, damping_ratio, b, 0.01, "B rotational"))


def _sawtooth(t, periods, stick_fraction, low, high):
    starts = np.concatenate(([0.0], np.cumsum(periods)))
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, periods.size - 1)
    s = t - starts[k]
    rise = stick_fraction * periods[k]
    fall = periods[k] - rise
    force = np.where(s < rise, low + (high - low) * s / rise, high - (high - low) * (s - rise) / fall)
    drops = starts[:-1] + stick_fraction * periods + 0.5 * (1 - stick_fraction) * periods
    return force, drops


MIN_SAMPLES = 16   # signals.stickslip analyses need a time vector of at least 16 samples


def generate_synthetic(modes: tuple[Mode, ...] | None = None, *, stick_slip_frequency: float = 3.49,
                       stick_fraction: float = 0.9, force_low: float = 300.0, force_high: float = 1100.0,
                       duration: float = BASELINE.duration_s, condition: OperatingCondition = OperatingCondition(8e5, 4e-3),
                       period_jitter: float = 0.02, chain: SensorChain = SensorChain(), seed: int = 0
                       ) -> tuple[RigDataset, SyntheticTruth]:
    """A dataset of ``duration`` s at ``chain.sample_rate`` and its truth (see module docstring).

    Defaults follow the thesis: f_ss = 3.49 Hz (section 6.1, measured), stick:slip about 9:1
    (section 6.1), peak rod force 1100 N (Fig. 4.1, eq. 4.10), 8 bar and 4 mm/s (section 4.1).
    """
    modes = tuple(modes if modes is not None else thesis_like_modes())
    for name, v in (("stick_slip_frequency", stick_slip_frequency), ("duration", duration)):
        if not np.isfinite(v) or v <= 0:
            raise InputError(name, "must be > 0", v, "give a positive value")
    if duration * chain.sample_rate < MIN_SAMPLES:
        raise InputError("duration", f"must give at least {MIN_SAMPLES} samples at {chain.sample_rate:g} Hz "
                         f"(the stick-slip analysis needs them)", duration,
                         f'give at least {MIN_SAMPLES / chain.sample_rate:.3g} s, e.g. "1 s"')
    from calib.common.limits import Rate, check_duration

    # 30 channels of 8 B per sample, and the modal synthesis's work arrays (~3x): 720 B per sample
    check_duration("duration", duration, Rate(chain.sample_rate, 720, 2e-6 * chain.sample_rate), "synthetic data")
    if not 0 < stick_fraction < 1:
        raise InputError("stick_fraction", "must be in (0, 1)", stick_fraction, "use e.g. 0.9")
    if not 0 <= period_jitter < 0.3:
        raise InputError("period_jitter", "must be in [0, 0.3)", period_jitter, "use e.g. 0.02")
    fs = chain.sample_rate
    for m in modes:
        if np.asarray(m.shape).shape != (9, 3):
            raise InputError(f"mode '{m.name}' shape", "must be (9, 3) at a1..a9", np.asarray(m.shape).shape,
                             "give x, y, z displacement per sensor")
        if not 0 < m.frequency_hz < 0.4 * fs:
            raise InputError(f"mode '{m.name}' frequency", "must be in (0, 0.4*fs)", m.frequency_hz,
                             "choose a frequency below the anti-alias corner")
    rng = np.random.default_rng(seed)
    period = 1.0 / stick_slip_frequency
    n_cycles = int(np.ceil(duration / period)) + 2
    periods = period * np.clip(1.0 + period_jitter * rng.standard_normal(n_cycles), 0.5, 1.5)
    t = np.arange(int(round(duration * fs))) / fs
    force, drops = _sawtooth(t, periods, stick_fraction, force_low, force_high)
    acc = np.zeros((t.size, 27))
    for m in modes:
        w, z = 2 * np.pi * m.frequency_hz, m.damping_ratio
        b, a = signal.bilinear([m.participation, 0.0, 0.0], [1.0, 2 * z * w, w * w], fs=fs)
        zi = signal.lfilter_zi(b, a) * force[0]  # steady state for the initial force: no ring
        qdd, _ = signal.lfilter(b, a, force, zi=zi)
        acc += qdd[:, None] * np.asarray(m.shape, dtype=float).reshape(1, 27)
    inside = drops < t[-1]
    drops = drops[inside]
    used = periods[:drops.size]
    ds = apply_sensor_chain(t, acc, force, condition.ramp_speed * t, np.full(t.size, condition.brake_pressure),
                            condition=condition, chain=chain, seed=rng,
                            provenance={"source": f"calib.data.synthetic.generate_synthetic seed={seed}",
                                        "modes": "; ".join(f"{m.name or 'mode'} {m.frequency_hz:g} Hz zeta "
                                                           f"{m.damping_ratio:g}" for m in modes),
                                        "stick_slip": f"{stick_slip_frequency:g} Hz nominal, jitter {period_jitter:g}"})
    truth = SyntheticTruth(stick_slip_frequency_hz=float(1.0 / np.mean(np.diff(drops))) if drops.size > 1 else float("nan"),
                           periods_s=used, drop_times_s=drops, modes=modes, seed=seed)
    return ds, truth


@dataclass(frozen=True)
class SyntheticDataset:
    """A synthetic dataset written to disk: its ``directory``, ``sidecar`` file, the ``dataset`` and
    its ``truth``."""

    directory: str
    sidecar: str
    dataset: RigDataset
    truth: SyntheticTruth

    def to_dict(self) -> dict:
        """The ``calib data generate --synthetic --json`` document (SI values)."""
        ds, truth = self.dataset, self.truth
        return {"dataset": self.directory, "sidecar": self.sidecar, "n_samples": ds.n_samples,
                "sample_rate_hz": ds.sample_rate, "true_stick_slip_frequency_hz": truth.stick_slip_frequency_hz,
                "modes": [{"name": m.name, "frequency_hz": m.frequency_hz, "damping_ratio": m.damping_ratio}
                          for m in truth.modes]}


def write_synthetic_dataset(directory, *, stick_slip_frequency: float = 3.49, duration: float = BASELINE.duration_s,
                            condition: OperatingCondition = OperatingCondition(8e5, 4e-3),
                            seed: int = 0) -> SyntheticDataset:
    """:func:`generate_synthetic` (thesis-like modes) saved to ``directory`` (created if needed)."""
    ds, truth = generate_synthetic(stick_slip_frequency=stick_slip_frequency, duration=duration, condition=condition,
                                   seed=seed)
    sidecar = save_dataset(ds, directory)
    return SyntheticDataset(str(Path(directory)), str(sidecar), ds, truth)
