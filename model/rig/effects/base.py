"""The effect protocol: an unmodelled physical effect added to a rig by composition.

An effect never edits the rig file. :func:`model.rig.compile.compile_rig` (``effects=...``) asks each
effect, in order, through the same hooks -- never by its type:

- :meth:`Effect.check` ``(spec)``: raise :class:`~core.errors.InputError` if the effect does not fit the
  rig (unknown body, joint, node);
- :meth:`Effect.transform_spec` ``(spec) -> spec``: a new spec (e.g. a grounded joint replaced by a
  bushing, a flexible body's stiffness scaled, the wire's damping changed);
- :meth:`Effect.attachments` ``(spec) -> endpoints``: flexible-body nodes the effect acts on (they
  become Craig-Bampton interface nodes);
- :meth:`Effect.mass_matrix` ``(spec, layout) -> (n_full, n_full) kg | None``: added inertia;
- :meth:`Effect.friction_law` ``(law, kind, spec) -> law``: the pad friction law of every analysis
  path (``kind`` = ``"adams"`` eq. 5.2, ``"regularized"``, ``"switch"``), built by
  :func:`model.rig.friction.rig_friction_law`.

Every effect has a ``name`` (unique among the effects of one model; its parameters are addressed as
``effect.<name>.<parameter>``), a registry ``kind``, a ``category`` from :data:`CATEGORIES`, a
``location`` and its ``story`` (what the thesis says about it). Each of its 1-3 numeric parameters is
declared once, in :attr:`Effect.parameter_specs`, as a :class:`ParameterSpec` (field name, SI unit,
physical bounds, scale, meaning together); :meth:`Effect.parameters` gives them with their values as
:class:`EffectParameter` records so a study can free them.
``reaches`` names the analysis paths (:data:`ANALYSIS_PATHS`) the effect changes; the tests check
both ways (a path it names changes, every other path stays bitwise the same), so a diagnosis can
tell which features an effect can explain.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

from core.errors import InputError

CATEGORIES = ("added_mass", "compliant_mount", "structural_stiffness", "friction_law", "pad_compliance",
              "wire_damping", "pressure_calibration", "pressure_distribution", "friction_variation", "structural_damping")

# what an effect can change: stick / slip linear states (modes), static pad load split, break-away
# wire force (model.rig.compile.statics), the pad friction law of any kind (and its peak, the static
# friction feature), the driven run with eq. 5.2 (smooth) and with the switch law (event-driven)
ANALYSIS_PATHS = ("stick_modes", "slip_modes", "pad_split", "break_away", "friction_law", "adams_run", "switch_run")
# every path but the friction law itself: what a change of the structure (or of the pads' contact) reaches
STRUCTURAL_PATHS = tuple(p for p in ANALYSIS_PATHS if p != "friction_law")


@dataclass(frozen=True)
class ParameterSpec:
    """The declaration of one numeric field ``name`` of an effect: its SI ``unit`` ("" for a factor),
    physical bounds [lower, upper] (SI), the optimizer's ``scale`` ("log" or "lin") and what it means."""
    name: str
    unit: str
    lower: float
    upper: float
    scale: str = "log"
    meaning: str = ""

    def __post_init__(self):
        if self.scale not in ("log", "lin"):
            raise ValueError(f"parameter {self.name}: scale must be 'log' or 'lin', not {self.scale!r}")
        if not self.lower <= self.upper:
            raise ValueError(f"parameter {self.name}: bounds must have lower <= upper, not {self.lower}, {self.upper}")

    @property
    def bounds(self) -> tuple[float, float]:
        return self.lower, self.upper

    def at(self, value: float) -> "EffectParameter":
        """The parameter with its SI ``value``."""
        return EffectParameter(self.name, self.unit, float(value), self.lower, self.upper, self.scale, self.meaning)


@dataclass(frozen=True)
class EffectParameter:
    """One parameter of an effect: ``value`` in the SI ``unit``, physical bounds [lower, upper] (SI),
    the optimizer's ``scale`` ("log" or "lin") and what it means."""
    name: str
    unit: str
    value: float
    lower: float
    upper: float
    scale: str = "log"
    meaning: str = ""


