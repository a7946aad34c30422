"""Structural effects: masses the model lacks, compliant ground mounts, flexible-body stiffness.

Thesis sec. 6.3 and discussion (B): the model is "fundamentally stiffer and has less weight than its
physical counterpart" -- the consoles are fixed to inertial space instead of a softer frame, and the
ball bearings, bolts and brake fluid are not represented, so its modes sit high.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError
from model.rig.effects import _edit
from model.rig.effects.base import STRUCTURAL_PATHS, Effect, ParameterSpec
from model.rig.spec import types as S

FRAME_RADIUS_OF_GYRATION = 0.1   # m, ESTIMATE: a compact frame piece ~0.3 m across under one console
_STRUCTURE = STRUCTURAL_PATHS
# a mount sits outside the loop disc - hub - knuckle - guide pins - caliper - pads that splits the wire
# load between the pads: the split and the break-away move by < 1e-10 (relative, measured), round-off
_MOUNT = ("stick_modes", "slip_modes", "adams_run", "switch_run")
_MOUNT_STORY = ("thesis sec. 6.3: the boundaries of FLEX_BODY_CON_1 and FLEX_BODY_CON_2 are fixed to inertial space "
                "as opposed to being attached to a softer frame, which skews the modes upward; sec. 3.1: the rig is "
                "mounted on a rigid steel frame clamped to a beam table")


class _Mount(Effect):
    """What the mounts share: a fixed joint to ground ``joint`` they replace, their category and paths."""
    category = "compliant_mount"
    reaches = _MOUNT

    @property
    def location(self) -> str:
        return self.joint

    def check(self, spec) -> None:
        if self.joint not in _edit.grounded_fixed_joints(spec):
            raise InputError(f"effect '{self.name}' ({self.kind}) at '{self.joint}'", "must name a fixed joint to "
                             "ground", self.joint, f"use one of {_edit.grounded_fixed_joints(spec)}")
        _edit.require_new_name(self, spec, "a bushing")


@dataclass(frozen=True)
class AddedMass(Effect):
    """``mass`` kg at a point of a rigid body or at a flexible-body node (``body`` = ``"disc"`` or
    ``"knuckle.hub"``); ``at`` (3,) m, global, defaults to the node, or the rigid body's centre of mass.
    A point mass: no rotary inertia of its own."""
    name: str
    body: str
    mass: float
    at: tuple[float, float, float] | None = None

    kind = "added_mass"
    category = "added_mass"
    story = ("thesis sec. 6.3 and discussion B: masses the model does not represent (ball bearings, bolts, "
             "brake fluid) make it lighter than the rig, so its modes sit higher in frequency")
    parameter_specs = (ParameterSpec("mass", "kg", 1e-3, 20.0, meaning="the added point mass"),)
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")   # no gravity: statics see no mass

    @property
    def location(self) -> str:
        return self.body

    def check(self, spec) -> None:
        if not _edit.endpoint_exists(spec, self.body):
            raise InputError(f"effect '{self.name}' (added_mass) on '{self.body}'", "must name a rigid body or "
                             "'<flex>.<node>'", self.body, f"use a body of the rig, e.g. {next(iter(spec.rigid))}")

    def attachments(self, spec) -> tuple[str, ...]:
        return (self.body,) if "." in self.body else ()

    def mass_matrix(self, spec, layout):
        at = self.at if self.at is not None else _edit.endpoint_point(spec, self.body)
        P = layout.point(self.body, at)[:3]
        return self.mass * P.T @ P


@dataclass(frozen=True)
class CompliantMount(_Mount):
    """A fixed joint to ground replaced by a massless bushing: ``stiffness`` N/m on x, y, z,
    ``rotational_stiffness`` N*m/rad on rx, ry, rz (global axes) and ``damping`` N*s/m on x, y, z:
    the "softer frame" under the consoles that the rig has and the model's ground lacks. The
    bushing is named after the effect."""
    name: str
    joint: str
    stiffness: float
    rotational_stiffness: float
    damping: float = 0.0

    kind = "compliant_mount"
    story = _MOUNT_STORY
    parameter_specs = (
        ParameterSpec("stiffness", "N/m", 1e3, 1e12, meaning="translational mount stiffness per axis"),
        ParameterSpec("rotational_stiffness", "N*m/rad", 1e1, 1e10, meaning="rotational mount stiffness per axis"),
        ParameterSpec("damping", "N*s/m", 0.0, 1e6, "lin", "translational mount damping per axis"),
    )

    def transform_spec(self, spec):
        j = spec.joints[self.joint]
        spec = _edit.with_joints(spec, drop=(self.joint,))
        return _edit.with_bushing(spec, self.name, f"mount {self.joint}", j.a, j.b, j.at,
                                  (self.stiffness,) * 3 + (self.rotational_stiffness,) * 3,
                                  (self.damping,) * 3 + (0.0,) * 3, f"effect '{self.name}'")


@dataclass(frozen=True)
class FramedMount(_Mount):
    """A fixed joint to ground replaced by a frame mass on springs: the console is fixed to a rigid
    frame body (``frame_mass`` kg at the joint, radius of gyration :data:`FRAME_RADIUS_OF_GYRATION`),
    and the frame sits on a bushing to ground (``stiffness`` N/m per axis, ``rotational_stiffness``
    N*m/rad per axis, global axes, undamped). The frame body and its bushing are named after the
    effect; the fixed joint to the frame is ``<name>.fix``."""
    name: str
    joint: str
    frame_mass: float
    stiffness: float
    rotational_stiffness: float

    kind = "framed_mount"
    story = _MOUNT_STORY + "; the frame itself has mass that moves with the console"
    parameter_specs = (
        ParameterSpec("frame_mass", "kg", 1e-3, 200.0, meaning="mass of the frame piece that moves with the console"),
        ParameterSpec("stiffness", "N/m", 1e3, 1e12, meaning="translational frame stiffness to ground per axis"),
        ParameterSpec("rotational_stiffness", "N*m/rad", 1e1, 1e10, meaning="rotational frame stiffness to ground per axis"),
    )

    def transform_spec(self, spec):
        j = spec.joints[self.joint]
        console = j.b if j.a == "ground" else j.a
        at = tuple(j.at)
        J = self.frame_mass * FRAME_RADIUS_OF_GYRATION ** 2 * np.eye(3)
        spec = _edit.with_rigid(spec, S.RigidBody(self.name, self.frame_mass, at, tuple(J.ravel()),
                                                  f"effect '{self.name}'"))
        spec = _edit.with_joints(spec, drop=(self.joint,), add=(
            S.Joint(f"{self.name}.fix", "fixed", console, self.name, at, None, f"effect '{self.name}'"),))
        return _edit.with_bushing(spec, self.name, f"frame under {self.joint}", self.name, "ground", at,
                                  (self.stiffness,) * 3 + (self.rotational_stiffness,) * 3, (0.0,) * 6,
                                  f"effect '{self.name}'")


@dataclass(frozen=True)
class StructuralStiffness(Effect):
    """The stiffness of flexible body ``body`` multiplied by ``scale`` (on top of the rig file's
    ``stiffness_scale``): the beam-frame idealisation of a cast or forged part is stiffer or softer than
    the part. Mass unchanged; the body's stiffness-proportional damping scales with it."""
    name: str
    body: str
    scale: float

    kind = "structural_stiffness"
    category = "structural_stiffness"
    story = ("thesis sec. 5.1.2 and discussion B: the flexible bodies are reduced models of cast and forged parts "
             "(and here beam frames of estimated sections); sec. 5.2.1: joints and idealisations 'overvalue' the "
             "structural stiffness")
    parameter_specs = (ParameterSpec("scale", "", 0.1, 10.0, meaning="factor on the body's stiffness matrix"),)
    reaches = _STRUCTURE

    @property
    def location(self) -> str:
        return self.body

    def check(self, spec) -> None:
        _edit.require_flex_body(spec, self.body, f"effect '{self.name}' (structural_stiffness) on '{self.body}'")

    def transform_spec(self, spec):
        return _edit.with_flex(spec, self.body, stiffness_scale=spec.flex[self.body].stiffness_scale * self.scale)


