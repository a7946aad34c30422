"""Effects written by a person: one ``--effect`` option or an effects file, units beside every number.

An effect is a kind (a library effect of :data:`model.rig.effects.EFFECTS`, or a higher-fidelity twin
of :data:`model.rig.effects.twins.TWINS` -- a twin is a truth to generate data from, never a
candidate), a name and its fields. Numeric parameters carry their unit (``mass = "0.8 kg"``,
``stiffness = "2e8 N/m"``; a dimensionless one is a bare number); body, node and joint names are
strings; a point is ``"(x, y, z) mm"``.

Command line (``calib data generate RIG --effect ...``), comma-separated ``field=value``, kind and
name first::

    --effect "kind=added_mass, name=bearing, body=knuckle.hub, mass=0.8 kg"
    --effect "kind=bearing_body, name=hub_bearing, node=knuckle.hub, mass=1.2 kg, radius=40 mm, stiffness=2e8 N/m"

File (``--effects FILE.toml``)::

    [[effect]]
    kind = "rig_frame"
    name = "frame"
    mass = "40 kg"
    clamp_stiffness = "5e7 N/m"
    clamp_damping = "2000 N*s/m"
"""
from __future__ import annotations

import dataclasses

from core.errors import InputError
from core.tomlsource import read_toml
from core.units import to_si
from model.rig.effects import EFFECTS
from model.rig.effects.twins import TWINS

KINDS = {**EFFECTS, **TWINS}


def _split(text: str) -> list[str]:
    """Split on commas outside parentheses (a point ``(x, y, z) mm`` stays whole)."""
    parts, depth, cur = [], 0, []
    for ch in text:
        depth += ch == "("
        depth -= ch == ")"
        if ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts if p.strip()]


def build_effect(fields: dict, element: str, source: str | None = None):
    """An effect (or twin) from ``{"kind", "name", field: value with unit}``; InputError naming ``element``."""
    from model.rig.spec.load import vector

    fields = dict(fields)
    kind, name = fields.pop("kind", None), fields.pop("name", None)
    if kind not in KINDS:
        raise InputError(element, f"kind must be one of {sorted(KINDS)}", kind, "name a library effect or a twin", source)
    if not isinstance(name, str) or not name.strip():
        raise InputError(element, "needs a name", name, 'add name = "..." (its parameters are effect.<name>.<param>)',
                         source)
    cls = KINDS[kind]
    known = [f.name for f in dataclasses.fields(cls) if f.name != "name"]
    out = {}
    for key, raw in fields.items():
        if key not in known:
            raise InputError(f"{element} ({kind})", f"fields must be among {known}", key, "drop or rename the field",
                             source)
        if key in cls.parameter_fields:
            unit = cls.parameter_spec(key).unit or "dimensionless"
            out[key] = to_si(raw, unit, element=f"{element} {key}", source=source)
        elif isinstance(raw, str) and raw.strip().startswith("("):
            out[key] = vector(raw, "m", f"{element} {key}", source or element)
        else:
            out[key] = raw
    try:
        return cls(name.strip(), **out)
    except TypeError as exc:
        raise InputError(f"{element} ({kind})", "needs its required fields", sorted(out), f"see {cls.__name__}: {exc}",
                         source) from None


def parse_effect_option(text: str):
    """One ``--effect "kind=..., name=..., field=value, ..."`` (module docstring)."""
    fields = {}
    for part in _split(text):
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise InputError("--effect", "must be comma-separated field=value items", part,
                             'write e.g. --effect "kind=added_mass, name=m, body=knuckle.hub, mass=0.8 kg"')
        fields[key.strip()] = value.strip().strip("'\"")
    return build_effect(fields, f"--effect '{text}'")


def load_effects_file(path) -> tuple:
    """The ``[[effect]]`` tables of a TOML file, in order (module docstring)."""
    data, smap = read_toml(path)
    rows = data.get("effect")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise InputError(f"effects file '{path}'", "must hold one or more [[effect]] tables", sorted(data),
                         'write [[effect]] kind = "..." name = "..."', smap.where())
    return tuple(build_effect(r, f"effect #{i + 1}", smap.where("effect", i)) for i, r in enumerate(rows))
