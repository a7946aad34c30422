"""Load and validate a rig description (TOML) into a frozen :class:`~model.rig.spec.RigSpec`.

Every number carries its unit (parsed with :func:`core.units.to_si`); vectors are written
``"(x, y, z) unit"``. ``tomllib`` gives no line numbers; an error's ``file:line`` comes from
:class:`core.tomlsource.SourceMap` (the element's table header ``[bushing.B3]``, then the key inside it).
"""
from __future__ import annotations

import difflib
import re
import tomllib
from importlib import resources
from pathlib import Path
from types import MappingProxyType

import numpy as np

from core.errors import InputError
from core.tomlsource import SourceMap
from model.rig.spec import types as S
from core.units import to_si

_VEC = re.compile(r"^\s*\(([^)]*)\)\s*(.*)$")
FRICTION_COEFFICIENT_MAX = 2.0   # physical range of a friction coefficient: [0, 2]


class _Source:
    """``file:line`` of an element (``"bushing.B3"``) or of a key inside it, by :class:`core.tomlsource.SourceMap`;
    an element the file does not have points to line 1."""

    def __init__(self, path: str, text: str):
        self.path, self._map = path, SourceMap.from_text(text, path, unknown_line=1)

    def line(self, header: str, *keys) -> str:
        return self._map.where(*header.split("."), *keys)


def packaged_rig(name: str = "thesis") -> Path:
    """Path of a rig file shipped with the package (``thesis`` -> ``model/rigs/thesis_rig.toml``)."""
    return Path(str(resources.files("model") / "rigs" / f"{name}_rig.toml"))


def resolve_rig(rig: str | Path) -> Path:
    """A path, or the name of a packaged rig."""
    p = Path(rig)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise InputError("rig file", "must exist", str(rig), "give a path to a .toml rig file or 'thesis'")
        return p
    q = packaged_rig(str(rig))
    if not q.exists():
        raise InputError("rig", "must be a .toml path or a packaged rig name", str(rig), "use 'thesis'")
    return q


def load_rig(path: str | Path, bushings: str = "nominal") -> S.RigSpec:
    """Read, convert to SI and validate a rig file; ``bushings`` selects the active bushing set."""
    from core.tomlsource import read_text

    path = resolve_rig(path)
    text = read_text(path)
    src = _Source(str(path), text)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"rig file {path}", "must be valid TOML", str(exc), "fix the syntax at the position given") from None
    return _Builder(doc, src).build(bushings)


def vector(text, unit: str, element: str, source: str, n: int = 3) -> tuple[float, ...]:
    """Parse ``"(1, 2, 3) mm"`` (or a direction ``"(0, 1, 0)"`` when ``unit`` is ``""``) into SI floats."""
    m = _VEC.match(str(text)) if isinstance(text, str) else None
    if m is None:
        raise InputError(element, f"must be a vector '({', '.join(['v'] * n)}) {unit}'".rstrip(), text,
                         f'write it as "(1, 2, 3) {unit}"'.replace(" \"", "\""), source)
    try:
        nums = [float(x) for x in m.group(1).split(",")]
    except ValueError:
        raise InputError(element, "vector entries must be numbers", text, "write numbers separated by commas", source) from None
    if len(nums) != n:
        raise InputError(element, f"must have {n} entries", text, f"give {n} comma-separated numbers", source)
    if not all(np.isfinite(nums)):
        raise InputError(element, "vector entries must be finite numbers (no nan or inf)", text,
                         "give a finite number for every entry", source)
    unit_text = m.group(2).strip()
    if not unit:
        if unit_text:
            raise InputError(element, "a direction has no unit", text, "drop the unit", source)
        return tuple(nums)
    factor = to_si(f"1 {unit_text}" if unit_text else 1.0, unit, element=element, source=source)
    return tuple(v * factor for v in nums)


def check_inertia(J, element: str, shown, source: str, effective: bool = False) -> None:
    """An inertia tensor (3x3, kg*m^2) must be positive definite and, for a real body, its principal
    moments must satisfy the triangle inequality (each at most the sum of the other two; 1e-9 relative
    for rounding). ``effective``: the file declares a lumped inertia (``effective_inertia = true``), which
    only has to be positive definite."""
    moments = np.sort(np.linalg.eigvalsh(np.asarray(J, dtype=float).reshape(3, 3)))
    if moments[0] <= 0:
        raise InputError(element, "must be positive definite", shown,
                         "check Ixx, Iyy, Izz > 0 and the products of inertia", source)
    if not effective and moments[0] + moments[1] < moments[2] * (1 - 1e-9):
        raise InputError(element, "principal moments must satisfy the triangle inequality (I1 + I2 >= I3, as for "
                         "any real body)", tuple(float(f"{m:.6g}") for m in moments),
                         "give moments a body can have, or declare a lumped inertia with effective_inertia = true "
                         "and say why", source)


