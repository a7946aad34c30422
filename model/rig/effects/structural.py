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
from model.rig.effects.base import STRUCTURAL_PATHS, Effect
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
    parameter_fields = ("mass",)
    units = {"mass": "kg"}
    bounds = {"mass": (1e-3, 20.0)}
    meanings = {"mass": "the added point mass"}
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
    parameter_fields = ("stiffness", "rotational_stiffness", "damping")
    units = {"stiffness": "N/m", "rotational_stiffness": "N*m/rad", "damping": "N*s/m"}
    bounds = {"stiffness": (1e3, 1e12), "rotational_stiffness": (1e1, 1e10), "damping": (0.0, 1e6)}
    scales = {"damping": "lin"}
    meanings = {"stiffness": "translational mount stiffness per axis", "rotational_stiffness":
                "rotational mount stiffness per axis", "damping": "translational mount damping per axis"}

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
    parameter_fields = ("frame_mass", "stiffness", "rotational_stiffness")
    units = {"frame_mass": "kg", "stiffness": "N/m", "rotational_stiffness": "N*m/rad"}
    bounds = {"frame_mass": (1e-3, 200.0), "stiffness": (1e3, 1e12), "rotational_stiffness": (1e1, 1e10)}
    meanings = {"frame_mass": "mass of the frame piece that moves with the console",
                "stiffness": "translational frame stiffness to ground per axis",
                "rotational_stiffness": "rotational frame stiffness to ground per axis"}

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
    parameter_fields = ("scale",)
    units = {"scale": ""}
    bounds = {"scale": (0.1, 10.0)}
    meanings = {"scale": "factor on the body's stiffness matrix"}
    reaches = _STRUCTURE

    @property
    def location(self) -> str:
        return self.body

    def check(self, spec) -> None:
        if self.body not in spec.flex:
            raise InputError(f"effect '{self.name}' (structural_stiffness) on '{self.body}'", "must name a flexible "
                             "body", self.body, f"use one of {sorted(spec.flex)}")

    def transform_spec(self, spec):
        return _edit.with_flex(spec, self.body, stiffness_scale=spec.flex[self.body].stiffness_scale * self.scale)
