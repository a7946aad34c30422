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
``location`` and its ``story`` (what the thesis says about it). Its 1-3 numeric parameters are
:class:`EffectParameter` records (SI value, unit, physical bounds, scale) so a study can free them.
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
    the fields listed in :attr:`parameter_fields` with :attr:`units`, :attr:`bounds`, :attr:`scales`.
    """

    kind: ClassVar[str] = ""
    category: ClassVar[str] = ""
    story: ClassVar[str] = ""
    parameter_fields: ClassVar[tuple[str, ...]] = ()
    units: ClassVar[dict] = {}
    bounds: ClassVar[dict] = {}
    scales: ClassVar[dict] = {}
    meanings: ClassVar[dict] = {}
    reaches: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        for p in self.parameter_fields:
            v = getattr(self, p)
            lo, hi = self.bounds[p]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                unit = f" {self.units[p]}" if self.units[p] else ""
                raise InputError(f"effect '{self.name}' ({self.kind})", f"{p} must be a number in [{lo:g}, {hi:g}]"
                                 f"{unit}", v, f"give {p} within its physical bounds")

    # -- description --------------------------------------------------------------------------
    @property
    def location(self) -> str:
        return ""

    def parameters(self) -> tuple[EffectParameter, ...]:
        return tuple(EffectParameter(p, self.units[p], float(getattr(self, p)), *self.bounds[p],
                                     self.scales.get(p, "log"), self.meanings.get(p, ""))
                     for p in self.parameter_fields)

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