def unit_direction(text, element: str, source: str) -> S.Vec3:
    v = np.array(vector(text, "", element, source))
    n = np.linalg.norm(v)
    if n == 0:
        raise InputError(element, "direction must be non-zero", text, "give a non-zero vector", source)
    return tuple(v / n)


class _Builder:
    def __init__(self, doc: dict, src: _Source):
        self.doc, self.src = doc, src
        self._check_keys()

    def _unknown(self, table: dict, kind: str, header: str, inside: tuple = ()):
        for key in table:
            if key not in S.FILE_KEYS[kind]:
                close = difflib.get_close_matches(key, sorted(S.FILE_KEYS[kind]), n=1)
                hint = f"did you mean '{close[0]}'?" if close else f"allowed: {', '.join(sorted(S.FILE_KEYS[kind]))}"
                where = self.src.line(header, *inside, key) if header else self.src.line(key)
                raise InputError(f"[{header}]" if header else "rig file", "unknown key", key, hint, where)

    def _check_keys(self):
        d = self.doc
        self._unknown(d, "", "")
        for kind in ("rig", "wire", "chamber", "drive", "contact_law", "friction"):
            if isinstance(d.get(kind), dict):
                self._unknown(d[kind], kind, kind)
        for kind in ("material", "rigid", "flex", "joint", "bushing", "spring", "contact", "sensor"):
            for name, t in d.get(kind, {}).items():
                if isinstance(t, dict):
                    self._unknown(t, kind, f"{kind}.{name}")
                    if kind == "flex":
                        for i, m in enumerate(t.get("members", [])):
                            self._unknown(m, "member", f"flex.{name}", ("members", i))
        for sname, tab in d.get("bushing_set", {}).items():
            for b, t in tab.items():
                if isinstance(t, dict):
                    self._unknown(t, "bushing_set", f"bushing_set.{sname}.{b}")

    def _get(self, table: dict, key: str, header: str, required: bool = True, default=None):
        if key not in table:
            if required:
                raise InputError(f"{header}", f"needs key '{key}'", None, f"add '{key} = ...'", self.src.line(header))
            return default
        return table[key]

    def q(self, table, key, unit, header, required=True, default=None, positive=False, nonneg=False):
        raw = self._get(table, key, header, required, default)
        if raw is None:
            return None
        loc = self.src.line(header, key)
        val = to_si(raw, unit, element=f"{header}.{key}", source=loc)
        if positive and not val > 0:
            raise InputError(f"{header}.{key}", f"must be > 0 {unit}", raw, "give a positive value", loc)
        if nonneg and val < 0:
            raise InputError(f"{header}.{key}", f"must be >= 0 {unit}", raw, "give a non-negative value", loc)
        return val

    def number(self, table, key, header) -> float:
        """A plain (dimensionless, finite) number."""
        return to_si(self._get(table, key, header), "dimensionless", element=f"{header}.{key}",
                     source=self.src.line(header, key))

    def integer(self, table, key, header) -> int:
        raw = self._get(table, key, header)
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise InputError(f"{header}.{key}", "must be an integer", raw, f"write e.g. {key} = 6",
                             self.src.line(header, key))
        return raw

    def coefficient(self, table, key, header) -> float:
        """A friction coefficient: a number in [0, 2] (no dry friction pair exceeds 2)."""
        raw = self._get(table, key, header)
        loc = self.src.line(header, key)
        val = to_si(raw, "dimensionless", element=f"{header}.{key}", source=loc)
        if not 0 <= val <= FRICTION_COEFFICIENT_MAX:
            raise InputError(f"{header}.{key}", f"must be a friction coefficient in [0, {FRICTION_COEFFICIENT_MAX:g}]",
                             raw, "give e.g. 0.35", loc)
        return val

    def vec(self, table, key, unit, header, required=True):
        raw = self._get(table, key, header, required)
        if raw is None:
            return None
        return vector(raw, unit, f"{header}.{key}", self.src.line(header, key))

    def build(self, bushing_set: str) -> S.RigSpec:
        d = self.doc
        for key in ("rig", "rigid", "flex", "joint", "bushing", "bushing_set", "wire", "chamber", "drive",
                    "contact", "contact_law", "friction", "sensor"):
            if key not in d:
                raise InputError(f"rig file {self.src.path}", f"needs a [{key}] section", None,
                                 f"add the [{key}] section (see model/rigs/thesis_rig.toml)", f"{self.src.path}:1")
        materials = {n: self.material(n, t) for n, t in d.get("material", {}).items()}
        rigid = {n: self.rigid(n, t) for n, t in d["rigid"].items()}
        flex = {n: self.flex(n, t, materials) for n, t in d["flex"].items()}
        clash = set(rigid) & set(flex) | ({"ground"} & (set(rigid) | set(flex)))
        if clash:
            n = sorted(clash)[0]
            raise InputError(f"body '{n}'", "names must be unique and not 'ground'", n, "rename one of them",
                             self.src.line(f"rigid.{n}") if n in rigid else self.src.line(f"flex.{n}"))
        self._rigid, self._flex = rigid, flex
        joints = {n: self.joint(n, t) for n, t in d["joint"].items()}
        bushings = {n: self.bushing(n, t) for n, t in d["bushing"].items()}
        sets = {s: {b: self.bushing_values(s, b, t) for b, t in tab.items()} for s, tab in d["bushing_set"].items()}
        # a bushing's own k/kr/c/cr are its values in every set that does not list it (a bushing added
        # to a rig copy needs no edit of every set)
        defaults = {b: self.bushing_values(None, b, t) for b, t in d["bushing"].items()
                    if isinstance(t, dict) and any(k in t for k in ("k", "kr", "c", "cr"))}
        for s, vals in sets.items():
            for b in set(defaults) - set(vals):
                vals[b] = defaults[b]
            missing = sorted(set(bushings) - set(vals))
            if missing:
                raise InputError(f"bushing_set '{s}'", "must give values for every bushing", missing,
                                 f"add {missing[0]} = {{ k = ..., kr = ..., c = ..., cr = ... }}, or give the bushing "
                                 f"its own k, kr, c, cr in [bushing.{missing[0]}]", self.src.line(f"bushing_set.{s}"))
        if bushing_set not in sets:
            raise InputError("bushings", f"must be one of {sorted(sets)}", bushing_set,
                             "choose a set defined in [bushing_set]; a calibrated set is applied with "
                             "--parameters FILE|STUDY")
        springs = {n: self.spring(n, t) for n, t in d.get("spring", {}).items()}
        contacts = {n: self.contact(n, t) for n, t in d["contact"].items()}
        spec = S.RigSpec(
            name=str(d["rig"].get("name", Path(self.src.path).stem)), path=self.src.path,
            materials=MappingProxyType(materials), rigid=MappingProxyType(rigid), flex=MappingProxyType(flex),
            joints=MappingProxyType(joints), bushings=MappingProxyType(bushings),
            bushing_sets=MappingProxyType({k: MappingProxyType(v) for k, v in sets.items()}),
            springs=MappingProxyType(springs), wire=self.wire(d["wire"]), chamber=self.chamber(d["chamber"]),
            drive=self.drive(d["drive"], joints), contacts=MappingProxyType(contacts),
            contact_law=self.contact_law(d["contact_law"]), friction=self.friction(d["friction"]),
            sensors=MappingProxyType({n: self.sensor(n, t) for n, t in d["sensor"].items()}),
            bushing_set=bushing_set)
        return spec

    def material(self, n, t):
        h = f"material.{n}"
        nu = self.number(t, "nu", h)
        if not -1 < nu < 0.5:
            raise InputError(f"{h}.nu", "Poisson's ratio must be in (-1, 0.5)", t["nu"], "give e.g. 0.3 (steel)",
                             self.src.line(h, "nu"))
        return S.Material(n, self.q(t, "E", "Pa", h, positive=True), nu,
                          self.q(t, "density", "kg/m^3", h, positive=True), self.src.line(h))

    def rigid(self, n, t):
        h = f"rigid.{n}"
        iner = vector(self._get(t, "inertia", h), "kg*m^2", f"{h}.inertia", self.src.line(h, "inertia"), n=6)
        ixx, iyy, izz, ixy, ixz, iyz = iner
        J = np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]])
        effective = t.get("effective_inertia", False)
        if not isinstance(effective, bool):
            raise InputError(f"{h}.effective_inertia", "must be true or false", effective,
                             "write effective_inertia = true", self.src.line(h, "effective_inertia"))
        check_inertia(J, f"rigid body '{n}' inertia", iner, self.src.line(h, "inertia"), effective)
        return S.RigidBody(n, self.q(t, "mass", "kg", h, positive=True), self.vec(t, "com", "m", h),
                           tuple(J.ravel()), self.src.line(h), effective)

    def flex(self, n, t, materials):
        h = f"flex.{n}"
        mat = str(self._get(t, "material", h))
        if mat not in materials:
            raise InputError(f"flexible body '{n}'", f"material must be one of {sorted(materials)}", mat,
                             "add a [material.<name>] table or fix the name", self.src.line(h, "material"))
        nodes_t = self._get(t, "nodes", h)
        nodes = tuple((k, vector(v, "m", f"{h}.nodes.{k}", self.src.line(h, "nodes"))) for k, v in nodes_t.items())
        members = []
        for i, m in enumerate(self._get(t, "members", h)):
            loc = self.src.line(h, "members")
            el = f"{h}.members[{i}]"
            for key in ("from", "to"):
                if m.get(key) not in nodes_t:
                    raise InputError(el, f"'{key}' must name a node of {n}", m.get(key), f"use one of {sorted(nodes_t)}", loc)
            kind = m.get("section")
            if kind not in S.SECTION_KINDS:
                raise InputError(el, f"section must be one of {sorted(S.SECTION_KINDS)}", kind, "pick a section kind", loc)
            dims = []
            for key in S.SECTION_KINDS[kind]:
                if key not in m:
                    raise InputError(el, f"a {kind} section needs '{key}'", None, f'add {key} = "10 mm"', loc)
                v = to_si(m[key], "m", element=f"{el}.{key}", source=loc)
                if v <= 0:
                    raise InputError(f"{el}.{key}", "must be > 0 m", m[key], "give a positive dimension", loc)
                dims.append((key, v))
            ne = m.get("elements", 1)
            if isinstance(ne, bool) or not isinstance(ne, int):
                raise InputError(f"{el}.elements", "must be an integer", ne, "write e.g. elements = 4", loc)
            if ne < 1:
                raise InputError(f"{el}.elements", "must be >= 1", ne, "use 1 or more elements", loc)
            up = unit_direction(m["up"], f"{el}.up", loc) if "up" in m else None
            members.append(S.Member(m["from"], m["to"], kind, tuple(dims), ne, up))
        modes = self.integer(t, "modes", h)
        if modes < 0:
            raise InputError(f"{h}.modes", "must be >= 0", modes, "give the number of retained modes", self.src.line(h, "modes"))
        return S.FlexBody(n, mat, self.q(t, "mass", "kg", h, positive=True), modes,
                          self.q(t, "stiffness_damping", "s", h, required=False, default="0 s", nonneg=True),
                          nodes, tuple(members), self.src.line(h),
                          float(self.q(t, "stiffness_scale", "", h, required=False, default=1.0, positive=True)))

    def endpoint(self, value, header, key):
        loc = self.src.line(header, key)
        v = str(value)
        if v == "ground" or v in self._rigid:
            return v
        body, _, node = v.partition(".")
        if body in self._flex and node in dict(self._flex[body].nodes):
            return v
        if body in self._flex:
            raise InputError(f"{header}.{key}", f"node must be one of {sorted(dict(self._flex[body].nodes))}", v,
                             "name an existing node of that flexible body", loc)
        raise InputError(f"{header}.{key}", "must be 'ground', a rigid body or '<flex>.<node>'", v,
                         "use a body defined in [rigid] or [flex]", loc)

    def _at(self, t, h, a, b, key="at"):
        if key in t:
            return self.vec(t, key, "m", h)
        for e in (a, b):
            if "." in e:
                body, node = e.split(".", 1)
                return self._flex[body].node(node)
        raise InputError(h, f"needs '{key}' when no end is a flexible node", None, f'add {key} = "(x, y, z) mm"', self.src.line(h))

    def joint(self, n, t):
        h = f"joint.{n}"
        typ = self._get(t, "type", h)
        if typ not in S.JOINT_TYPES:
            raise InputError(f"joint '{n}'", f"type must be one of {list(S.JOINT_TYPES)}", typ, "pick a joint type", self.src.line(h, "type"))
        a, b = self.endpoint(self._get(t, "a", h), h, "a"), self.endpoint(self._get(t, "b", h), h, "b")
        axis = None
        if typ in ("revolute", "cylindrical", "translational"):
            axis = unit_direction(self._get(t, "axis", h), f"{h}.axis", self.src.line(h, "axis"))
        return S.Joint(n, typ, a, b, self._at(t, h, a, b) if typ != "fixed" or "at" in t or "." in a + b
                       else (0.0, 0.0, 0.0), axis, self.src.line(h))

    def bushing(self, n, t):
        h = f"bushing.{n}"
        a, b = self.endpoint(self._get(t, "a", h), h, "a"), self.endpoint(self._get(t, "b", h), h, "b")
        z = np.array(unit_direction(self._get(t, "z_axis", h), f"{h}.z_axis", self.src.line(h, "z_axis")))
        x0 = np.array(unit_direction(self._get(t, "x_axis", h), f"{h}.x_axis", self.src.line(h, "x_axis")))
        x = x0 - z * (x0 @ z)
        if np.linalg.norm(x) < 1e-6:
            raise InputError(f"{h}.x_axis", "must not be parallel to z_axis", t["x_axis"], "give a perpendicular x axis", self.src.line(h, "x_axis"))
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        return S.Bushing(n, str(t.get("name", n)), a, b, self._at(t, h, a, b), tuple(R.ravel()), self.src.line(h))

    def bushing_values(self, s, b, t):
        """Values of bushing ``b`` in set ``s`` from table ``t`` (``s`` None: the bushing's own defaults)."""
        h = f"bushing_set.{s}.{b}" if s is not None else f"bushing.{b}"
        label = f"bushing '{b}' ({s})" if s is not None else f"bushing '{b}' (its own values)"
        if s is not None and b not in self.doc["bushing"]:
            raise InputError(f"bushing_set '{s}'", "names a bushing that does not exist", b,
                             f"use one of {sorted(self.doc['bushing'])}", self.src.line(h))
        units = {"k": "N/m", "kr": "N*m/rad", "c": "N*s/m", "cr": "N*m*s/rad"}
        vals = {}
        for key, unit in units.items():
            raw = self._get(t, key, h)
            v = vector(raw, unit, f"{label}.{key}", self.src.line(h, key))
            for axis, x in zip(("x", "y", "z") if len(key) == 1 else ("rx", "ry", "rz"), v):
                if x < 0:
                    raise InputError(label, f"{key}.{axis} must be >= 0 {unit}", raw,
                                     "stiffness and damping cannot be negative", self.src.line(h, key))
            vals[key] = v
        return S.BushingValues(vals["k"] + vals["kr"], vals["c"] + vals["cr"], self.src.line(h))

    def spring(self, n, t):
        h = f"spring.{n}"
        a, b = self.endpoint(self._get(t, "a", h), h, "a"), self.endpoint(self._get(t, "b", h), h, "b")
        a_at = self.vec(t, "a_at", "m", h) if "a_at" in t else self._at({}, h, a, "ground" if "." not in a else a)
        b_at = self.vec(t, "b_at", "m", h) if "b_at" in t else self._at({}, h, b, "ground" if "." not in b else b)
        if np.allclose(a_at, b_at):
            raise InputError(f"spring '{n}'", "ends must be apart (the line sets the direction)", a_at, "give a_at/b_at", self.src.line(h))
        return S.Spring(n, a, b, a_at, b_at, self.q(t, "k", "N/m", h, nonneg=True), self.q(t, "c", "N*s/m", h, nonneg=True), self.src.line(h))

    def wire(self, t):
        h = "wire"
        a, b = self.endpoint(self._get(t, "a", h), h, "a"), self.endpoint(self._get(t, "b", h), h, "b")
        return S.Wire(str(t.get("name", "wire")), a, self.vec(t, "a_at", "m", h), b,
                      self.q(t, "length", "m", h, positive=True), self.q(t, "stiffness_coefficient", "N", h, positive=True),
                      self.q(t, "damping_coefficient", "N*s/m^0.5", h, nonneg=True),
                      self.q(t, "preload", "N", h, nonneg=True), self.src.line(h))

    def chamber(self, t):
        h = "chamber"
        a, b = self.endpoint(self._get(t, "a", h), h, "a"), self.endpoint(self._get(t, "b", h), h, "b")
        force = self.q(t, "force", "N", h, positive=True)
        pressure = self.q(t, "pressure", "Pa", h, required=False, positive=True)
        radius = self.q(t, "piston_radius", "m", h, required=False, positive=True)
        if pressure is not None and radius is not None:
            fp = pressure * np.pi * radius ** 2
            if abs(fp - force) > 0.05 * fp:
                raise InputError("chamber.force", f"must agree within 5 % with pressure*pi*r^2 = {fp:.0f} N", t["force"],
                                 "fix force, pressure or piston_radius", self.src.line(h, "force"))
        return S.Chamber(str(t.get("name", "chamber")), a, b, unit_direction(self._get(t, "direction", h), "chamber.direction",
                         self.src.line(h, "direction")), force, self.src.line(h), pressure, radius)

    def drive(self, t, joints):
        h = "drive"
        j = self._get(t, "joint", h)
        if j not in joints or joints[j].type != "translational":
            raise InputError("drive.joint", "must name a translational joint", j, "name the joint the slider moves on",
                             self.src.line(h, "joint"))
        return S.Drive(j, self.q(t, "speed", "m/s", h, positive=True), self.src.line(h))

    def contact(self, n, t):
        h = f"contact.{n}"
        pad, disc = self.endpoint(self._get(t, "pad", h), h, "pad"), self.endpoint(self._get(t, "disc", h), h, "disc")
        return S.Contact(n, str(t.get("name", n)), pad, disc, self.vec(t, "at", "m", h),
                         unit_direction(self._get(t, "normal", h), f"{h}.normal", self.src.line(h, "normal")), self.src.line(h))

    def contact_law(self, t):
        h = "contact_law"
        e = self.number(t, "exponent", h)
        if not e >= 1:
            raise InputError("contact_law.exponent", "must be >= 1", e, "use e.g. 2.0 (thesis)", self.src.line(h, "exponent"))
        k = self.q(t, "k", f"N/m^{e:g}", h, positive=True)   # the unit rule depends on the exponent
        kt = float("inf")
        if t.get("tangential_stiffness", "rigid") != "rigid":
            try:
                kt = self.q(t, "tangential_stiffness", "N/m", h, positive=True)
            except InputError as exc:
                if "finite" not in exc.rule:
                    raise
                raise InputError("contact_law.tangential_stiffness", "must be finite", t["tangential_stiffness"],
                                 'write "rigid" for the rigid pad lock', self.src.line(h, "tangential_stiffness")) from None
        ct = self.q(t, "tangential_damping", "N*s/m", h, nonneg=True) if "tangential_damping" in t else 0.0
        if "tangential_damping" in t and not np.isfinite(kt):
            raise InputError("contact_law.tangential_damping", "needs a finite tangential_stiffness (a rigid lock has no damper)",
                             t["tangential_damping"], "give tangential_stiffness in N/m or drop the damping",
                             self.src.line(h, "tangential_damping"))
        return S.ContactLaw(k, e, self.q(t, "c_max", "N*s/m", h, nonneg=True),
                            self.q(t, "penetration_depth", "m", h, positive=True), self.src.line(h), kt, ct)

    def friction(self, t):
        h = "friction"
        law = self._get(t, "law", h)
        if law != "adams_step":
            raise InputError("friction.law", "must be 'adams_step' in the file (other laws: augmentations)", law,
                             "use 'adams_step'", self.src.line(h, "law"))
        f = S.Friction(law, self.coefficient(t, "mu_s", h), self.coefficient(t, "mu_d", h),
                       self.q(t, "v_s", "m/s", h, positive=True), self.q(t, "v_d", "m/s", h, positive=True),
                       self.q(t, "slip_speed", "m/s", h, positive=True), self.src.line(h))
        if not f.v_d > f.v_s:
            raise InputError("friction.v_d", f"must be > v_s = {f.v_s} m/s", t["v_d"], "raise v_d", self.src.line(h, "v_d"))
        return f

    def sensor(self, n, t):
        h = f"sensor.{n}"
        body = self.endpoint(self._get(t, "body", h), h, "body")
        at = self.vec(t, "at", "m", h) if "at" in t else self._at({}, h, body, body)
        axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        if "axes" in t:
            axes = tuple(unit_direction(a, f"{h}.axes", self.src.line(h, "axes")) for a in t["axes"])
        return S.Sensor(n, str(t.get("placement", n)), str(t.get("signals", "")), body, at, axes, self.src.line(h))
