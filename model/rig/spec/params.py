"""Readable parameter paths into a rig spec: read one, or return a new spec with some replaced.

One table (:data:`GRAMMAR`) holds every path form with its SI unit, its physical rule, where its
value lives (for ``file:line`` in messages), how to read it and how to replace it. Paths (values SI,
or strings with a unit, e.g. ``"900 N/mm"``):

- ``body.<rigid|flex>.mass`` (kg), ``body.<rigid>.com.<x|y|z>`` (m), ``body.<rigid>.inertia.<xx|yy|zz>`` (kg*m^2)
- ``flex.<name>.modes`` (-), ``flex.<name>.stiffness_damping`` (s), ``flex.<name>.stiffness_scale`` (-),
  ``material.<name>.E`` (Pa), ``.density`` (kg/m^3), ``.nu`` (-)
- ``bushing.<B>.k.<x|y|z|rx|ry|rz>`` (N/m, N*m/rad), ``bushing.<B>.c.<...>`` (N*s/m, N*m*s/rad): the active set
- ``spring.<S>.k`` / ``.c``; ``wire.<length|preload|stiffness_coefficient|damping_coefficient>``
- ``chamber.force`` (N; a known transducer pressure scales with it), ``chamber.pressure`` (Pa, the transducer's
  reading; nan if the file has none);
  ``contact_law.<k|exponent|c_max|penetration_depth|tangential_stiffness|tangential_damping>``;
  ``friction.<mu_s|mu_d|v_s|v_d|slip_speed>``; ``drive.speed``
"""
from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable

import numpy as np

from core.errors import InputError
from core.units import to_si
from model.rig.spec import types as S

_R = dataclasses.replace
_AX = {a: i for i, a in enumerate(S.BUSHING_AXES)}
_XYZ = {a: i for i, a in enumerate("xyz")}
_INERTIA = {"xx": 0, "yy": 4, "zz": 8}


def _mp(d, key, value):
    return MappingProxyType({**d, key: value})


# -- element access: (spec, name) -> element and (spec, name, element) -> spec --------------------
def _rigid(spec, n):
    return spec.rigid[n]


def _set_rigid(spec, n, b):
    return _R(spec, rigid=_mp(spec.rigid, n, b))


def _flex(spec, n):
    return spec.flex[n]


def _set_flex(spec, n, f):
    return _R(spec, flex=_mp(spec.flex, n, f))


def _bushing(spec, n):
    return spec.bushing_values(n)


def _set_bushing(spec, n, vals):
    sets = dict(spec.bushing_sets)
    sets[spec.bushing_set] = _mp(sets[spec.bushing_set], n, vals)
    return _R(spec, bushing_sets=MappingProxyType(sets))


def _tuple_with(t, i, v):
    out = list(t)
    out[i] = v
    return tuple(out)


def _checked_inertia(J, path, source, effective: bool):
    """The 9-tuple inertia ``J`` if it is a body's inertia (:func:`model.rig.spec.load.check_inertia`:
    positive definite, and the triangle inequality unless the file declares ``effective_inertia``)."""
    from model.rig.spec.load import check_inertia

    check_inertia(J, f"parameter '{path}'", J[_INERTIA[path[-2:]]], source, effective)
    return tuple(J)


@dataclass(frozen=True)
class PathRule:
    """One path form: ``template`` parts ("<rigid>", "<flex>", ... placeholders, else literal), SI
    ``unit`` (a string or ``unit(spec, parts)``), physical ``rule`` ("> 0", ">= 0", "[0, 2]" (friction
    coefficients) or "finite"; a principal moment of inertia also keeps the tensor positive definite),
    ``element(spec, parts)`` (what holds the value; its ``source`` is the file:line),
    ``get(element, parts) -> float`` and ``put(spec, parts, element, value) -> spec``."""
    template: tuple[str, ...]
    unit: str | Callable
    rule: str
    element: Callable
    get: Callable
    put: Callable


def _names(spec, placeholder) -> tuple[str, ...]:
    return tuple({"<rigid>": spec.rigid, "<flex>": spec.flex, "<material>": spec.materials,
                  "<bushing>": spec.bushings, "<spring>": spec.springs, "<xyz>": _XYZ, "<inertia>": _INERTIA,
                  "<axis>": _AX}[placeholder])


def _scalar(section: str, key: str, unit, rule: str) -> PathRule:
    return PathRule((section, key), unit, rule, lambda s, p: getattr(s, p[0]), lambda e, p: float(getattr(e, p[1])),
                    lambda s, p, e, v: _R(s, **{p[0]: _R(e, **{p[1]: v})}))


