"""Measured against simulated features: matching, uncertainty, and one residual row per feature x
condition x sensor.

Matching. Cycle features and band levels share their key (``name@sensor``). A measured resonance
``#i`` is matched to a local maximum of the simulated FRF's modal indicator within a factor
:data:`MATCH_RATIO` in frequency (``frf_peaks``, :func:`signals.frf.peaks_between`), the one with the best
``MAC - 2 |ln(f_sim / f_meas)|`` (shape first; 10 % apart costs 0.19 of MAC) and MAC >= :data:`MIN_MAC`,
each simulated peak used once (measured resonances in order of prominence). The pair gives
``resonance_frequency``, ``resonance_damping`` and ``ods_mac`` (the MAC of the two FRF shapes at the
24 ODS channels; the measured value is 1).

Uncertainty of a residual ``measured - simulated`` (:func:`noise_sigma` and :func:`floor`)::

    sigma^2 = max(sigma_meas^2, sigma_ens^2) + sigma_ens^2 / n_sim + floor^2

``sigma_meas`` is the dataset's own (cycle bootstrap, FRF jackknife); ``sigma_ens`` the model's
run-to-run spread at that condition (replicates, :mod:`calib.gap.jobs`), pooled per feature name
over sensors, resonances and conditions (:func:`pooled_spread`; the stick-slip regime's families,
:data:`REGIME_FAMILIES`, at least their own condition's spread); the measurement is one run of a
system assumed to vary as much (so at least ``sigma_ens``); ``n_sim`` runs are averaged on the
simulated side; ``floor`` a model-form floor (:data:`FLOORS`), the same error of the model at every
condition: a key's floors are correlated across conditions (:mod:`calib.gap.fit`), so five conditions
that repeat one mismatch do not count as five independent witnesses.

Two floors, two questions. *Is there a gap, and which candidate explains it best?* is asked against
the detection floor, :data:`DETECTION_FRACTION` of the model-form floor (0.05 % on a frequency):
about what two runs of the same model at numerical settings that should not matter differ by (the
modal cut-off 400 -> 800 Hz moves the lightly damped stick modes by < 0.015 % and the 3 %-damped
66 Hz one by 0.17 %, ``tests/calib/gap/test_compare.py``), so a gap the data resolve is not hidden. *Does the winner explain it?* is asked against the full model-form floor: a
candidate is a simpler representation of the physics than the truth (a point mass for a bearing
with its ring inertia and seat), and what it leaves below engineering precision is explained.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from calib.data.features import CYCLE_FEATURES, DatasetFeatures, FeatureSettings
from model.rig.modes import mac

MATCH_RATIO = 1.3
MIN_MAC = 0.5
MISSING_Z = 5.0    # |z| of a feature one side has and the other lacks (beyond any Bonferroni threshold used)
DETECTION_FRACTION = 0.1
# Model-form floors (kind, value, why): a model is held to this much even where the data are exact
FLOORS = {
    "stick_slip_frequency": ("rel", 0.035, "3.5 %: the thesis calls its model's 3.61 Hz against the rig's 3.49 Hz "
                             "(3.4 %) accurate (sec. 6.1), the project's target file makes that one sigma"),
    "stick_slip_ratio": ("rel", 0.1, "10 %: what counts as slip differs between readings of one run (rod force 6:1, "
                         "pads 25:1, docs/rig_simulation.md); the rod force's fall is read through a 15 Hz filter"),
    "peak_rod_force": ("rel", 0.02, "2 %: eq. 4.10's mu_s from the peak force is quoted to two digits (0.34 printed, "
                       "0.328 recomputed)"),
    "trough_rod_force": ("rel", 0.02, "2 %: as peak_rod_force"),
    "band_level": ("abs", 1.0, "1 dB: accelerometer calibration and mounting (+-5 %) and a stick-slip regime's "
                   "cycle-to-cycle level, between two realisations of one rig"),
    "resonance_frequency": ("rel", 0.005, "0.5 %: frequency correlation of a model, half the 1 % FE-test practice "
                            "calls excellent"),
    "resonance_damping": ("rel", 0.2, "20 %: half-power damping of lightly damped modes"),
    "ods_mac": ("abs", 0.02, "0.02: MAC of 24-channel shapes between two estimates of one mode"),
    "stick_mode_frequency": ("rel", 0.005, "0.5 %: as resonance_frequency"),
    "stick_mode_damping": ("rel", 0.2, "20 %: as resonance_damping"),
    "stick_mode_mac": ("abs", 0.02, "0.02: as ods_mac"),
}
RELATIVE_NAMES = ("stick_slip_frequency", "stick_slip_ratio", "peak_rod_force", "trough_rod_force",
                  "resonance_frequency", "resonance_damping", "stick_mode_frequency", "stick_mode_damping")
# Reported, not decisive: the F -> acceleration FRF of a stick-slip run is the ratio of two responses
# to the friction forces (F is the wire's tension, not an input), its 130-200 Hz peaks are a forest in
# which a match can land on a neighbour: on a null rig a resonance row reached |z| = 4.75 (heavy
# tails). The stick modes (ERA) carry the modal information decisively; these rows are shown in the
# gap map and the "where" table with their significance but do not enter the gap test, fits or evidence.
#
# The stick modes' MAC is supporting too: its measured value is 1 by construction (the shape against
# itself) and it can only fall, so a Gaussian row of it (sigma 0 on the measured side) was a
# one-sided statistic fitted as two-sided; the shapes decide which modes are compared (the matching,
# and the modal search's assignment, :mod:`calib.gap.search`), the frequencies and dampings are the rows.
SUPPORTING = ("resonance_frequency", "resonance_damping", "ods_mac", "stick_mode_mac")
# features that exist only where the rod force shows stick-slip cycles (ERA works on the stick windows)
NEEDS_CYCLES = tuple(CYCLE_FEATURES) + ("stick_mode_frequency", "stick_mode_damping", "stick_mode_mac")
PRESENCE = "stick_slip_present"
SHAPE_ROWS = {"resonance_frequency": ("resonance_damping", "ods_mac"),
              "stick_mode_frequency": ("stick_mode_damping", "stick_mode_mac")}


def family(name: str) -> str:
    """Feature family of a feature name (band levels of every band are one family)."""
    return "band_level" if name.startswith("band_level") else name


def condition_label(condition) -> str:
    return f"{condition.brake_pressure / 1e5:g} bar, {condition.ramp_speed * 1e3:g} mm/s"


@dataclass(frozen=True)
class Measured:
    """The measured side of one feature: name, sensor, value, sigma, unit."""

    name: str
    sensor: str
    value: float
    sigma: float
    unit: str


def measured_values(features: DatasetFeatures) -> dict[str, Measured]:
    """{key: Measured} of a dataset, ``ods_mac@FRF#i`` / ``stick_mode_mac@ERA#i`` (value 1) added per mode."""
    out = {f.key: Measured(f.name, f.sensor, f.value, f.sigma, f.unit) for f in features.features}
    for i in range(len(features.resonances)):
        out[f"ods_mac@FRF#{i}"] = Measured("ods_mac", "FRF", 1.0, 0.0, "dimensionless")
    for i in range(len(features.stick_modes)):
        out[f"stick_mode_mac@ERA#{i}"] = Measured("stick_mode_mac", "ERA", 1.0, 0.0, "dimensionless")
    return out


