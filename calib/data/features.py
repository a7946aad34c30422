"""Features of a rig dataset, measured or simulated alike: the one extraction path of the gap diagnosis.

:func:`extract_features` turns one :class:`~calib.data.dataset.RigDataset` (one operating
condition) into the quantities a rig measurement gives, each with its uncertainty:

* from the rod force ``F`` (:func:`signals.sawtooth.sawtooth_cycles`, ringing not counted as
  cycles): ``stick_slip_frequency`` Hz (cycles per second of the counted cycles),
  ``stick_slip_ratio`` - (stick time over the force's fall time), ``peak_rod_force`` N (mean raw
  peak at slip onset, eq. 4.10's force) and ``trough_rod_force`` N (mean filtered trough after a drop);
* per accelerometer (a1..a9, the magnitude of its three axes), the band levels
  ``band_level_<lo>_<hi>hz`` in dB re 1 m/s^2 of the zero-phase band-passed acceleration;
* the stick modes from the free vibration during every stick phase (the rig with its wire, pads
  held: the modes of Table 6.1 and the rig's ODS modes): ERA on each stick window of the 24 ODS
  channels (:mod:`signals.era`), poles clustered across windows: ``stick_mode_frequency`` Hz and
  ``stick_mode_damping`` - per mode found in at least half the windows, with its shape (for the MAC);
* from the F -> acceleration FRF (H1, Welch; :mod:`signals.frf`): ``resonance_frequency`` Hz and
  ``resonance_damping`` - of each resonance in 10..200 Hz, with its shape at the 24 ODS channels
  (a1..a8 x, y, z) for the MAC against another dataset. The rod force is the wire tension, so
  these are the modes of the stuck rig *without* the wire (the wire is the input), not the stick
  modes of Table 6.1.

Uncertainties. The cycle features, stick modes and band levels come from the same moving-block
bootstrap over the counted cycles (:func:`signals.bootstrap.block_bootstrap_counts`; band levels over fixed 0.25 s blocks
when the force shows no cycles), so their covariance is known (``covariance``). The resonances
carry the jackknife over Welch segments and the bin-interpolation floor
(:func:`signals.frf.resonance_uncertainty`).

Windows. A run from rest settles over its first seconds: cycle features and band levels use
``t >= t0 + transient`` (default :func:`default_transient`: a third of the record, at most 2 s);
the FRF uses the whole record (the stuck rig's response to the wire force does not need a
settled cycle) with segments of 1/2.5 of it at 50 % overlap (4 segments; 2.4 s, 0.42 Hz on 6 s).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from calib.data.channels import ACCELEROMETERS, AXES, ODS_SENSORS
from calib.data.dataset import OperatingCondition, RigDataset
from core.errors import InputError
from core.threads import one_blas_thread
from signals.bootstrap import block_bootstrap_counts
from signals.filters import butter_sos, decimate
from signals.frf import FRF, Resonance, h1_frf, peaks_between, resonance_uncertainties, resonances
from signals.sawtooth import DEFAULT_LOWPASS_HZ, SawtoothCycles, sawtooth_cycles

CYCLE_FEATURES = {"stick_slip_frequency": "Hz", "stick_slip_ratio": "dimensionless", "peak_rod_force": "N",
                  "trough_rod_force": "N"}
RESONANCE_FEATURES = {"resonance_frequency": "Hz", "resonance_damping": "dimensionless"}
STICK_MODE_FEATURES = {"stick_mode_frequency": "Hz", "stick_mode_damping": "dimensionless"}
LEVEL_UNIT = "dB re 1 m/s^2"
SENSORS = tuple(s for s, _ in ACCELEROMETERS)
FRF_CHANNELS = tuple(f"{s}{a}" for s in ODS_SENSORS for a in AXES)


@dataclass(frozen=True)
class FeatureSettings:
    """How features are extracted (the same for measured and simulated data).

    transient_s : None = :func:`default_transient`; lowpass_hz : sawtooth detection cut-off;
    bands : ((lo, hi), ...) Hz of the band levels; frf_band : (lo, hi) Hz of the resonance search;
    frf_segments : record length / segment length; max_resonances; n_boot; seed (bootstrap);
    modal_band : (lo, hi) Hz of the stick modes; modal_rate : Hz the ERA works at (decimated);
    era_order, era_rows : realisation order and Hankel block rows; era_method : "gram" or "svd"
    (:func:`signals.era.free_decay_poles`; the same poles to 2e-8 relative); stick_margin_s : trimmed from both
    ends of a stick phase."""

    transient_s: float | None = None
    lowpass_hz: float = DEFAULT_LOWPASS_HZ
    bands: tuple = ((10.0, 80.0), (80.0, 400.0))
    frf_band: tuple = (10.0, 200.0)
    frf_segments: float = 2.5
    max_resonances: int = 6
    n_boot: int = 400
    seed: int = 0
    modal_band: tuple = (15.0, 220.0)
    modal_rate: float = 1250.0
    era_order: int = 30
    era_rows: int = 15
    era_method: str = "gram"
    stick_margin_s: float = 0.01


@dataclass(frozen=True)
class Feature:
    """One scalar feature: ``name`` (a key of :data:`CYCLE_FEATURES`, ``band_level_*`` or
    :data:`RESONANCE_FEATURES`), ``sensor`` ("F", "a1".., or "FRF"), value and one-sigma ``sigma``
    in ``unit``; ``key`` is unique within a dataset (``name@sensor``, resonances ``name@FRF#i``)."""

    name: str
    sensor: str
    value: float
    sigma: float
    unit: str
    key: str


@dataclass(frozen=True, eq=False)
class DatasetFeatures:
    """What :func:`extract_features` found in one dataset.

    condition; duration_s; features (cycle features, stick modes, band levels, then resonance
    frequency and damping per resonance); covariance (k, k) of the first ``n_bootstrap`` features
    (bootstrap); resonances : the :class:`~signals.frf.Resonance` records (shape over
    :data:`FRF_CHANNELS`); stick_modes : the :class:`~signals.era.ModeCluster` records (same channels);
    cycles : the sawtooth cycles; frf : the FRF (None when dropped to keep a simulated run small);
    frf_peaks : every local maximum of its modal indicator in the band standing 3 dB out (for
    matching a known resonance, :func:`signals.frf.peaks_between`); notes : what could not be
    extracted and why;
    spectrum : {"frequency_hz", "a1z"} Hann amplitude spectrum of the caliper z after the transient;
    mode_partners : the stick-mode clusters in at least a quarter of the windows (what a matching
    against another dataset's stick modes may use)."""

    condition: OperatingCondition
    duration_s: float
    features: tuple[Feature, ...]
    covariance: np.ndarray
    n_bootstrap: int
    resonances: tuple[Resonance, ...]
    cycles: SawtoothCycles
    stick_modes: tuple
    frf: FRF | None
    frf_peaks: tuple = ()
    notes: tuple[str, ...] = ()
    spectrum: dict = field(default_factory=dict)
    mode_partners: tuple = ()

    def by_key(self) -> dict[str, Feature]:
        return {f.key: f for f in self.features}


def default_transient(duration: float) -> float:
    """s: a third of the record, at most 2 s (the thesis rig model settles in ~1-2.5 s from rest)."""
    return float(min(2.0, duration / 3.0))


def _band_energy(dataset: RigDataset, bands, start: int, bounds: np.ndarray) -> np.ndarray:
    """(n_blocks, n_sensors * n_bands) summed squared band-passed acceleration magnitude per block
    [bounds[i], bounds[i+1]) (sample indices)."""
    fs = dataset.sample_rate
    acc = dataset.signals[:, [dataset.index(f"{s}{a}") for s in SENSORS for a in AXES]]
    top = max(hi for _, hi in bands)
    q = max(int(fs // (5.0 * top)), 1)    # decimate to >= 5x the highest band edge (polyphase FIR)
    if q > 1:
        acc = decimate(acc, q)
        fs = fs / q
        bounds = bounds // q
    cols = []
    for lo, hi in bands:
        if not 0 < lo < hi < 0.5 * fs:
            raise InputError("band", f"must satisfy 0 < lo < hi < {0.5 * fs:g} Hz", (lo, hi), "choose a band below Nyquist")
        y = signal.sosfiltfilt(butter_sos(4, (lo, hi), "bandpass", fs), acc, axis=0)
        mag2 = (y ** 2).reshape(y.shape[0], len(SENSORS), 3).sum(axis=2)
        c = np.cumsum(np.vstack([np.zeros((1, len(SENSORS))), mag2]), axis=0)
        cols.append(c[bounds[1:]] - c[bounds[:-1]])
    return np.hstack(cols) * q   # per original sample


def _frf(dataset: RigDataset, settings: FeatureSettings) -> FRF:
    n = dataset.n_samples
    nper = int(n / settings.frf_segments)
    return h1_frf(dataset.column("F"), dataset.signals[:, [dataset.index(c) for c in FRF_CHANNELS]],
                  dataset.sample_rate, nper, f_max=1.5 * settings.frf_band[1])


@one_blas_thread
def extract_features(dataset: RigDataset, settings: FeatureSettings = FeatureSettings()) -> DatasetFeatures:
    """Features of ``dataset`` with uncertainties (module docstring); one BLAS thread
    (:func:`core.threads.one_blas_thread`), in whichever process it runs."""
    missing = [c for c in ("F",) + tuple(f"{s}{a}" for s in SENSORS for a in AXES) if c not in dataset.channel_names]
    if missing:
        raise InputError("dataset", "must have the rod force F and the accelerometers a1..a9 (Table 3.1)", missing,
                         "give a complete rig dataset (not a --partial import)")
    t = dataset.time
    transient = default_transient(dataset.duration) if settings.transient_s is None else settings.transient_s
    notes = []
    cycles = sawtooth_cycles(t, dataset.column("F"), lowpass_hz=settings.lowpass_hz, transient=transient)
    fs = dataset.sample_rate
    i0 = int(np.searchsorted(t, t[0] + transient))
    if cycles.has_cycles:
        edges = np.searchsorted(t, cycles.drop_times_s)
    else:
        notes.append(f"rod force: {cycles.reason}")
        step = int(0.25 * fs)
        edges = np.arange(i0, dataset.n_samples + 1, step)
    energy = _band_energy(dataset, settings.bands, i0, edges)
    counts = np.diff(edges).astype(float)
    has = cycles.has_cycles
    n_blocks = energy.shape[0]
    clusters = _stick_modes(dataset, cycles, settings) if has else []
    # features from the modes in at least half the stick windows; the partners a matching may use
    # from a quarter (a mode near the threshold in one run must not go "missing" in another)
    modes = [m for m in clusters if m.fraction >= 0.5]
    mode_f = np.array([m.frequencies for m in modes]).T if modes else np.zeros((n_blocks, 0))
    mode_z = np.array([m.dampings for m in modes]).T if modes else np.zeros((n_blocks, 0))

    if has:     # per cycle: the sums the statistics are ratios of (block_bootstrap_counts)
        per_cycle = np.column_stack([cycles.period_s, cycles.fall_s, cycles.peak_n, cycles.trough_n])
        mode_ok = np.isfinite(np.hstack([mode_f, mode_z]))
        mode_v = np.where(mode_ok, np.hstack([mode_f, mode_z]), 0.0)

    def statistic(W):
        """(r, k) features of the resamples with cycle counts W (r, n_blocks)."""
        out = []
        if has:
            period, fall, peak, trough = (W @ per_cycle).T
            n = W.sum(axis=1)
            out += [n / period, (period - fall) / fall, peak / n, trough / n]
            hits = W @ mode_ok
            with np.errstate(invalid="ignore", divide="ignore"):
                out += list((np.where(hits > 0, (W @ mode_v) / np.maximum(hits, 1), np.nan)).T)
        e = (W @ energy) / (W @ counts)[:, None]
        out += list((10.0 * np.log10(np.maximum(e, 1e-300))).T)
        return np.column_stack(out) if out else np.zeros((W.shape[0], 0))

    boot = block_bootstrap_counts(n_blocks, statistic, n_boot=settings.n_boot, seed=settings.seed)
    features = []
    k = 0
    if has:
        for name, unit in CYCLE_FEATURES.items():
            features.append(Feature(name, "F", float(boot.estimate[k]), float(boot.sigma[k]), unit, f"{name}@F"))
            k += 1
        for name in STICK_MODE_FEATURES:
            for i in range(len(modes)):
                features.append(Feature(name, "ERA", float(boot.estimate[k]), float(boot.sigma[k]),
                                        STICK_MODE_FEATURES[name], f"{name}@ERA#{i}"))
                k += 1
        if not modes:
            notes.append("stick phases: no mode found in half of the windows")
    for lo, hi in settings.bands:
        name = f"band_level_{lo:g}_{hi:g}hz"
        for s in SENSORS:
            features.append(Feature(name, s, float(boot.estimate[k]), float(boot.sigma[k]), LEVEL_UNIT, f"{name}@{s}"))
            k += 1
    n_boot_features = k
    frf = _frf(dataset, settings)
    lo, hi = settings.frf_band
    found = tuple(resonances(frf, f_min=lo, f_max=hi, max_peaks=settings.max_resonances))
    if not found:
        notes.append(f"FRF F -> acceleration: no resonance in {lo:g}..{hi:g} Hz")
    for i, (r, (sf, sz)) in enumerate(zip(found, resonance_uncertainties(frf, list(found), lo, hi))):
        features.append(Feature("resonance_frequency", "FRF", r.frequency_hz, sf, "Hz", f"resonance_frequency@FRF#{i}"))
        features.append(Feature("resonance_damping", "FRF", r.damping_ratio, sz, "dimensionless",
                                f"resonance_damping@FRF#{i}"))
    spec = _caliper_spectrum(dataset, i0)
    peaks = tuple(peaks_between(frf, lo, hi, lo, hi))
    return DatasetFeatures(dataset.condition, float(dataset.duration), tuple(features), boot.covariance,
                           n_boot_features, found, cycles, tuple(modes), frf, peaks, tuple(notes), spec,
                           tuple(clusters))


def _stick_modes(dataset: RigDataset, cycles: SawtoothCycles, settings: FeatureSettings) -> list:
    """Mode clusters of the free vibration in the stick phases (module docstring); one window per cycle."""
    from signals.era import cluster_modes, free_decay_poles

    fs = dataset.sample_rate
    q = max(int(round(fs / settings.modal_rate)), 1)
    acc = dataset.signals[:, [dataset.index(c) for c in FRF_CHANNELS]]
    acc = decimate(acc, q)
    fsd = fs / q
    lo, hi = settings.modal_band
    acc = signal.sosfiltfilt(butter_sos(4, (lo * 0.8, min(hi * 1.2, 0.45 * fsd)), "bandpass", fsd), acc, axis=0)
    t0 = dataset.start_time
    windows = []
    need = settings.era_rows + settings.era_order + 10
    for a, b in zip(cycles.trough_time_s, cycles.peak_time_s):
        i0 = int(np.ceil((a + settings.stick_margin_s - t0) * fsd))
        i1 = int(np.floor((b - settings.stick_margin_s - t0) * fsd))
        if i1 - i0 < need:
            windows.append((np.zeros(0, complex), np.zeros((acc.shape[1], 0), complex)))
            continue
        windows.append(free_decay_poles(acc[i0:i1], 1.0 / fsd, settings.era_order, settings.era_rows,
                                        settings.era_method))
    return cluster_modes(windows, f_min=lo, f_max=hi, min_fraction=0.25)


def _caliper_spectrum(dataset: RigDataset, i0: int, channel: str = "a1z") -> dict:
    from signals.spectra import amplitude_spectrum

    s = amplitude_spectrum(dataset.column(channel)[i0:], dataset.sample_rate)
    keep = s.frequency_hz <= 400.0
    return {"frequency_hz": s.frequency_hz[keep], channel: np.abs(s.amplitude[keep, 0])}
