"""What a diagnosis starts from, checked at the boundary: the baseline model and the measured datasets.

Baseline (:func:`load_baseline`): a rig file (or packaged name) with one of its bushing sets
(``--bushings``, default the baseline's, :data:`calib.common.baseline.BASELINE`) and a parameter set on top
(``--parameters``: a parameter-set file or a stored study, :func:`calib.inputs.rig_inputs.rig_inputs`, as
every rig command). Calibrated parameters are the ones a candidate fit regularizes toward their
values (:data:`CALIBRATED_PRIOR`): every path of the parameter set (a study's freed and tied paths,
a parameter-set file's listed ones) with a positive value, and the translational bushing
stiffnesses ``--set`` moves by more than 1 %; those moved most first, at most :data:`MAX_CALIBRATED`.

Measurements (:func:`load_measurements`): every dataset is one operating condition; conditions
must be distinct and a held-out condition must not be a training one. A dataset of another rig is
refused: its accelerometers must sit where the rig file's sensors are, up to a rigid motion of the
frame (pairwise distances within :data:`LAYOUT_TOLERANCE`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.common.baseline import BASELINE
from calib.data.channels import AXES
from calib.data.dataset import RigDataset, load_dataset
from calib.data.features import SENSORS
from calib.gap.compare import condition_label
from core.errors import InputError

CALIBRATED_PRIOR = math.log(1.25)   # prior sd of a calibrated parameter (internal, ln): +-25 %, a bushing's spread
LAYOUT_TOLERANCE = (0.05, 0.3)      # m and relative: a pairwise sensor distance may differ by max(50 mm, 30 %)
MAX_CALIBRATED = 15


@dataclass(frozen=True)
class Baseline:
    """rig (path), bushings (set), spec (loaded, with ``overrides`` applied), overrides {path: SI} of
    the parameter set, calibrated (paths regularized in refits), source (what was given), friction."""

    rig: str
    bushings: str
    spec: object
    overrides: dict
    calibrated: tuple
    source: str
    friction: str

    def describe(self) -> dict:
        return {"rig": self.rig, "bushings": self.bushings, "parameters": self.source, "friction": self.friction,
                "cutoff_hz": BASELINE.cutoff_hz, "overrides": self.overrides, "calibrated": list(self.calibrated)}


def load_baseline(selection, friction: str) -> Baseline:
    """The baseline of a diagnosis (module docstring) of ``selection`` (a
    :class:`calib.inputs.rig_inputs.RigSelection`; its overrides {path: quantity string or SI float} as
    ``--set``, applied after the parameter set), through :func:`calib.inputs.rig_inputs.rig_inputs`."""
    from calib.inputs.rig_inputs import rig_inputs
    from model.rig.friction import FRICTION_KINDS
    from model.rig.spec.params import get_parameter, with_values

    if friction not in ("adams", "switch"):
        raise InputError("--friction", f"must be one of ('adams', 'switch') of {FRICTION_KINDS}", friction,
                         'use "switch" (fast, exact) or "adams" (eq. 5.2)')
    parameters, overrides = selection.parameters, selection.overrides
    inputs = rig_inputs(selection, default_bushings=BASELINE.bushings)
    base = inputs.spec
    values = dict(inputs.values)
    clash = sorted(set(values) & {"chamber.force", "chamber.pressure", "drive.speed"})
    if clash:   # every dataset brings its own operating condition
        raise InputError("--set/--parameters", "must not set the operating condition (it comes from each dataset)",
                         clash, "drop those paths; the datasets' pressure and speed are used")
    spec = with_values(base, values)
    from_set = {r["path"] for r in inputs.applied if r["origin"] != "--set"}
    changed = []
    for path, v in values.items():
        parts = path.split(".")
        v0 = get_parameter(base, path)[0]
        if not (v0 > 0 and v > 0):
            continue   # fitted on ln v: a parameter at 0 (a damping) has no such direction
        if path in from_set:   # the calibration freed it: it stays free, moved or not
            changed.append((abs(math.log(v / v0)), path))
        elif path.startswith("bushing.") and parts[2] == "k" and parts[3] in AXES and abs(v / v0 - 1) > 0.01:
            changed.append((abs(math.log(v / v0)), path))
    calibrated = tuple(p for _, p in sorted(changed, reverse=True)[:MAX_CALIBRATED])
    source = f"parameter set {inputs.parameter_set or parameters}" if parameters else f"bushing set {base.bushing_set}"
    if overrides:
        source += " with --set " + ", ".join(sorted(overrides))
    return Baseline(str(base.path), base.bushing_set, spec, values, calibrated, source, friction)


@dataclass(frozen=True)
class Measurement:
    """One measured dataset: path, dataset, its condition label, holdout flag."""

    path: str
    dataset: RigDataset
    label: str
    holdout: bool


def check_layout(dataset: RigDataset, spec, path: str) -> None:
    """InputError unless the dataset's accelerometers sit where ``spec``'s sensors are (module docstring)."""
    from calib.data.rig_sim import sensor_positions

    rig_pos = sensor_positions(spec)
    missing = [s for s in SENSORS if s not in rig_pos]
    if missing:
        raise InputError(f"rig '{spec.name}'", "needs the accelerometers a1..a9 of Table 3.1", missing,
                         "give a rig file with [sensor.a1] .. [sensor.a9]", spec.path)
    names = dataset.channel_names
    lacking = [f"{s}{a}" for s in SENSORS for a in AXES if f"{s}{a}" not in names] + [c for c in ("F",) if c not in names]
    if lacking:
        raise InputError(f"dataset {path}", "must have the rod force F and the accelerometers a1..a9", lacking,
                         "give a complete dataset of the rig (format v1, all of Table 3.1)")
    ds_pos = np.array([dataset.info(f"{s}x").position for s in SENSORS])
    rg_pos = np.array([rig_pos[s] for s in SENSORS])
    d_ds = np.linalg.norm(ds_pos[:, None] - ds_pos[None], axis=2)
    d_rg = np.linalg.norm(rg_pos[:, None] - rg_pos[None], axis=2)
    tol = np.maximum(LAYOUT_TOLERANCE[0], LAYOUT_TOLERANCE[1] * d_rg)
    bad = np.argwhere(np.abs(d_ds - d_rg) > tol)
    if bad.size:
        i, j = bad[np.argmax(np.abs(d_ds - d_rg)[bad[:, 0], bad[:, 1]])]
        raise InputError(f"dataset {path}", f"must be a measurement of rig '{spec.name}' ({spec.path}): its sensors "
                         f"{SENSORS[i]} and {SENSORS[j]} must be {d_rg[i, j] * 1e3:.0f} mm apart as in the rig file",
                         f"{d_ds[i, j] * 1e3:.0f} mm", "diagnose it against the rig it was measured on (--rig)")


def load_measurements(paths, spec, holdout: bool = False) -> list[Measurement]:
    out = []
    for p in paths:
        ds = load_dataset(p)
        check_layout(ds, spec, str(p))
        out.append(Measurement(str(p), ds, condition_label(ds.condition), holdout))
    return out


def check_conditions(train: list[Measurement], holdout: list[Measurement]) -> None:
    """InputError for no training data, repeated conditions or a held-out condition that is trained on."""
    if not train:
        raise InputError("DATASET", "needs at least one training dataset", 0, "give one dataset per condition")
    seen = {}
    for m in train + holdout:
        key = (round(m.dataset.condition.brake_pressure, 3), round(m.dataset.condition.ramp_speed, 9))
        if key in seen:
            other = seen[key]
            rule = ("a held-out condition must not be a training one" if other.holdout != m.holdout
                    else "every dataset must be its own operating condition")
            raise InputError(f"dataset {m.path}", rule, f"{m.label} (also {other.path})",
                             "drop one of them or hold out another condition")
        seen[key] = m
    paths = [Path(m.path).resolve() for m in train + holdout]
    if len(set(paths)) != len(paths):
        raise InputError("DATASET/--holdout", "a dataset may be given once", [m.path for m in train + holdout],
                         "give each dataset once")
