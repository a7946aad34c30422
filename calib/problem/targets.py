"""Target sets: what a model is held to, each value with its uncertainty, weight and the feature it compares.

File format (``targets/*.toml``)::

    [target_set]
    name = "rig_4mms_8bar"
    description = "..."

    [[targets]]
    name = "stick_slip_frequency"       # unique in the file
    feature = "stick_slip_frequency"    # the model feature it compares
    value = "3.49 Hz"                   # unit beside every number
    uncertainty = "0.12 Hz"             # one standard deviation, same dimension, > 0
    weight = 1.0                        # >= 0; 0 = reported, not fitted
    group = "stick_slip"                # objective group (Pareto fronts), default "all"
    source = "thesis section 6.1"
    justification = "why this uncertainty"

Values stay quantity strings until a model says which unit its feature has
(:func:`bind_targets`), so a unit that does not fit the feature is reported with the target's line.

A target measured on a rig dataset carries where it was measured (``calib data targets`` writes
them, :func:`calib.tasks.measured_targets.dataset_feature_targets`)::

    condition = { brake_pressure = "8 bar", ramp_speed = "4 mm/s" }   # the operating condition
    sensor = "ERA"                      # F (rod force), a1..a9, ERA (stick modes), FRF (resonances)
    near = "31.47 Hz"                   # a mode's frequency: the simulated mode nearest to it is compared

Such a target binds to the key of its :class:`FeatureRequest` (``feature@sensor|p Pa|v m/s|~f Hz``); a model
evaluates it per condition (the rig model with ``options = { dataset_features = true }``, through
:func:`calib.data.rig_sim.operating_overrides`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from core.tomlsource import check_keys, parse_toml, quantity, read_text
from core.errors import InputError
from core.units import to_si

_TOP = {"target_set", "targets"}
_SET = {"name", "description", "source", "provenance"}
_TARGET = {"name", "feature", "value", "uncertainty", "weight", "group", "source", "justification", "condition",
           "sensor", "near"}


@dataclass(frozen=True)
class FeatureRequest:
    """What a target asks a model for: ``feature``, and for a target measured on a rig dataset where:
    ``sensor`` (F, a1..a9, ERA, FRF), the operating condition (``pressure`` Pa, ``speed`` m/s) and a
    mode's frequency ``near`` (Hz).

    Its :attr:`key` is the text a model's ``evaluate`` returns the value under and a stored study holds:
    ``feature`` alone, or ``feature@sensor|<p> Pa|<v> m/s|~<f> Hz`` (an empty part where a field is
    missing; numbers as ``repr`` writes them, so :meth:`parse` gives the same floats back).
    """

    feature: str
    sensor: str = ""
    pressure: float | None = None    # Pa, brake pressure of the condition
    speed: float | None = None       # m/s, ramp speed of the condition
    near: float | None = None        # Hz, a mode's frequency

    def __post_init__(self):
        if (self.pressure is None) != (self.speed is None):
            raise ValueError(f"a condition needs both pressure and speed, not {self.pressure!r}, {self.speed!r}")

    @property
    def condition(self) -> tuple | None:
        """(brake pressure Pa, ramp speed m/s), or None."""
        return None if self.pressure is None else (self.pressure, self.speed)

    @property
    def at_condition(self) -> bool:
        """Measured somewhere (a sensor, a condition or a mode): evaluated per condition by a model that
        simulates conditions, never by a plain feature."""
        return bool(self.sensor) or self.pressure is not None or self.near is not None

    @property
    def measured_key(self) -> str:
        """``feature@sensor``, the key of the feature extracted from a dataset (:mod:`calib.data.features`)."""
        return f"{self.feature}@{self.sensor}"

    @property
    def key(self) -> str:
        """The key (class docstring)."""
        if not self.at_condition:
            return self.feature
        parts = [self.measured_key]
        parts += ["" if self.pressure is None else f"{self.pressure!r} Pa|{self.speed!r} m/s"]
        parts += ["" if self.near is None else f"~{self.near!r} Hz"]
        return "|".join(parts)

    @classmethod
    def parse(cls, key: str) -> "FeatureRequest":
        """The request of a :attr:`key` (a stored study's key included)."""
        if "|" not in key:
            return cls(key)
        head, *rest = key.split("|")
        feature, _, sensor = head.partition("@")
        pressure = speed = None
        if len(rest) >= 2 and rest[0]:
            pressure, speed = float(rest[0].split()[0]), float(rest[1].split()[0])
        near = float(rest[-1][1:].split()[0]) if rest and rest[-1].startswith("~") else None
        return cls(feature, sensor, pressure, speed, near)


@dataclass(frozen=True)
class Target:
    """One target as written (quantity strings) with the ``file:line`` it came from."""

    name: str
    feature: str
    value: str
    uncertainty: str
    weight: float
    group: str
    source: str
    justification: str
    location: str
    condition: tuple | None = None     # (brake pressure Pa, ramp speed m/s)
    sensor: str = ""
    near: float | None = None          # Hz, a mode's frequency

    @property
    def request(self) -> FeatureRequest:
        """What the target asks the model for (:class:`FeatureRequest`)."""
        p, v = self.condition if self.condition is not None else (None, None)
        return FeatureRequest(self.feature, self.sensor, p, v, self.near)

    @property
    def key(self) -> str:
        """The feature key the target binds to (:attr:`FeatureRequest.key`)."""
        return self.request.key


@dataclass(frozen=True)
class TargetSet:
    name: str
    description: str
    path: str
    targets: tuple[Target, ...]
    provenance: dict

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.targets)


