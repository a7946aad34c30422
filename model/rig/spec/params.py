"""Readable parameter paths into a rig spec: read one, or return a new spec with some replaced.

Paths (values SI, or strings with a unit, e.g. ``"900 N/mm"``):

- ``body.<rigid|flex>.mass`` (kg), ``body.<rigid>.com.<x|y|z>`` (m), ``body.<rigid>.inertia.<xx|yy|zz>`` (kg*m^2)
- ``flex.<name>.modes`` (-), ``flex.<name>.stiffness_damping`` (s), ``flex.<name>.stiffness_scale`` (-), ``material.<name>.E`` (Pa), ``.density``
- ``bushing.<B>.k.<x|y|z|rx|ry|rz>`` (N/m, N*m/rad), ``bushing.<B>.c.<...>`` (N*s/m, N*m*s/rad): the active set
- ``spring.<S>.k`` / ``.c``; ``wire.<length|preload|stiffness_coefficient|damping_coefficient>``
- ``chamber.force``; ``contact_law.<k|exponent|c_max|penetration_depth|tangential_stiffness|tangential_damping>``;
  ``friction.<mu_s|mu_d|v_s|v_d|slip_speed>``; ``drive.speed``
"""
from __future__ import annotations

import dataclasses
import difflib
from types import MappingProxyType

import numpy as np

from core.errors import InputError
from model.rig.spec import types as S
from core.units import to_si

_AX = {a: i for i, a in enumerate(S.BUSHING_AXES)}
_SCALAR_UNITS = {
    "wire": {"length": "m", "preload": "N", "stiffness_coefficient": "N", "damping_coefficient": "N*s/m^0.5"},
    "chamber": {"force": "N"},
    "contact_law": {"exponent": "", "c_max": "N*s/m", "penetration_depth": "m", "tangential_stiffness": "N/m",
                    "tangential_damping": "N*s/m"},
    "friction": {"mu_s": "", "mu_d": "", "v_s": "m/s", "v_d": "m/s", "slip_speed": "m/s"},
    "drive": {"speed": "m/s"},
}
_INERTIA = {"xx": 0, "yy": 4, "zz": 8}
_NONNEG = True


def _unit(spec: S.RigSpec, path: str) -> str:
    p = path.split(".")
    head = p[0]
    if head == "body" and len(p) >= 3:
        if p[2] == "mass" and len(p) == 3:
            return "kg"
        if p[2] == "com" and len(p) == 4:
            return "m"
        if p[2] == "inertia" and len(p) == 4:
            return "kg*m^2"
    if head == "flex" and len(p) == 3:
        return {"modes": "", "stiffness_damping": "s", "stiffness_scale": ""}.get(p[2], "?")
    if head == "material" and len(p) == 3:
        return {"E": "Pa", "density": "kg/m^3", "nu": ""}.get(p[2], "?")
    if head == "bushing" and len(p) == 4 and p[3] in _AX:
        rot = p[3].startswith("r")
        return {"k": "N*m/rad" if rot else "N/m", "c": "N*m*s/rad" if rot else "N*s/m"}.get(p[2], "?")
    if head == "spring" and len(p) == 3:
        return {"k": "N/m", "c": "N*s/m"}.get(p[2], "?")
    if head == "contact_law" and len(p) == 2 and p[1] == "k":
        return f"N/m^{spec.contact_law.exponent:g}"
    if head in _SCALAR_UNITS and len(p) == 2:
        return _SCALAR_UNITS[head].get(p[1], "?")
    return "?"


def parameter_paths(spec: S.RigSpec) -> list[str]:
    """Every addressable path of ``spec`` (for listings and suggestions)."""
    out = []
    for n in spec.rigid:
        out += [f"body.{n}.mass"] + [f"body.{n}.com.{a}" for a in "xyz"] + [f"body.{n}.inertia.{a}" for a in _INERTIA]
    for n in spec.flex:
        out += [f"body.{n}.mass", f"flex.{n}.modes", f"flex.{n}.stiffness_damping", f"flex.{n}.stiffness_scale"]
    for n in spec.materials:
        out += [f"material.{n}.E", f"material.{n}.density", f"material.{n}.nu"]
    for b in spec.bushings:
        out += [f"bushing.{b}.{kc}.{a}" for kc in "kc" for a in S.BUSHING_AXES]
    for s in spec.springs:
        out += [f"spring.{s}.k", f"spring.{s}.c"]
    out += ["contact_law.k"] + [f"{h}.{k}" for h, ks in _SCALAR_UNITS.items() for k in ks]
    return out


def _unknown(spec, path):
    close = difflib.get_close_matches(path, parameter_paths(spec), n=3, cutoff=0.5)
    hint = f"did you mean {', '.join(close)}?" if close else "see model.rig.spec.params for the path grammar"
    return InputError("parameter path", "must address a number of the rig", path, hint, spec.path)