class Effect:
    """Base of every effect: default hooks that change nothing (see the module docstring).

    Subclasses are frozen dataclasses whose first field is ``name``; their numeric parameters are
    declared once, in :attr:`parameter_specs` (one :class:`ParameterSpec` per field, in order);
    :attr:`parameter_fields` (their names) is derived from it.
    """

    kind: ClassVar[str] = ""
    category: ClassVar[str] = ""
    story: ClassVar[str] = ""
    parameter_specs: ClassVar[tuple[ParameterSpec, ...]] = ()
    parameter_fields: ClassVar[tuple[str, ...]] = ()      # derived: the names of parameter_specs
    reaches: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        old = [k for k in ("parameter_fields", "units", "bounds", "scales", "meanings") if k in cls.__dict__]
        if old:   # the parallel dicts this replaced: one declaration per parameter
            raise TypeError(f"{cls.__name__}: declare parameters in parameter_specs (ParameterSpec), not {old}")
        names = tuple(p.name for p in cls.parameter_specs)
        if len(set(names)) != len(names):
            raise TypeError(f"{cls.__name__}: parameter names must be unique, not {names}")
        cls.parameter_fields = names

    @classmethod
    def parameter_spec(cls, parameter: str) -> ParameterSpec:
        """The declaration of ``parameter`` (KeyError if the effect has no such parameter)."""
        for p in cls.parameter_specs:
            if p.name == parameter:
                return p
        raise KeyError(parameter)

    def __post_init__(self):
        for spec in self.parameter_specs:
            p, v, lo, hi = spec.name, getattr(self, spec.name), spec.lower, spec.upper
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                unit = f" {spec.unit}" if spec.unit else ""
                raise InputError(f"effect '{self.name}' ({self.kind})", f"{p} must be a number in [{lo:g}, {hi:g}]"
                                 f"{unit}", v, f"give {p} within its physical bounds")

    # -- description --------------------------------------------------------------------------
    @property
    def location(self) -> str:
        return ""

    def parameters(self) -> tuple[EffectParameter, ...]:
        return tuple(spec.at(getattr(self, spec.name)) for spec in self.parameter_specs)

    def with_parameter(self, parameter: str, value: float) -> "Effect":
        if parameter not in self.parameter_fields:
            raise InputError(f"parameter 'effect.{self.name}.{parameter}'", f"must be one of the {self.kind} effect's "
                             f"parameters {list(self.parameter_fields)}", parameter, "use one of them")
        return dataclasses.replace(self, **{parameter: float(value)})

    def describe(self) -> dict:
        """JSON-ready description: name, kind, category, location, parameters {path: SI value}, story."""
        return {"effect": self.name, "kind": self.kind, "category": self.category, "location": self.location,
                "parameters": {f"effect.{self.name}.{p.name}": p.value for p in self.parameters()},
                "units": {f"effect.{self.name}.{p.name}": p.unit for p in self.parameters()},
                "story": self.story}

    # -- hooks --------------------------------------------------------------------------------
    def check(self, spec) -> None:
        """Raise InputError if the effect does not fit ``spec``."""

    def transform_spec(self, spec):
        return spec

    def attachments(self, spec) -> tuple[str, ...]:
        return ()

    def mass_matrix(self, spec, layout):
        return None

    def friction_law(self, law, kind: str, spec):
        return law


def build_registered(registry: dict, kind: str, name: str, fields: dict, what: str = "effect"):
    """An instance of ``registry[kind]`` named ``name`` with ``fields`` (SI); InputError for an unknown
    kind or fields that do not match the class."""
    if kind not in registry:
        raise InputError(f"{what} '{name}'", f"kind must be one of {sorted(registry)}", kind, f"choose a registered {what}")
    try:
        return registry[kind](name, **fields)
    except TypeError as exc:
        raise InputError(f"{what} '{name}' ({kind})", f"fields must match the {what}", sorted(fields),
                         f"see {registry[kind].__name__}: {exc}") from None