@dataclass(frozen=True)
class BoundTargets:
    """Targets converted to the model's feature units (SI).

    names, features, groups : (n_targets,) (``features`` are the keys the model's ``evaluate`` returns:
    the feature name, or :attr:`FeatureRequest.key` for a target measured at a condition); values,
    sigmas : (n_targets,) in each feature's unit; weights : (n_targets,) -.
    """

    names: tuple[str, ...]
    features: tuple[str, ...]
    units: tuple[str, ...]
    values: tuple[float, ...]
    sigmas: tuple[float, ...]
    weights: tuple[float, ...]
    groups: tuple[str, ...]

    @property
    def group_names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(self.groups))

    @property
    def requests(self) -> tuple[FeatureRequest, ...]:
        """(n_targets,) the :class:`FeatureRequest` of each key of ``features``."""
        return tuple(FeatureRequest.parse(k) for k in self.features)

    def at_condition(self) -> tuple[FeatureRequest, ...]:
        """The requests of the targets measured at a condition (a sensor, a condition or a mode), in order."""
        return tuple(r for r in self.requests if r.at_condition)


def load_targets(path) -> TargetSet:
    """Read and validate a target file; every fault is an :class:`InputError` with ``file:line``."""
    return parse_targets(read_text(path), path)


def parse_targets(text: str, path) -> TargetSet:
    """Validate the target file text ``text`` (``path``: its name in messages; nothing is read)."""
    data, smap = parse_toml(text, path)
    check_keys(data, _TOP, {"targets"}, f"target file '{path}'", smap.where())
    head = data.get("target_set", {})
    if not isinstance(head, dict):
        raise InputError("[target_set]", "must be a table", head, "write [target_set] with name = ...",
                         smap.where("target_set"))
    check_keys(head, _SET, set(), "[target_set]", smap.where("target_set"))
    rows = data["targets"]
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise InputError("[[targets]]", "must be a non-empty array of tables", type(rows).__name__,
                         "add at least one [[targets]] table", smap.where("targets"))
    targets, seen = [], {}
    for i, row in enumerate(rows):
        where = smap.where("targets", i)
        label = f"target #{i + 1}" if "name" not in row else f"target '{row['name']}'"
        check_keys(row, _TARGET, {"name", "feature", "value", "uncertainty"}, label, where)
        for key in ("name", "feature"):
            if not isinstance(row[key], str) or not row[key].strip():
                raise InputError(label, f"{key} must be a non-empty string", row[key], f'write {key} = "..."',
                                 smap.where("targets", i, key))
        name = row["name"]
        if name in seen:
            raise InputError(label, f"names must be unique (first at {seen[name]})", name, "rename one of them",
                             where)
        seen[name] = where
        value = quantity(row["value"], f"{label} value", smap.where("targets", i, "value"))
        sigma = quantity(row["uncertainty"], f"{label} uncertainty", smap.where("targets", i, "uncertainty"))
        if value.dimensionality != sigma.dimensionality:
            raise InputError(label, "uncertainty must have the dimension of the value",
                             f"{row['value']} vs {row['uncertainty']}", "give both in compatible units",
                             smap.where("targets", i, "uncertainty"))
        if not math.isfinite(value.magnitude):
            raise InputError(label, "value must be finite", row["value"], "give a number",
                             smap.where("targets", i, "value"))
        if not (sigma.magnitude > 0 and math.isfinite(sigma.magnitude)):
            raise InputError(label, "uncertainty must be > 0 and finite", row["uncertainty"],
                             "give the one-sigma uncertainty you justify", smap.where("targets", i, "uncertainty"))
        weight = row.get("weight", 1.0)
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not (weight >= 0 and math.isfinite(weight)):
            raise InputError(label, "weight must be a finite number >= 0", weight,
                             "use 1.0 (fitted) or 0 (reported only)", smap.where("targets", i, "weight"))
        condition, near = None, None
        if "condition" in row:
            cond = row["condition"]
            cwhere = smap.where("targets", i, "condition")
            if not isinstance(cond, dict) or set(cond) != {"brake_pressure", "ramp_speed"}:
                raise InputError(label, "condition must be a table with brake_pressure and ramp_speed", cond,
                                 'write condition = { brake_pressure = "8 bar", ramp_speed = "4 mm/s" }', cwhere)
            condition = (to_si(cond["brake_pressure"], "Pa", element=f"{label} condition.brake_pressure", source=cwhere),
                         to_si(cond["ramp_speed"], "m/s", element=f"{label} condition.ramp_speed", source=cwhere))
            if not all(math.isfinite(v) and v > 0 for v in condition):
                raise InputError(label, "condition values must be > 0", cond, "give the measured condition", cwhere)
        if "near" in row:
            near = to_si(row["near"], "Hz", element=f"{label} near", source=smap.where("targets", i, "near"))
        sensor = row.get("sensor", "")
        if not isinstance(sensor, str):
            raise InputError(label, "sensor must be a string", sensor, 'write sensor = "a3"',
                             smap.where("targets", i, "sensor"))
        targets.append(Target(name, row["feature"], str(row["value"]), str(row["uncertainty"]), float(weight),
                              str(row.get("group", "all")), str(row.get("source", "")),
                              str(row.get("justification", "")), where, condition, sensor, near))
    return TargetSet(str(head.get("name", Path(path).stem)), str(head.get("description", "")), str(path),
                     tuple(targets), dict(head.get("provenance", {})))