def _assign(measured: list, candidates: list) -> dict:
    """{i: (candidate, mac)}: each measured (frequency, shape, prominence) to the candidate
    (frequency, shape, payload) with the best MAC - 2 |ln(f ratio)| (module docstring), each once."""
    order = sorted(range(len(measured)), key=lambda i: -measured[i][2])
    used, out = set(), {}
    for i in order:
        f0, shape0, _ = measured[i]
        best = None
        for j, (f, shape, payload) in enumerate(candidates):
            if j in used or not f0 / MATCH_RATIO <= f <= f0 * MATCH_RATIO:
                continue
            m = mac(shape0, shape)
            score = m - 2.0 * abs(math.log(f / f0))
            if m >= MIN_MAC and (best is None or score > best[0]):
                best = (score, j, payload, m)
        if best is not None:
            used.add(best[1])
            out[i] = (best[2], best[3])
    return out


def match_resonances(measured: DatasetFeatures, simulated: DatasetFeatures, settings: FeatureSettings) -> dict:
    """{i: (Resonance, mac)} of the simulated FRF peak matched to measured resonance ``i``."""
    cands = [(p.frequency_hz, p.shape, p) for p in simulated.frf_peaks]
    return _assign([(r.frequency_hz, r.shape, r.prominence_db) for r in measured.resonances], cands)


def match_stick_modes(measured: DatasetFeatures, simulated: DatasetFeatures) -> dict:
    """{i: (ModeCluster, mac)} of the simulated stick mode matched to measured stick mode ``i`` (the
    measured modes in order of the fraction of windows that show them; the simulated partners are
    its modes in at least a quarter of the windows, the measured ones in half)."""
    return _assign([(m.frequency_hz, m.shape, m.fraction) for m in measured.stick_modes],
                   [(m.frequency_hz, m.shape, m) for m in (simulated.mode_partners or simulated.stick_modes)])