def get_parameter(spec: S.RigSpec, path: str) -> tuple[float, str]:
    """Value (SI) and SI unit of ``path``."""
    unit = _unit(spec, path)
    if unit == "?":
        raise _unknown(spec, path)
    p = path.split(".")
    try:
        if p[0] == "body":
            if p[1] in spec.rigid:
                b = spec.rigid[p[1]]
                return ({"mass": lambda: b.mass, "com": lambda: b.com["xyz".index(p[3])],
                         "inertia": lambda: b.inertia[_INERTIA[p[3]]]}[p[2]](), unit)
            return spec.flex[p[1]].mass, unit
        if p[0] == "flex":
            return float(getattr(spec.flex[p[1]], p[2])), unit
        if p[0] == "material":
            return float(getattr(spec.materials[p[1]], p[2])), unit
        if p[0] == "bushing":
            v = spec.bushing_values(p[1])
            return getattr(v, p[2])[_AX[p[3]]], unit
        if p[0] == "spring":
            return getattr(spec.springs[p[1]], p[2]), unit
        return float(getattr(getattr(spec, p[0]), p[1])), unit
    except (KeyError, ValueError, IndexError):
        raise _unknown(spec, path) from None


def _source(spec: S.RigSpec, p: list[str]) -> str:
    """file:line of the element a path points into (the file itself if unknown)."""
    try:
        if p[0] == "body":
            return (spec.rigid.get(p[1]) or spec.flex[p[1]]).source
        if p[0] == "flex":
            return spec.flex[p[1]].source
        if p[0] == "material":
            return spec.materials[p[1]].source
        if p[0] == "bushing":
            return spec.bushing_values(p[1]).source
        if p[0] == "spring":
            return spec.springs[p[1]].source
        return getattr(spec, p[0]).source
    except (KeyError, AttributeError):
        return spec.path


def _value(spec, path, value, unit) -> float:
    if isinstance(value, str):
        return to_si(value, unit or "dimensionless", element=f"parameter '{path}'", source=_source(spec, path.split(".")))
    return float(value)


def with_values(spec: S.RigSpec, values: dict) -> S.RigSpec:
    """A new spec with each ``path: value`` replaced (value SI float or a string with unit)."""
    for path, raw in values.items():
        get_parameter(spec, path)   # unknown paths fail here
        unit = _unit(spec, path)
        if path == "contact_law.tangential_stiffness" and (raw == "rigid" or raw == float("inf")):
            spec = _replace(spec, path.split("."), float("inf"))   # the rigid pad lock: no damper either
            spec = _replace(spec, ["contact_law", "tangential_damping"], 0.0)
            continue
        if path == "contact_law.tangential_damping" and not spec.contact_law.compliant_stick:
            raise InputError(f"parameter '{path}'", "needs a finite contact_law.tangential_stiffness (a rigid lock has no damper)",
                             raw, "set contact_law.tangential_stiffness in N/m first", _source(spec, path.split(".")))
        v = _value(spec, path, raw, unit)
        p = path.split(".")
        positive = p[-1] in ("mass", "E", "density", "length", "modes", "xx", "yy", "zz", "speed", "exponent",
                             "penetration_depth", "v_s", "v_d", "slip_speed", "force", "stiffness_coefficient",
                             "stiffness_scale", "tangential_stiffness") or \
            (p[0] == "contact_law" and p[1] == "k")
        if (positive and not v > 0 and not (p[-1] == "modes" and v == 0)) or (not np.isfinite(v)) or \
                (v < 0 and p[0] in ("bushing", "spring", "friction", "contact_law", "wire", "flex")):
            raise InputError(f"parameter '{path}'", f"must be {'> 0' if positive else '>= 0'} {unit}".rstrip(), raw,
                             "give a physically possible value", _source(spec, p))
        spec = _replace(spec, p, v)
    return spec


def _mp(d: dict, key, value):
    new = dict(d)
    new[key] = value
    return MappingProxyType(new)


def _replace(spec: S.RigSpec, p: list[str], v: float) -> S.RigSpec:
    R = dataclasses.replace
    if p[0] == "body" and p[1] in spec.rigid:
        b = spec.rigid[p[1]]
        if p[2] == "mass":
            b = R(b, mass=v)
        elif p[2] == "com":
            com = list(b.com)
            com["xyz".index(p[3])] = v
            b = R(b, com=tuple(com))
        else:
            J = list(b.inertia)
            J[_INERTIA[p[3]]] = v
            if np.linalg.eigvalsh(np.reshape(J, (3, 3))).min() <= 0:
                raise InputError(f"parameter 'body.{p[1]}.inertia.{p[3]}'", "inertia must stay positive definite", v,
                                 "give a larger principal moment", _source(spec, p))
            b = R(b, inertia=tuple(J))
        return R(spec, rigid=_mp(spec.rigid, p[1], b))
    if p[0] in ("body", "flex"):
        f = spec.flex[p[1]]
        f = R(f, mass=v) if p[0] == "body" else R(f, **{p[2]: int(round(v)) if p[2] == "modes" else v})
        return R(spec, flex=_mp(spec.flex, p[1], f))
    if p[0] == "material":
        return R(spec, materials=_mp(spec.materials, p[1], R(spec.materials[p[1]], **{p[2]: v})))
    if p[0] == "bushing":
        vals = spec.bushing_values(p[1])
        arr = list(getattr(vals, p[2]))
        arr[_AX[p[3]]] = v
        sets = dict(spec.bushing_sets)
        sets[spec.bushing_set] = _mp(sets[spec.bushing_set], p[1], R(vals, **{p[2]: tuple(arr)}))
        return R(spec, bushing_sets=MappingProxyType(sets))
    if p[0] == "spring":
        return R(spec, springs=_mp(spec.springs, p[1], R(spec.springs[p[1]], **{p[2]: v})))
    return R(spec, **{p[0]: R(getattr(spec, p[0]), **{p[1]: v})})
