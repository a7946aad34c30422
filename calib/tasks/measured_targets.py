"""From a measured dataset to what a calibration holds the model to: the FRF resonances, each
classified by its ODS (thesis Table 4.1: mode A translational, mode B rotational), the stick-slip
frequency and the static friction of eq. (4.10), written as a target set (``targets/*.toml`` format).

Uncertainties (one standard deviation), each with its basis written into the file:

* a mode frequency: the FRF's frequency resolution (Welch segment length), the spacing within which a
  resonance is located (the parabola refines the bin, the resolution bounds what it can tell apart);
* the stick-slip frequency: the spread of the cycle periods over the record, as a standard error of
  the mean frequency, but not below 1 % (cycle-to-cycle variation the thesis reports, section 6.1);
* the static friction: the spread of eq. (4.10) over the cycle peaks, but not below 0.01 (the
  geometry of eq. 4.10 is known to about 3 %).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import CalibError, InputError
from core.tomlsource import toml_string


@dataclass(frozen=True)
class Resonance:
    """One FRF resonance: frequency Hz, indicator peak, mean coherence at it, and its ODS (kind,
    rotation ratio, rigid fraction) or the reason the ODS could not be made."""

    frequency_hz: float
    indicator: float
    coherence: float
    ods_kind: str | None
    rotation_ratio: float | None
    rigid_fraction: float | None
    ods_note: str | None = None


@dataclass(frozen=True)
class FRFReport:
    """``calib data frf``: the FRF (:class:`calib.data.frf.FRFResult`), its resonances with their ODS,
    the mode A/B picks, the stick-slip and static friction of the run, the targets derived and the
    files written."""

    frf: object
    resonances: tuple
    mode_a: Resonance | None
    mode_b: Resonance | None
    targets: tuple
    plots: tuple = ()
    target_file: str | None = None
    notes: tuple = field(default_factory=tuple)

    def to_dict(self) -> dict:
        r = self.frf
        return {"resolution_hz": r.resolution_hz, "channels": list(r.channels),
                "resonances": [vars(x) for x in self.resonances],
                "mode_a_hz": None if self.mode_a is None else self.mode_a.frequency_hz,
                "mode_b_hz": None if self.mode_b is None else self.mode_b.frequency_hz,
                "targets": [target_json(t) for t in self.targets], "target_file": self.target_file,
                "plots": list(self.plots),
                "notes": list(self.notes)}


def frf_report(dataset, *, segment_s: float = 2.6, f_min: float = 10.0, f_max: float = 200.0, n_peaks: int = 5,
               t_start: float | None = None, t_end: float | None = None, plot_dir=None, targets_out=None,
               name: str = "measured", source: str = "") -> FRFReport:
    """Resonances of ``dataset`` from the rod-force FRF, each with its ODS; with ``targets_out`` a target
    set of mode A/B, stick-slip frequency and static friction (what the dataset has) is written there."""
    from calib.data.frf import frf_resonances
    from calib.data.ods import operating_deflection_shape

    frf = frf_resonances(dataset, segment_s=segment_s, f_min=f_min, f_max=f_max, n_peaks=n_peaks,
                         t_start=t_start, t_end=t_end)
    resonances = []
    for p in sorted(frf.peaks, key=lambda p: p.frequency_hz):
        k = int(np.argmin(np.abs(frf.frequency_hz - p.frequency_hz)))
        coherence = float(np.mean(frf.coherence[k]))
        try:
            ods = operating_deflection_shape(dataset, p.frequency_hz, t_start=t_start, t_end=t_end)
            m = ods.motion
            resonances.append(Resonance(p.frequency_hz, p.amplitude, coherence, m.kind, m.rotation_ratio,
                                        m.rigid_fraction))
        except InputError as exc:
            resonances.append(Resonance(p.frequency_hz, p.amplitude, coherence, None, None, None, str(exc)))
    strongest = sorted(resonances, key=lambda r: -r.indicator)
    mode_a = next((r for r in strongest if r.ods_kind == "translational"), None)
    mode_b = next((r for r in strongest if r.ods_kind == "rotational"), None)
    targets, notes = _targets(dataset, frf, mode_a, mode_b)
    plots = ()
    if plot_dir:
        from calib.data.plots import plot_frf

        d = Path(plot_dir)
        d.mkdir(parents=True, exist_ok=True)
        plots = (str(plot_frf(frf, resonances, d / "frf.png")),)
    written = None
    if targets_out:
        written = str(write_target_set(targets_out, targets, name=name, source=source or "calib data frf"))
    return FRFReport(frf, tuple(resonances), mode_a, mode_b, tuple(targets), plots, written, tuple(notes))


def _targets(dataset, frf, mode_a, mode_b) -> tuple[list, list]:
    from calib.data.processing import static_friction, stick_slip_from_rod_force

    out, notes = [], []
    res = frf.resolution_hz
    for label, feature, mode, kind in (("ods_mode_a", "mode_a_frequency", mode_a, "translational"),
                                       ("ods_mode_b", "mode_b_frequency", mode_b, "rotational")):
        if mode is None:
            notes.append(f"no {kind} resonance found: no {label} target")
            continue
        out.append({"name": label, "feature": feature, "value": f"{mode.frequency_hz:.4g} Hz",
                    "uncertainty": f"{res:.3g} Hz", "unit_si": "Hz", "group": "modes",
                    "source": f"FRF resonance, ODS {kind} (rotation ratio {mode.rotation_ratio:.2f}), coherence "
                              f"{mode.coherence:.2f}",
                    "justification": f"FRF frequency resolution {res:.3g} Hz (Welch segment {1 / res:.3g} s)"})
    ss = stick_slip_from_rod_force(dataset)
    if ss.has_stick_slip:
        spread = (ss.period_spread or 0.0) * ss.frequency_hz / math.sqrt(max(ss.n_cycles, 1))
        sigma = max(spread, 0.01 * ss.frequency_hz)
        out.append({"name": "stick_slip_frequency", "feature": "stick_slip_frequency",
                    "value": f"{ss.frequency_hz:.4g} Hz", "uncertainty": f"{sigma:.2g} Hz", "unit_si": "Hz",
                    "group": "stick_slip",
                    "source": f"rod force sawtooth, {ss.n_cycles} cycles",
                    "justification": "standard error of the mean cycle frequency (period spread "
                                     f"{ss.period_spread or 0:.3f}), at least 1 %"})
        if "p" in dataset.channel_names:
            try:
                sf = static_friction(dataset)
            except CalibError as exc:
                notes.append(f"static friction not derived: {exc}")
            else:
                from calib.data.wire import static_friction_from_torque

                per_cycle = [static_friction_from_torque(float(f), pressure=sf.pressure) for f in sf.peak_forces]
                sigma = max(float(np.std(per_cycle, ddof=1)) if len(per_cycle) > 1 else 0.0, 0.01)
                out.append({"name": "static_friction", "feature": "static_friction_coefficient",
                            "value": f"{sf.mu_s_mean_peak:.4g}", "uncertainty": f"{sigma:.2g}", "unit_si": "",
                            "group": "friction",
                            "source": "eq. (4.10) at the mean rod-force peak",
                            "justification": "spread of eq. (4.10) over the cycle peaks, at least 0.01"})
    else:
        notes.append(f"no stick-slip in the rod force ({ss.reason}): no stick-slip or friction target")
    return out, notes


_QUANTITY_KEYS = ("value", "uncertainty", "near")


def target_json(row: dict) -> dict:
    """A target row (as written to the file: quantities as "25.19 Hz" text) for JSON: each quantity as an SI
    number (``value_si``, ``uncertainty_si``, ``near_hz``; ``unit_si`` says the unit, "" dimensionless), the
    condition as ``brake_pressure_pa`` / ``ramp_speed_m_per_s``, the file's text under ``*_text``."""
    from core.units import to_si

    unit = row.get("unit_si", "")
    parse = unit if unit and not unit.startswith("dB") else "dimensionless"
    out = {}
    for k, v in row.items():
        if k in ("value", "uncertainty"):
            out[f"{k}_si"] = to_si(v, parse, element=k)
            out[f"{k}_text"] = v
        elif k == "near":
            out["near_hz"] = to_si(v, "Hz", element=k)
            out["near_text"] = v
        elif k == "condition":
            out["brake_pressure_pa"] = to_si(v["brake_pressure"], "Pa", element=k)
            out["ramp_speed_m_per_s"] = to_si(v["ramp_speed"], "m/s", element=k)
        else:
            out[k] = v
    return out