def simulated_values(measured: DatasetFeatures, simulated: DatasetFeatures, settings: FeatureSettings) -> dict:
    """{key: value} of a simulated dataset on the measured dataset's keys (those it has)."""
    out = {f.key: f.value for f in simulated.features if "@FRF#" not in f.key and "@ERA#" not in f.key}
    for i, (p, m) in match_resonances(measured, simulated, settings).items():
        out[f"resonance_frequency@FRF#{i}"] = p.frequency_hz
        out[f"resonance_damping@FRF#{i}"] = p.damping_ratio
        out[f"ods_mac@FRF#{i}"] = m
    for i, (c, m) in match_stick_modes(measured, simulated).items():
        out[f"stick_mode_frequency@ERA#{i}"] = c.frequency_hz
        out[f"stick_mode_damping@ERA#{i}"] = c.damping_ratio
        out[f"stick_mode_mac@ERA#{i}"] = m
    return out


@dataclass(frozen=True)
class Ensemble:
    """Simulated values of one variant at one condition over ``n`` runs: mean, sd (ddof 1, nan for one
    run) and the number of runs that had each key; ``failures`` the reasons of runs that failed;
    ``spectrum`` the caliper spectrum of the first run (for the report); ``values`` the runs' own."""

    mean: dict
    sd: dict
    count: dict
    n: int
    failures: tuple = ()
    spectrum: dict | None = None
    values: tuple = ()
    presence: tuple = ()

    @property
    def n_present(self) -> int:
        """Runs that showed stick-slip (all runs when not recorded)."""
        return int(sum(self.presence)) if self.presence else self.n


def ensemble(values: list[dict], failures=(), spectrum: dict | None = None, presence=()) -> Ensemble:
    """The :class:`Ensemble` of runs' ``values``; ``presence`` (bool per run): the run showed stick-slip."""
    keys = sorted({k for v in values for k in v})
    mean, sd, count = {}, {}, {}
    for k in keys:
        x = np.array([v[k] for v in values if k in v and np.isfinite(v[k])], float)
        count[k] = int(x.size)
        if x.size:
            mean[k] = float(x.mean())
            sd[k] = float(x.std(ddof=1)) if x.size > 1 else float("nan")
    return Ensemble(mean, sd, count, len(values), tuple(failures), spectrum, tuple(values),
                    tuple(bool(p) for p in presence))


# the families whose run-to-run spread is the stick-slip regime's, which changes with the operating
# condition: on the thesis rig (thesis-calibrated, switch law, 6 replicates at preload sd 2e-3) the band
# levels' spread is 0.06 dB at 6 bar 4 mm/s, 0.32 dB at 8 bar 4 mm/s, 0.12 dB at 10 bar and 0.001 dB at 8 bar
# 8 mm/s (a locked orbit); pooled over conditions (~0.2 dB) it put two nulls of the calibration split
# (and one of the test split) beyond the gap test on one band row at 8 bar 4 mm/s
REGIME_FAMILIES = ("band_level", "stick_slip_frequency", "stick_slip_ratio", "peak_rod_force", "trough_rod_force")


def _spreads(measured: dict, ensembles: dict) -> dict:
    """{(condition or None, family): [(variance, dof), ...]} of the replicate ensembles (pooled_spread)."""
    pooled = {}
    for cond, ens in ensembles.items():
        for k, sd in ens.sd.items():
            if not np.isfinite(sd) or k not in measured[cond]:
                continue
            m = measured[cond][k]
            fam = family(m.name)
            rel = m.name in RELATIVE_NAMES
            v = sd / abs(ens.mean[k]) if rel and ens.mean[k] != 0 else sd
            pooled.setdefault((None, fam), []).append((v ** 2, ens.count[k] - 1))
            if fam in REGIME_FAMILIES:
                pooled.setdefault((cond, fam), []).append((v ** 2, ens.count[k] - 1))
    return pooled


def _pool(vals) -> float:
    return math.sqrt(sum(v * d for v, d in vals) / max(sum(d for _, d in vals), 1))


def _regime_dominates(spread: dict, cond, fam) -> bool:
    return (cond, fam) in spread and spread[(cond, fam)] > spread.get((None, fam), 0.0)