@dataclass(frozen=True)
class CompliantFoundation(Effect):
    """The rig's foundation: one rigid base of ``base_mass`` kg (inertia of a solid box spanning every
    ground attachment of the suspension) that carries all of them -- the consoles' fixed joints, the
    bushings and springs to ground, not the drive's cylinder -- on one bushing to ground at their
    centroid: ``stiffness`` N/m per axis, ``rotational_stiffness`` N*m/rad per rotation (global axes,
    undamped). The base and its bushing are named after the effect. Where a mount softens one console,
    this moves them all together (a frame on a table)."""
    name: str
    stiffness: float
    rotational_stiffness: float
    base_mass: float = 40.0

    kind = "compliant_foundation"
    category = "compliant_mount"
    story = _MOUNT_STORY + "; the frame carries every console, the strut and the LCA bushings together"
    parameter_specs = (
        ParameterSpec("stiffness", "N/m", 1e4, 1e12, meaning="translational stiffness of the base to ground per axis"),
        ParameterSpec("rotational_stiffness", "N*m/rad", 1e2, 1e12, meaning="rotational stiffness of the base to ground per axis"),
        ParameterSpec("base_mass", "kg", 0.1, 1000.0, meaning="mass of the base that moves with the suspension"),
    )
    reaches = _MOUNT

    @property
    def location(self) -> str:
        return "ground"

    def check(self, spec) -> None:
        if _edit.ground_attachments(spec)[3].shape[0] < 2:
            raise InputError(f"effect '{self.name}' (compliant_foundation)", "needs at least two ground attachments",
                             len(_edit.ground_attachments(spec)[3]), "use a rig whose suspension is fixed to ground")
        _edit.require_new_name(self, spec, "a rigid body and a bushing")

    def transform_spec(self, spec):
        joints, bushings, springs, pts = _edit.ground_attachments(spec)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        size, com = np.maximum(hi - lo, 0.05), pts.mean(axis=0)
        inertia = self.base_mass / 12.0 * np.diag([size[1] ** 2 + size[2] ** 2, size[0] ** 2 + size[2] ** 2,
                                                   size[0] ** 2 + size[1] ** 2])
        spec = _edit.with_rigid(spec, S.RigidBody(self.name, self.base_mass, tuple(com), tuple(inertia.ravel()),
                                                  f"effect '{self.name}'"))
        spec = _edit.ground_replaced(spec, self.name, joints, bushings, springs)
        return _edit.with_bushing(spec, self.name, f"foundation {self.name}", self.name, "ground", tuple(com),
                                  (self.stiffness,) * 3 + (self.rotational_stiffness,) * 3, (0.0,) * 6,
                                  f"effect '{self.name}'")