def _bushing_unit(spec, p):
    rot = p[3].startswith("r")
    return {"k": "N*m/rad" if rot else "N/m", "c": "N*m*s/rad" if rot else "N*s/m"}[p[2]]


GRAMMAR: tuple[PathRule, ...] = (
    PathRule(("body", "<rigid>", "mass"), "kg", "> 0", lambda s, p: _rigid(s, p[1]), lambda e, p: e.mass,
             lambda s, p, e, v: _set_rigid(s, p[1], _R(e, mass=v))),
    PathRule(("body", "<rigid>", "com", "<xyz>"), "m", "finite", lambda s, p: _rigid(s, p[1]),
             lambda e, p: e.com[_XYZ[p[3]]],
             lambda s, p, e, v: _set_rigid(s, p[1], _R(e, com=_tuple_with(e.com, _XYZ[p[3]], v)))),
    PathRule(("body", "<rigid>", "inertia", "<inertia>"), "kg*m^2", "> 0", lambda s, p: _rigid(s, p[1]),
             lambda e, p: e.inertia[_INERTIA[p[3]]],
             lambda s, p, e, v: _set_rigid(s, p[1], _R(e, inertia=_checked_inertia(
                 _tuple_with(e.inertia, _INERTIA[p[3]], v), ".".join(p), e.source, e.effective_inertia)))),
    PathRule(("body", "<flex>", "mass"), "kg", "> 0", lambda s, p: _flex(s, p[1]), lambda e, p: e.mass,
             lambda s, p, e, v: _set_flex(s, p[1], _R(e, mass=v))),
    PathRule(("flex", "<flex>", "modes"), "", ">= 0", lambda s, p: _flex(s, p[1]), lambda e, p: float(e.modes),
             lambda s, p, e, v: _set_flex(s, p[1], _R(e, modes=int(round(v))))),
    *(PathRule(("flex", "<flex>", key), unit, rule, lambda s, p: _flex(s, p[1]), lambda e, p: float(getattr(e, p[2])),
               lambda s, p, e, v: _set_flex(s, p[1], _R(e, **{p[2]: v})))
      for key, unit, rule in (("stiffness_damping", "s", ">= 0"), ("stiffness_scale", "", "> 0"))),
    *(PathRule(("material", "<material>", key), unit, rule, lambda s, p: s.materials[p[1]],
               lambda e, p: float(getattr(e, p[2])),
               lambda s, p, e, v: _R(s, materials=_mp(s.materials, p[1], _R(e, **{p[2]: v}))))
      for key, unit, rule in (("E", "Pa", "> 0"), ("density", "kg/m^3", "> 0"), ("nu", "", "finite"))),
    *(PathRule(("bushing", "<bushing>", kc, "<axis>"), _bushing_unit, ">= 0", lambda s, p: _bushing(s, p[1]),
               lambda e, p: getattr(e, p[2])[_AX[p[3]]],
               lambda s, p, e, v: _set_bushing(s, p[1], _R(e, **{p[2]: _tuple_with(getattr(e, p[2]), _AX[p[3]], v)})))
      for kc in ("k", "c")),
    *(PathRule(("spring", "<spring>", kc), unit, ">= 0", lambda s, p: s.springs[p[1]], lambda e, p: getattr(e, p[2]),
               lambda s, p, e, v: _R(s, springs=_mp(s.springs, p[1], _R(e, **{p[2]: v}))))
      for kc, unit in (("k", "N/m"), ("c", "N*s/m"))),
    _scalar("wire", "length", "m", "> 0"),
    _scalar("wire", "preload", "N", ">= 0"),
    _scalar("wire", "stiffness_coefficient", "N", "> 0"),
    _scalar("wire", "damping_coefficient", "N*s/m^0.5", ">= 0"),
    PathRule(("chamber", "force"), "N", "> 0", lambda s, p: s.chamber, lambda e, p: float(e.force),
             lambda s, p, e, v: _R(s, chamber=_R(e, force=v, pressure=None if e.pressure is None
                                                 else e.pressure * v / e.force))),
    PathRule(("chamber", "pressure"), "Pa", "> 0", lambda s, p: s.chamber,
             lambda e, p: float("nan") if e.pressure is None else float(e.pressure),
             lambda s, p, e, v: _R(s, chamber=_R(e, pressure=v))),
    _scalar("contact_law", "k", lambda s, p: f"N/m^{s.contact_law.exponent:g}", "> 0"),
    _scalar("contact_law", "exponent", "", "> 0"),
    _scalar("contact_law", "c_max", "N*s/m", ">= 0"),
    _scalar("contact_law", "penetration_depth", "m", "> 0"),
    _scalar("contact_law", "tangential_stiffness", "N/m", "> 0"),
    _scalar("contact_law", "tangential_damping", "N*s/m", ">= 0"),
    _scalar("friction", "mu_s", "", "[0, 2]"),
    _scalar("friction", "mu_d", "", "[0, 2]"),
    _scalar("friction", "v_s", "m/s", "> 0"),
    _scalar("friction", "v_d", "m/s", "> 0"),
    _scalar("friction", "slip_speed", "m/s", "> 0"),
    _scalar("drive", "speed", "m/s", "> 0"),
)