def pooled_spread(measured: dict, ensembles: dict) -> dict:
    """{(condition, key): sigma_ens} from the replicate ensembles {condition: Ensemble}, pooled per
    feature family over conditions and keys: relative (sd / |mean|) for frequencies, forces, ratio
    and damping; absolute (dB, MAC) otherwise. A family of :data:`REGIME_FAMILIES` takes at least the
    spread pooled over its own condition's keys. A family without replicates gives nan."""
    spread = {ck: _pool(v) for ck, v in _spreads(measured, ensembles).items()}
    out = {}
    for cond, ms in measured.items():
        ens = ensembles.get(cond)
        for k, m in ms.items():
            fam = family(m.name)
            s = spread.get((None, fam), float("nan"))
            if _regime_dominates(spread, cond, fam):
                s = spread[(cond, fam)]
            if m.name in RELATIVE_NAMES and np.isfinite(s):
                ref = ens.mean.get(k, m.value) if ens is not None else m.value
                s = s * abs(ref)
            out[(cond, k)] = s
    return out


def pooled_dof(measured: dict, ensembles: dict) -> dict:
    """{family: degrees of freedom} of :func:`pooled_spread`'s pooled sd (the sum of count - 1 over
    the conditions and keys pooled): the t quantiles of the rows whose noise it dominates. Where a
    condition's own spread of a regime family dominates, ``(condition, family)``: that condition's
    runs less one (its keys -- a band level at every sensor -- move together with the regime: one
    witness, not one per sensor)."""
    groups = _spreads(measured, ensembles)
    spread = {ck: _pool(v) for ck, v in groups.items()}
    dof = {fam: sum(d for _, d in vals) for (cond, fam), vals in groups.items() if cond is None}
    for (cond, fam), vals in groups.items():
        if cond is not None and _regime_dominates(spread, cond, fam):
            dof[(cond, fam)] = max(d for _, d in vals)
    return dof


def spread_correlation(ensembles: dict, keys) -> tuple[tuple, np.ndarray]:
    """The model's run-to-run correlation between ``keys`` (cycle features, band levels: keys that
    mean the same at every condition), pooled over the conditions' replicate runs: each run's
    deviation from its condition's mean, scaled by that condition's sd; shrunk toward the identity
    (:func:`calib.gap.stats.shrunk_correlation`, the pooled degrees of freedom as samples).
    Returns (keys kept, (k, k) correlation)."""
    from calib.gap.stats import shrunk_correlation

    keys = [k for k in keys if all(k in e.mean and e.count.get(k, 0) == e.n and e.n >= 2
                                   and np.isfinite(e.sd.get(k, np.nan)) and e.sd[k] > 0 for e in ensembles.values())]
    if len(keys) < 2 or not ensembles:
        return tuple(keys), np.eye(len(keys))
    dev, dof = [], 0
    for e in ensembles.values():
        for v in e.values:
            dev.append([(v[k] - e.mean[k]) / e.sd[k] for k in keys])
        dof += e.n - 1
    d = np.array(dev)
    cov = d.T @ d / max(dof, 1)
    return tuple(keys), shrunk_correlation(cov, dof)


def floor(name: str, value: float) -> float:
    kind, v, _ = FLOORS[family(name)]
    return v * abs(value) if kind == "rel" else v


def noise_sigma(m: Measured, sigma_ens: float, n_sim: int) -> float:
    """The noise part of the uncertainty of ``m.value - simulated`` (module docstring, without the floor)."""
    s_ens = sigma_ens if np.isfinite(sigma_ens) else 0.0
    return float(math.sqrt(max(m.sigma ** 2, s_ens ** 2) + s_ens ** 2 / max(n_sim, 1)))


@dataclass(frozen=True)
class Row:
    """One residual: feature, condition (label), sensor, key, unit, measured, simulated (None:
    missing on that side), uncertainty (one sigma of the difference), z = (measured - simulated) /
    uncertainty (+-MISSING_Z when a side is missing), holdout (a held-out condition); noise and floor:
    the two parts of the uncertainty (the floor is common to every condition of the key);
    measured_sigma : the measurement's own part of the noise (the rest is the model's run-to-run spread)."""

    feature: str
    condition: str
    sensor: str
    key: str
    unit: str
    measured: float | None
    simulated: float | None
    uncertainty: float
    z: float
    holdout: bool = False
    noise: float = 0.0
    floor: float = 0.0
    measured_sigma: float = 0.0
    dof: float = math.inf

    @property
    def z_normal(self) -> float:
        """z as the normal quantile of the same two-sided tail (t_dof when the model's spread, estimated
        from few runs, dominates the noise): what the gap test compares with its normal thresholds."""
        if not math.isfinite(self.dof) or self.dof <= 0 or not math.isfinite(self.z) or abs(self.z) == MISSING_Z:
            return self.z
        from scipy import stats

        # t with dof degrees of freedom on the noise part only (the floor is not estimated)
        share = (self.noise / self.uncertainty) ** 2 if self.uncertainty > 0 else 1.0
        if share < 0.5:
            return self.z
        p = stats.t.sf(abs(self.z), self.dof)
        return float(math.copysign(stats.norm.isf(p), self.z))