def member_groups(body) -> dict[str, tuple[tuple[str, str], ...]]:
    """{label: ((a, b), ...)} the member groups of flexible ``body``: the branches from its most connected
    node (every member there starts one; a branch holds what is reachable without passing that node
    again), labelled by the branch's first far node. A body whose branches are one (a triangle, a rod)
    has no groups: its stiffness scale is the whole body's."""
    deg = {}
    for m in body.members:
        deg[m.a] = deg.get(m.a, 0) + 1
        deg[m.b] = deg.get(m.b, 0) + 1
    if len(body.members) < 2:
        return {}
    hub = max(deg, key=lambda n: (deg[n], -list(deg).index(n)))
    members = [(m.a, m.b) for m in body.members]
    unseen = set(range(len(members)))
    groups = {}
    for i, (a, b) in enumerate(members):
        if i not in unseen or hub not in (a, b):
            continue
        far = b if a == hub else a
        group, frontier = {i}, [far]
        unseen.discard(i)
        while frontier:
            node = frontier.pop()
            for j in list(unseen):
                x, y = members[j]
                if node in (x, y):
                    group.add(j)
                    unseen.discard(j)
                    other = y if x == node else x
                    if other != hub:
                        frontier.append(other)
        groups[far] = tuple(members[j] for j in sorted(group))
    return groups if len(groups) > 1 else {}


