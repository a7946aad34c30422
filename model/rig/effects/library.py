"""The effects of the library (see :mod:`model.rig.effects.base` for the protocol)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from core.errors import InputError
from model.rig.effects.base import Effect
from model.rig.spec import types as S


def _endpoint_exists(spec, endpoint: str) -> bool:
    if endpoint in spec.rigid:
        return True
    body, _, node = endpoint.partition(".")
    return body in spec.flex and node in dict(spec.flex[body].nodes)


def grounded_fixed_joints(spec) -> list[str]:
    return sorted(n for n, j in spec.joints.items() if j.type == "fixed" and "ground" in (j.a, j.b))


@dataclass(frozen=True)
class AddedMass(Effect):
    """``mass`` kg at a point of a rigid body or at a flexible-body node (``body`` = ``"disc"`` or
    ``"knuckle.hub"``); ``at`` (m, global) defaults to the node, or the rigid body's centre of mass."""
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

    @property
    def location(self) -> str:
        return self.body

    def check(self, spec) -> None:
        if not _endpoint_exists(spec, self.body):
            raise InputError(f"effect '{self.name}' (added_mass) on '{self.body}'", "must name a rigid body or "
                             "'<flex>.<node>'", self.body, f"use a body of the rig, e.g. {next(iter(spec.rigid))}")

    def attachments(self, spec) -> tuple[str, ...]:
        return (self.body,) if "." in self.body else ()

    def mass_matrix(self, spec, layout):
        at = self.at if self.at is not None else (spec.endpoint_position(self.body) or spec.rigid[self.body].com)
        P = layout.point(self.body, at)[:3]
        return self.mass * P.T @ P


@dataclass(frozen=True)
class CompliantMount(Effect):
    """A fixed joint to ground replaced by springs (``stiffness`` N/m on x, y, z, ``rotational_stiffness``
    N*m/rad on rx, ry, rz, global axes) and dampers ``damping`` N*s/m: the "softer frame" under the
    consoles that the rig has and the model's ground lacks."""
    name: str
    joint: str
    stiffness: float
    rotational_stiffness: float
    damping: float = 0.0

    kind = "compliant_mount"
    category = "compliant_mount"
    story = ("thesis sec. 6.3: the boundaries of FLEX_BODY_CON_1 and FLEX_BODY_CON_2 are fixed to inertial space "
             "as opposed to being attached to a softer frame, which skews the modes upward")
    parameter_fields = ("stiffness", "rotational_stiffness", "damping")
    units = {"stiffness": "N/m", "rotational_stiffness": "N*m/rad", "damping": "N*s/m"}
    bounds = {"stiffness": (1e3, 1e12), "rotational_stiffness": (1e1, 1e10), "damping": (0.0, 1e6)}
    scales = {"damping": "lin"}
    meanings = {"stiffness": "translational mount stiffness per axis", "rotational_stiffness":
                "rotational mount stiffness per axis", "damping": "translational mount damping per axis"}

    @property
    def location(self) -> str:
        return self.joint

    def check(self, spec) -> None:
        if self.joint not in grounded_fixed_joints(spec):
            raise InputError(f"effect '{self.name}' (compliant_mount) at '{self.joint}'", "must name a fixed joint "
                             "to ground", self.joint, f"use one of {grounded_fixed_joints(spec)}")
        if self.name in spec.bushings:
            raise InputError(f"effect '{self.name}' (compliant_mount)", "its name must not be a bushing of the rig",
                             self.name, "rename the effect")

    def transform_spec(self, spec):
        j = spec.joints[self.joint]
        joints = {n: v for n, v in spec.joints.items() if n != self.joint}
        bushing = S.Bushing(self.name, f"mount {self.joint}", j.a, j.b, j.at, tuple(np.eye(3).ravel()),
                            f"effect '{self.name}'")
        values = S.BushingValues((self.stiffness,) * 3 + (self.rotational_stiffness,) * 3,
                                 (self.damping,) * 3 + (0.0,) * 3, f"effect '{self.name}'")
        sets = dict(spec.bushing_sets)
        sets[spec.bushing_set] = MappingProxyType({**sets[spec.bushing_set], self.name: values})
        return dataclasses.replace(spec, joints=MappingProxyType(joints),
                                   bushings=MappingProxyType({**spec.bushings, self.name: bushing}),
                                   bushing_sets=MappingProxyType(sets))


@dataclass(frozen=True)
class FrictionLawOverride(Effect):
    """Use ``law`` (an object with ``mu(v)``, ``dmu_dv(v)``, ``peak()``, v in m/s, e.g. from
    :mod:`model.friction.laws`) on every analysis path instead of the rig file's law. A developer's
    tool without parameters; the library's friction effects carry theirs."""
    name: str
    law: object

    kind = "friction_law_override"
    category = "friction_law"
    story = "thesis sec. 2.1.1: the friction law can be written in several forms (eq. 2.2, 2.3, 5.2)"

    def check(self, spec) -> None:
        if not (hasattr(self.law, "mu") and hasattr(self.law, "dmu_dv")):
            raise InputError(f"effect '{self.name}' (friction_law_override)", "law must have mu(v) and dmu_dv(v)",
                             type(self.law).__name__, "use a law from model.friction.laws")

    @property
    def location(self) -> str:
        return "pads"

    def friction_law(self, law, kind: str, spec):
        return self.law