def decisive(rows) -> list:
    """The rows that decide (every family but :data:`SUPPORTING`)."""
    return [r for r in rows if r.feature not in SUPPORTING]


def rows_for(condition: str, measured: dict, simulated: Ensemble, sigma_ens: dict, holdout: bool,
             floor_fraction: float = DETECTION_FRACTION, n_sim: int | None = None, detection: dict | None = None,
             dof: dict | None = None) -> list[Row]:
    """Rows of one condition: every measured key, plus simulated cycle features the measurement lacks.
    A measured mode without a simulated partner counts once, by its frequency (MISSING_Z). Where one
    side has no stick-slip at all, its cycle features (and the ERA modes of its stick windows) are
    not rows: the presence row says it (:func:`presence_row`). The floor is ``floor_fraction`` of the
    model-form floor (module docstring), at least ``detection[(condition, key)]`` (the model-variant
    ensemble's difference) when ``floor_fraction`` is the detection fraction; ``n_sim`` overrides the
    number of simulated runs the noise assumes; ``dof`` {family: dof} of the model's spread."""
    out = []
    sim_cycles = simulated.n_present > 0
    meas_cycles = any(k.endswith("@F") for k in measured)
    detection = detection or {}
    for k, m in measured.items():
        if m.name in NEEDS_CYCLES and not sim_cycles:
            continue
        parent = next((p for p, kids in SHAPE_ROWS.items() if m.name in kids), None)
        if parent is not None and k.replace(m.name, parent) not in simulated.mean:
            continue
        fl = floor_fraction * floor(m.name, m.value)
        if floor_fraction == DETECTION_FRACTION:
            fl = max(fl, detection.get((condition, k), 0.0))
        nu = (dof or {}).get((condition, family(m.name)), (dof or {}).get(family(m.name), math.inf))
        if k in simulated.mean:
            s = simulated.mean[k]
            s_ens = sigma_ens.get((condition, k), float("nan"))
            noise = noise_sigma(m, s_ens, simulated.count.get(k, 1) if n_sim is None else n_sim)
            u = math.hypot(noise, fl)
            out.append(Row(m.name, condition, m.sensor, k, m.unit, m.value, s, u, (m.value - s) / u, holdout, noise, fl,
                           min(m.sigma, noise), nu if np.isfinite(s_ens) and s_ens >= m.sigma else math.inf))
        else:
            out.append(Row(m.name, condition, m.sensor, k, m.unit, m.value, None, fl or 1.0, MISSING_Z, holdout,
                           0.0, fl or 1.0))
    for k, s in simulated.mean.items():
        if k not in measured and k.endswith("@F") and meas_cycles:
            name = k.split("@")[0]
            fl = floor_fraction * floor(name, s) or 1.0
            out.append(Row(name, condition, "F", k, CYCLE_FEATURES.get(name, ""), None, s, fl, -MISSING_Z, holdout,
                           0.0, fl))
    return out


def presence_probability(ens: Ensemble) -> float:
    """P(stick-slip at this condition) of a model from its runs: (k + 1/2) / (n + 1) (Jeffreys: three
    runs out of three do not make it certain)."""
    return (ens.n_present + 0.5) / (ens.n + 1.0)


def presence_row(condition: str, measured_present: bool, ens: Ensemble, holdout: bool) -> Row:
    """The binary row "stick-slip present at this condition": measured 1 or 0 against the model's
    probability (:func:`presence_probability`); ``z`` is the normal quantile of the two-sided tail of
    the observed outcome's probability (3 of 3 runs slipping against a measurement without: p =
    0.125, z = 1.53, never significant from three runs alone)."""
    from scipy import stats

    p = presence_probability(ens)
    p_obs = p if measured_present else 1.0 - p
    z = float(stats.norm.isf(min(p_obs, 1.0) / 2.0)) if p_obs < 1.0 else 0.0
    z = math.copysign(z, (1.0 if measured_present else 0.0) - p)
    return Row(PRESENCE, condition, "F", f"{PRESENCE}@F", "dimensionless", float(measured_present), p, 1.0, z, holdout,
               1.0, 0.0)


def presence_log_likelihood(measured_present: bool, p: float) -> float:
    """ln P(observed presence | model probability p)."""
    return math.log(p if measured_present else 1.0 - p)
