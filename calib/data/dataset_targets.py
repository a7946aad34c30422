"""Target sets from measured rig datasets: ``calib data targets DATASET... --out FILE.toml``.

Every feature :func:`calib.data.features.extract_features` finds in a dataset becomes a target that
carries its operating condition and sensor (and, for a mode, ``near`` = its frequency), so a rig
study evaluates it at that condition (:mod:`calib.models.rig_dataset`). Uncertainty: the dataset's
own (cycle bootstrap, FRF jackknife) in quadrature with the model-form floor of the gap diagnosis
(:data:`calib.gap.compare.FLOORS`): a study should not chase the third digit of an irregular
stick-slip. The group is the feature family, the weight 1 (edit the file to drop or reweight).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from calib.data.dataset import load_dataset
from calib.data.features import FeatureSettings, extract_features
from core.errors import InputError


@dataclass(frozen=True)
class DatasetTargets:
    """out : the file written; datasets : the datasets read; targets : one dict per target written."""

    out: str
    datasets: tuple
    targets: tuple

    def to_dict(self) -> dict:
        return {"out": self.out, "datasets": list(self.datasets), "n_targets": len(self.targets),
                "targets": list(self.targets)}


def _tag(x: float) -> str:
    return f"{x:.4g}".replace(".", "p").replace("-", "m")


def write_dataset_targets(paths, out, *, settings: FeatureSettings = FeatureSettings()) -> DatasetTargets:
    """Extract every dataset's features and write them as one target set to ``out`` (module docstring)."""
    from calib.gap.compare import family, floor

    out = Path(out)
    if out.suffix != ".toml":
        raise InputError("--out", "must be a .toml file", str(out), "give e.g. --out targets/measured.toml")
    rows, seen = [], set()
    for p in paths:
        ds = load_dataset(p)
        fe = extract_features(ds, settings)
        c = ds.condition
        cond = f"{_tag(c.brake_pressure / 1e5)}bar_{_tag(c.ramp_speed * 1e3)}mms"
        modes = {f"stick_mode_{k}@ERA#{i}": m.frequency_hz for i, m in enumerate(fe.stick_modes)
                 for k in ("frequency", "damping")}
        modes.update({f"resonance_{k}@FRF#{i}": r.frequency_hz for i, r in enumerate(fe.resonances)
                      for k in ("frequency", "damping")})
        for f in fe.features:
            near = modes.get(f.key)
            name = f"{f.name}_{f.sensor}" + ("" if near is None else f"_{_tag(near)}hz") + f"_{cond}"
            if name in seen:
                raise InputError(f"dataset {p}", "conditions must differ between the datasets", name,
                                 "give one dataset per operating condition")
            seen.add(name)
            sigma = math.hypot(f.sigma, floor(f.name, f.value))
            rows.append({"name": name, "feature": f.name, "sensor": f.sensor, "value": f.value, "uncertainty": sigma,
                         "unit": f.unit, "near": near, "brake_pressure": c.brake_pressure, "ramp_speed": c.ramp_speed,
                         "group": family(f.name), "source": str(p), "measured_sigma": f.sigma})
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(_toml(rows, paths))
    return DatasetTargets(str(out), tuple(str(p) for p in paths), tuple(rows))


def _unit(u: str) -> str:
    return "" if u == "dimensionless" else (" dB" if u.startswith("dB") else f" {u}")


def _toml(rows, paths) -> str:
    lines = ["# Targets measured on rig datasets (calib data targets); every number with its unit.",
             "# uncertainty = the dataset's own (cycle bootstrap / FRF jackknife) (+) the model-form floor of",
             "# calib.gap.compare.FLOORS. Band levels are in dB re 1 m/s^2 (written as bare numbers).",
             "[target_set]", 'name = "measured"',
             f'description = "features of {len(paths)} dataset(s), one operating condition each"',
             "source = " + '"' + ", ".join(str(p) for p in paths).replace('"', "'") + '"', ""]
    for r in rows:
        unit = _unit(r["unit"])
        value = f'"{r["value"]!r}{unit}"' if unit.strip() and not unit.strip().startswith("dB") else repr(r["value"])
        sigma = f'"{r["uncertainty"]!r}{unit}"' if unit.strip() and not unit.strip().startswith("dB") else repr(r["uncertainty"])
        lines += ["[[targets]]", f'name = "{r["name"]}"', f'feature = "{r["feature"]}"', f'sensor = "{r["sensor"]}"',
                  f'condition = {{ brake_pressure = "{r["brake_pressure"]!r} Pa", ramp_speed = "{r["ramp_speed"]!r} m/s" }}',
                  f"value = {value}", f"uncertainty = {sigma}"]
        if r["near"] is not None:
            lines.append(f'near = "{r["near"]!r} Hz"')
        lines += ["weight = 1.0", f'group = "{r["group"]}"', f'source = "{r["source"]}"',
                  f'justification = "measured sigma {r["measured_sigma"]:.3g} (+) model-form floor"', ""]
    return "\n".join(lines)