@dataclass(frozen=True)
class MemberStiffness(Effect):
    """The stiffness of the member group ``group`` of flexible body ``body`` (:func:`member_groups`)
    multiplied by ``scale``, mass unchanged: one arm, the carrier or the upright of a cast part softer
    than beam theory of its section, the rest of the body as it is."""
    name: str
    body: str
    group: str
    scale: float

    kind = "member_stiffness"
    category = "structural_stiffness"
    story = ("thesis sec. 5.1.2 and discussion B: the flexible bodies are reduced models of cast and forged parts; "
             "a beam frame's sections are estimates, and a cast arm, hub or carrier differs from its beam on its own")
    parameter_specs = (ParameterSpec("scale", "", 0.1, 10.0, meaning="factor on the member group's element stiffness"),)
    reaches = _STRUCTURE

    @property
    def location(self) -> str:
        return f"{self.body}:{self.group}"

    def check(self, spec) -> None:
        _edit.require_flex_body(spec, self.body, f"effect '{self.name}' (member_stiffness) on '{self.body}'")
        groups = member_groups(spec.flex[self.body])
        if self.group not in groups:
            raise InputError(f"effect '{self.name}' (member_stiffness) on '{self.body}'", "group must be one of the "
                             "body's member groups", self.group, f"use one of {sorted(groups)}")

    def transform_spec(self, spec):
        import dataclasses

        body = spec.flex[self.body]
        members = set(member_groups(body)[self.group])
        new = tuple(dataclasses.replace(m, stiffness_scale=m.stiffness_scale * self.scale) if (m.a, m.b) in members
                    else m for m in body.members)
        return _edit.with_flex(spec, self.body, members=new)


@dataclass(frozen=True)
class StructuralDamping(Effect):
    """Damping at two places of the structure: the flexible bodies' stiffness-proportional damping
    (beta, C = beta K) multiplied by ``flex_scale`` and every bushing's damping (all six axes)
    multiplied by ``bushing_scale``. Stiffness and statics unchanged."""
    name: str
    flex_scale: float
    bushing_scale: float

    kind = "structural_damping"
    category = "structural_damping"
    story = ("thesis Tables 5.4/6.2: the bushings' damping is ~1 % of critical at the primary modes (rubber's loss "
             "factor is 0.1-0.3); sec. 5.1.2: the flexible bodies' damping is a stiffness-proportional estimate; "
             "Table 6.1: mode B's damping ratio 0.033 in ADAMS")
    parameter_specs = (
        ParameterSpec("flex_scale", "", 0.05, 20.0, meaning="factor on the flexible bodies' stiffness-proportional damping"),
        ParameterSpec("bushing_scale", "", 0.05, 20.0, meaning="factor on every bushing's damping"),
    )
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")   # no damping in the statics

    @property
    def location(self) -> str:
        return "structure"

    def transform_spec(self, spec):
        for n, b in spec.flex.items():
            spec = _edit.with_flex(spec, n, stiffness_damping=b.stiffness_damping * self.flex_scale)
        for n in spec.bushings:
            v = spec.bushing_values(n)
            spec = _edit.with_bushing_values(spec, n, S.BushingValues(v.k, tuple(self.bushing_scale * c for c in v.c),
                                                                      v.source))
        return spec