def bind_targets(target_set: TargetSet, features: dict[str, str], use=None, source: str | None = None) -> BoundTargets:
    """Convert ``target_set`` (optionally only the names in ``use``) to the units of ``features``."""
    chosen = list(target_set.targets)
    if use is not None:
        known = set(target_set.names)
        missing = [n for n in use if n not in known]
        if missing:
            raise InputError("targets.use", f"names must be targets of {target_set.path}", missing,
                             f"choose among {list(target_set.names)}", source)
        chosen = [t for t in chosen if t.name in set(use)]
    if not any(t.weight > 0 for t in chosen):
        raise InputError("targets", "at least one target needs weight > 0", [t.name for t in chosen],
                         "give a fitted target a positive weight", source)
    values, sigmas, units = [], [], []
    for t in chosen:
        if t.feature not in features:
            raise InputError(f"target '{t.name}'", f"feature must be one the model computes: {sorted(features)}",
                             t.feature, "choose a feature of this model or another target file", t.location)
        unit = features[t.feature]
        values.append(to_si(t.value, unit, element=f"target '{t.name}' value", source=t.location))
        sigmas.append(to_si(t.uncertainty, unit, element=f"target '{t.name}' uncertainty", source=t.location))
        units.append(unit)
    return BoundTargets(tuple(t.name for t in chosen), tuple(t.key for t in chosen), tuple(units),
                        tuple(values), tuple(sigmas), tuple(t.weight for t in chosen),
                        tuple(t.group for t in chosen))