def _toml_value(v) -> str:
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, dict):     # an inline table (a target's condition)
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return str(v)


def write_target_set(path, targets, *, name: str, source: str) -> Path:
    """Write ``targets`` (dicts of :func:`frf_report` or :func:`dataset_feature_targets`) as a target
    file (:mod:`calib.problem.targets` format): the one writer of targets derived from data."""
    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise InputError("--targets", "must be a .toml file", str(path), "write e.g. --targets measured_targets.toml")
    path.parent.mkdir(parents=True, exist_ok=True)
    tool = " ".join(str(source).split(" ")[:3]) or "calib data frf"
    lines = [f"# Targets derived from a measurement by {tool} (edit the uncertainties if you know better).",
             "[target_set]", f"name = {toml_string(name)}", f"source = {toml_string(source)}", ""]
    for t in targets:
        lines += ["[[targets]]"] + [f"{k} = {_toml_value(v)}" for k, v in t.items()
                                    if k not in ("value", "uncertainty", "unit_si")]
        value, sigma = t["value"], t["uncertainty"]
        lines += [f"value = {toml_string(value) if ' ' in value else value}", f"uncertainty = {toml_string(sigma) if ' ' in sigma else sigma}",
                  "weight = 1.0", ""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


@dataclass(frozen=True)
class DatasetTargets:
    """``calib data targets``: the file written, the datasets read, one dict per target written."""

    out: str
    datasets: tuple
    targets: tuple

    def to_dict(self) -> dict:
        return {"out": self.out, "datasets": list(self.datasets), "n_targets": len(self.targets),
                "targets": [target_json(t) for t in self.targets]}


def _tag(x: float) -> str:
    return f"{x:.4g}".replace(".", "p").replace("-", "m")


def dataset_feature_targets(paths, out, *, name: str = "measured", settings=None, features=None) -> DatasetTargets:
    """Every feature of every dataset (:func:`calib.data.features.extract_features`) as a target that
    carries its operating condition and sensor (and for a mode ``near`` = its frequency), so a rig study
    evaluates it at that condition (``dataset_features = true``, :mod:`calib.models.rig_dataset`).
    Uncertainty: the dataset's own in quadrature with the gap diagnosis' model-form floor
    (:data:`calib.gap.compare.FLOORS`): a study should not chase the third digit of an irregular
    stick-slip. Band levels are dB re 1 m/s^2, written as bare numbers. ``features``: the feature names
    to write (default every one; an unknown name is refused)."""
    from calib.data.dataset import load_dataset
    from calib.data.features import FeatureSettings, extract_features
    from calib.gap.compare import family, floor

    out = Path(out)
    if out.suffix.lower() != ".toml":
        raise InputError("--out", "must be a .toml file", str(out), "give e.g. --out targets/measured.toml")
    if features is not None:
        from calib.data.features import CYCLE_FEATURES, RESONANCE_FEATURES, STICK_MODE_FEATURES

        known = {**CYCLE_FEATURES, **STICK_MODE_FEATURES, **RESONANCE_FEATURES,
                 **{f"band_level_{lo:g}_{hi:g}hz": "" for lo, hi in (settings or FeatureSettings()).bands}}
        unknown = [f for f in features if f not in known]
        if unknown:
            raise InputError("--features", f"must be dataset features {sorted(known)}", unknown,
                             "name features calib data targets writes, e.g. stick_mode_frequency")
    rows, seen = [], set()
    for p in paths:
        ds = load_dataset(p)
        fe = extract_features(ds, settings or FeatureSettings())
        c = ds.condition
        cond = f"{_tag(c.brake_pressure / 1e5)}bar_{_tag(c.ramp_speed * 1e3)}mms"
        modes = {f"stick_mode_{k}@ERA#{i}": m.frequency_hz for i, m in enumerate(fe.stick_modes)
                 for k in ("frequency", "damping")}
        modes.update({f"resonance_{k}@FRF#{i}": r.frequency_hz for i, r in enumerate(fe.resonances)
                      for k in ("frequency", "damping")})
        for f in fe.features:
            if features is not None and f.name not in features:
                continue
            near = modes.get(f.key)
            label = f"{f.name}_{f.sensor}" + ("" if near is None else f"_{_tag(near)}hz") + f"_{cond}"
            if label in seen:
                raise InputError(f"dataset {p}", "conditions must differ between the datasets", label,
                                 "give one dataset per operating condition")
            seen.add(label)
            sigma = math.hypot(f.sigma, floor(f.name, f.value))
            unit = "" if f.unit in ("dimensionless",) or f.unit.startswith("dB") else f" {f.unit}"
            row = {"name": label, "feature": f.name, "sensor": f.sensor,
                   "condition": {"brake_pressure": f"{c.brake_pressure!r} Pa", "ramp_speed": f"{c.ramp_speed!r} m/s"},
                   "value": f"{f.value!r}{unit}", "uncertainty": f"{sigma!r}{unit}", "unit_si": unit.strip() or ("" if f.unit == "dimensionless" else f.unit)}
            if near is not None:
                row["near"] = f"{near!r} Hz"
            row.update({"group": family(f.name), "source": str(p),
                        "justification": f"measured sigma {f.sigma:.3g} (+) model-form floor {floor(f.name, f.value):.3g}"})
            rows.append(row)
    written = write_target_set(out, rows, name=name, source=f"calib data targets {' '.join(str(p) for p in paths)}")
    return DatasetTargets(str(written), tuple(str(p) for p in paths), tuple(rows))
