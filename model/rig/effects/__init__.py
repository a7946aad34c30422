"""Effects added to a rig by composition (protocol: :mod:`.base`; effects: :mod:`.library`; the
default candidates of a rig: :mod:`.candidates`; higher-fidelity twins: :mod:`.twins`; docs/effects.md).

``EFFECTS`` is the explicit registry ``kind -> class``; :func:`build_effect` makes one from a kind and
its fields (e.g. from a TOML table). Parameters of the effects of a model are addressed as
``effect.<name>.<parameter>`` (:func:`effect_parameters`, :func:`with_effect_values`).
"""
from __future__ import annotations

from core.errors import InputError
from model.rig.effects.base import ANALYSIS_PATHS, CATEGORIES, Effect, EffectParameter, ParameterSpec, build_registered
from model.rig.effects.library import (LIBRARY, AddedMass, CompliantFoundation, CompliantMount, FramedMount,
                                       FrictionLawOverride, FrictionLevels, MemberStiffness, PadCompliance,
                                       PressureCalibration, PressureCentroid, PressureLaw, SlipVelocityDecay,
                                       StructuralDamping, StructuralStiffness, WireDamping)

EFFECTS: dict[str, type[Effect]] = {cls.kind: cls for cls in LIBRARY}

PREFIX = "effect."


def build_effect(kind: str, name: str, **fields) -> Effect:
    """An effect of the registered ``kind`` named ``name`` with ``fields`` (SI)."""
    return build_registered(EFFECTS, kind, name, fields)


def check_effects(spec, effects) -> tuple[Effect, ...]:
    """The effects as a tuple, names unique, each checked against ``spec`` as the effects before it
    left it (so two effects that replace the same joint are an error, not a crash)."""
    effects = tuple(effects)
    seen = set()
    for e in effects:
        if not isinstance(e, Effect):
            raise InputError("effect", "must follow the effect protocol (model.rig.effects.Effect)", type(e).__name__,
                             f"use one of {sorted(EFFECTS)}")
        if e.name in seen:
            raise InputError(f"effect '{e.name}'", "names must be unique among a model's effects", e.name,
                             "rename one of them")
        seen.add(e.name)
        e.check(spec)
        spec = e.transform_spec(spec)
    return effects


def apply_transforms(spec, effects):
    """``spec`` with every effect's :meth:`~Effect.transform_spec` applied, in order."""
    for e in effects:
        spec = e.transform_spec(spec)
    return spec


def effect_parameters(effects) -> dict[str, EffectParameter]:
    """``{"effect.<name>.<parameter>": EffectParameter}`` of every effect, in order."""
    return {f"{PREFIX}{e.name}.{p.name}": p for e in effects for p in e.parameters()}


def split_values(values: dict) -> tuple[dict, dict]:
    """(rig paths, effect paths) of a ``{path: value}`` dict."""
    rig = {k: v for k, v in values.items() if not k.startswith(PREFIX)}
    return rig, {k: v for k, v in values.items() if k.startswith(PREFIX)}


def with_effect_values(effects, values: dict) -> tuple[Effect, ...]:
    """The effects with ``{"effect.<name>.<parameter>": SI value}`` replaced."""
    effects = list(effects)
    names = {e.name: i for i, e in enumerate(effects)}
    for path, value in values.items():
        name, _, parameter = path[len(PREFIX):].rpartition(".")   # names may hold dots (mass@knuckle.hub)
        if not path.startswith(PREFIX) or name not in names:
            raise InputError("parameter path", f"must be effect.<name>.<parameter> of an effect of the model "
                             f"{sorted(names)}", path, "name an effect the model has")
        i = names[name]
        effects[i] = effects[i].with_parameter(parameter, value)
    return tuple(effects)


__all__ = ["ANALYSIS_PATHS", "AddedMass", "CATEGORIES", "CompliantFoundation", "CompliantMount", "EFFECTS", "Effect",
           "EffectParameter", "FramedMount", "ParameterSpec", "FrictionLawOverride", "FrictionLevels", "MemberStiffness", "PadCompliance",
           "PressureCalibration", "PressureCentroid", "PressureLaw", "SlipVelocityDecay", "StructuralDamping",
           "StructuralStiffness", "WireDamping", "apply_transforms",
           "build_effect", "check_effects", "effect_parameters", "split_values", "with_effect_values"]