def _matches(rule: PathRule, spec, parts) -> bool:
    if len(parts) != len(rule.template):
        return False
    return all(p in _names(spec, t) if t.startswith("<") else p == t for p, t in zip(parts, rule.template))


def parameter_paths(spec: S.RigSpec) -> list[str]:
    """Every addressable path of ``spec`` (for listings and suggestions), in grammar order."""
    out = []
    for rule in GRAMMAR:
        paths = [()]
        for t in rule.template:
            paths = [p + (n,) for p in paths for n in (_names(spec, t) if t.startswith("<") else (t,))]
        out += [".".join(p) for p in paths]
    return out


def _lookup(spec, path: str) -> tuple[PathRule, list[str]]:
    parts = path.split(".") if isinstance(path, str) else []
    for rule in GRAMMAR:
        if _matches(rule, spec, parts):
            return rule, parts
    close = difflib.get_close_matches(str(path), parameter_paths(spec), n=3, cutoff=0.5)
    hint = f"did you mean {', '.join(close)}?" if close else "see model.rig.spec.params for the path grammar"
    raise InputError("parameter path", "must address a number of the rig", path, hint, spec.path)


def _unit(rule: PathRule, spec, parts) -> str:
    return rule.unit(spec, parts) if callable(rule.unit) else rule.unit


def get_parameter(spec: S.RigSpec, path: str) -> tuple[float, str]:
    """Value (SI) and SI unit of ``path``."""
    rule, parts = _lookup(spec, path)
    return float(rule.get(rule.element(spec, parts), parts)), _unit(rule, spec, parts)


def physical_range(spec: S.RigSpec, path: str) -> tuple[float, float, bool, str]:
    """(low, high, low_open, rule text) of the values ``path`` can physically take (SI)."""
    rule, parts = _lookup(spec, path)
    return {"> 0": (0.0, np.inf, True, "> 0"), ">= 0": (0.0, np.inf, False, ">= 0"),
            "[0, 2]": (0.0, 2.0, False, "a friction coefficient in [0, 2]"),
            "finite": (-np.inf, np.inf, False, "finite")}[rule.rule]


def parameter_source(spec: S.RigSpec, path: str) -> str:
    """``file:line`` of the element ``path`` points into (the rig file if unknown)."""
    rule, parts = _lookup(spec, path)
    return getattr(rule.element(spec, parts), "source", "") or spec.path


def with_values(spec: S.RigSpec, values: dict) -> S.RigSpec:
    """A new spec with each ``path: value`` replaced (value SI float or a string with unit)."""
    for path, raw in values.items():
        rule, parts = _lookup(spec, path)
        element = rule.element(spec, parts)
        source = getattr(element, "source", "") or spec.path
        unit = _unit(rule, spec, parts)
        if path == "contact_law.tangential_stiffness" and (raw == "rigid" or raw == float("inf")):
            spec = _R(spec, contact_law=_R(spec.contact_law, tangential_stiffness=float("inf"),
                                           tangential_damping=0.0))   # the rigid pad lock: no damper either
            continue
        if path == "contact_law.tangential_damping" and not spec.contact_law.compliant_stick:
            raise InputError(f"parameter '{path}'", "needs a finite contact_law.tangential_stiffness (a rigid lock "
                             "has no damper)", raw, "set contact_law.tangential_stiffness in N/m first", source)
        v = to_si(raw, unit or "dimensionless", element=f"parameter '{path}'", source=source) if isinstance(raw, str) \
            else float(raw)
        ok = np.isfinite(v) and {"> 0": v > 0, ">= 0": v >= 0, "[0, 2]": 0 <= v <= 2, "finite": True}[rule.rule]
        if not ok:
            shown = "" if rule.rule == "finite" else rule.rule
            raise InputError(f"parameter '{path}'", f"must be {shown or 'finite'} {unit}".rstrip(), raw,
                             "give a physically possible value", source)
        spec = rule.put(spec, parts, element, v)
    return spec
