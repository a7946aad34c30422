"""Higher-fidelity "twins" for a withheld-effect benchmark: the rig with an effect built in more detail
than any library candidate, or an effect the library has no candidate for.

A twin follows the effect protocol (:class:`~model.rig.effects.Effect`) but is NOT in
:data:`model.rig.effects.EFFECTS`: it is the hidden truth, not a candidate. The twin rig is
``compile_rig(spec, effects=(twin,))``; :func:`twin_spec` gives the rig spec copy for the twins
whose physics is all in the spec (every one but ``stribeck_friction``, which acts through the
friction-law hook). Each twin class carries ``answer``: the library category a diagnosis should
name for it, or ``"outside"`` (no candidate can represent it).

===========================  ======================  ====================================================
kind                         answer                  physics
===========================  ======================  ====================================================
``bearing_body``             added_mass              a rigid body with mass AND ring inertia on a stiff
                                                     bushing at a flexible node (the candidate: a point
                                                     mass fixed to the node)
``rig_frame``                compliant_mount         one rigid frame carrying every ground attachment of
                                                     the suspension (consoles, LCA bushings, strut),
                                                     on four clamp bushings to the table (the candidate:
                                                     a massless spring under one console)
``stribeck_friction``        friction_law            eq. 5.2's rise, then an exponential Stribeck drop
                                                     and a viscous rise (the candidate: eq. 5.2's cubic
                                                     drop, then 1/(1 + delta v))
``pad_layer``                pad_compliance          a friction-layer body per pad on a shear bushing,
                                                     the contact on it: the compliance acts on every
                                                     path, eq. 5.2 run and slip state included (the
                                                     candidate: the stick spring of statics, stick
                                                     state and switch run only)
``bushing_loss_factor``      structural_damping      rubber hysteresis: every bushing's damping
                                                     eta k / (2 pi f_ref) instead of Table 5.4/6.2's
                                                     (the candidate: a factor on the table's damping)
``guide_pin_compliance``     outside                 the caliper's guide-pin joints replaced by rubber
                                                     sleeves (bushings free along and about the pin)
``drive_compliance``         outside                 cylinder rod, load cell and clamps in series with
                                                     the wire: k = 1/(1/k_wire + 1/k_series)
===========================  ======================  ====================================================

:func:`default_twins` ``(spec)`` gives one of each with the documented parameter values.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from core.errors import InputError
from model.friction.shaped import StribeckStepLaw
from model.rig.compile.assemble import perpendicular_pair
from model.rig.effects import _edit
from model.rig.effects.base import STRUCTURAL_PATHS, Effect, ParameterSpec, build_registered
from model.rig.spec import types as S
from model.rig.spec.geometry import contact_directions, disc_joint

TWIN_ANSWERS = ("added_mass", "compliant_mount", "friction_law", "pad_compliance", "structural_stiffness",
                "pressure_calibration", "structural_damping", "outside")
FRAME_MARGIN = 0.1            # m, ESTIMATE: the frame reaches this far beyond its outermost attachment
LAYER_NORMAL_STIFFNESS = 1e11  # N/m: ~3000x the pads' normal contact stiffness (2.97e7 N/m at 2200 N)
LAYER_RADIUS = 0.02           # m: the pad's half-width, the lever of the layer's rotational stiffness
_STRUCTURE = STRUCTURAL_PATHS


class Twin(Effect):
    """An effect in higher fidelity (module docstring); ``answer`` in :data:`TWIN_ANSWERS`."""
    answer: ClassVar[str] = ""

    def describe(self) -> dict:
        return {**super().describe(), "answer": self.answer}


def _source(twin) -> str:
    return f"twin '{twin.name}'"


@dataclass(frozen=True)
class BearingBody(Twin):
    """A rigid body of ``mass`` kg with a thin ring's inertia (radius ``radius`` m, about the disc
    axle) at flexible node ``node``, held by a bushing of ``stiffness`` N/m per axis and
    ``stiffness * radius^2`` N*m/rad per rotation (a rolling bearing's outer ring in its seat)."""
    name: str
    node: str
    mass: float
    radius: float
    stiffness: float

    kind = "bearing_body"
    category = "added_mass"
    answer = "added_mass"
    story = "thesis sec. 6.3 and discussion B: the ball bearings are not represented"
    parameter_specs = (
        ParameterSpec("mass", "kg", 1e-3, 20.0),
        ParameterSpec("radius", "m", 1e-4, 0.3),
        ParameterSpec("stiffness", "N/m", 1e5, 1e12),
    )
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return self.node

    def check(self, spec) -> None:
        if not _edit.endpoint_exists(spec, self.node):
            raise InputError(f"twin '{self.name}' ({self.kind}) on '{self.node}'", "must name '<flex>.<node>' or a rigid "
                             "body", self.node, "use a flexible node, e.g. knuckle.hub, or a rigid body, e.g. caliper")
        _edit.require_new_name(self, spec, "a rigid body")

    def transform_spec(self, spec):
        at = tuple(_edit.endpoint_point(spec, self.node))
        inertia = _edit.ring_inertia(self.mass, self.radius, disc_joint(spec).axis)
        spec = _edit.with_rigid(spec, S.RigidBody(self.name, self.mass, at, inertia, _source(self)))
        kr = self.stiffness * self.radius ** 2
        return _edit.with_bushing(spec, self.name, f"seat of {self.name}", self.node, self.name, at,
                                  (self.stiffness,) * 3 + (kr,) * 3, (0.0,) * 6, _source(self))


@dataclass(frozen=True)
class RigFrame(Twin):
    """The rig's steel frame (thesis sec. 3.1): one rigid body of ``mass`` kg, a box spanning every
    ground attachment of the suspension plus :data:`FRAME_MARGIN`, that carries them all (the
    consoles' fixed joints, the LCA bushings, the strut spring; not the drive's cylinder), fastened
    to the table by four clamp bushings at its lower corners, ``clamp_stiffness`` N/m and
    ``clamp_damping`` N*s/m per axis each (no rotational stiffness: the four together hold every
    rotation)."""
    name: str
    mass: float
    clamp_stiffness: float
    clamp_damping: float = 0.0

    kind = "rig_frame"
    category = "compliant_mount"
    answer = "compliant_mount"
    story = ("thesis sec. 3.1: the suspension is mounted onto a rigid steel frame, fastened onto a heavy steel "
             "beam table with four clamps; sec. 6.3: the model fixes the consoles to inertial space")
    parameter_specs = (
        ParameterSpec("mass", "kg", 1.0, 1000.0),
        ParameterSpec("clamp_stiffness", "N/m", 1e5, 1e12),
        ParameterSpec("clamp_damping", "N*s/m", 0.0, 1e6, "lin"),
    )
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "ground"

    def check(self, spec) -> None:
        if _edit.ground_attachments(spec)[3].shape[0] < 2:
            raise InputError(f"twin '{self.name}' (rig_frame)", "needs at least two ground attachments to span",
                             len(_edit.ground_attachments(spec)[3]), "use a rig whose suspension is fixed to ground")
        _edit.require_new_name(self, spec, "a rigid body and its clamps' prefix")

    def transform_spec(self, spec):
        joints, bushings, springs, pts = _edit.ground_attachments(spec)
        lo, hi = pts.min(axis=0) - FRAME_MARGIN, pts.max(axis=0) + FRAME_MARGIN
        size, com = hi - lo, 0.5 * (lo + hi)
        inertia = self.mass / 12.0 * np.diag([size[1] ** 2 + size[2] ** 2, size[0] ** 2 + size[2] ** 2,
                                              size[0] ** 2 + size[1] ** 2])
        spec = _edit.with_rigid(spec, S.RigidBody(self.name, self.mass, tuple(com), tuple(inertia.ravel()),
                                                  _source(self)))
        spec = _edit.ground_replaced(spec, self.name, joints, bushings, springs)
        for i, (x, y) in enumerate(((lo[0], lo[1]), (hi[0], lo[1]), (lo[0], hi[1]), (hi[0], hi[1]))):
            spec = _edit.with_bushing(spec, f"{self.name}_clamp{i + 1}", f"clamp {i + 1} of {self.name}", self.name,
                                      "ground", (x, y, lo[2]), (self.clamp_stiffness,) * 3 + (0.0,) * 3,
                                      (self.clamp_damping,) * 3 + (0.0,) * 3, _source(self))
        return spec


@dataclass(frozen=True)
class StribeckFriction(Twin):
    """The pad friction as :class:`~model.friction.shaped.StribeckStepLaw`: eq. 5.2's cubic to the rig
    file's mu_s at v_s, then ``mu_d + (mu_s - mu_d) exp(-(|v| - v_s)/stribeck_speed) + viscous_slope
    (|v| - v_s)``, on the "adams" and "regularized" paths. No switch-law form exists (the event-driven
    simulators take Coulomb with 1/(1 + delta v) only): the "switch" kind is an InputError."""
    name: str
    stribeck_speed: float
    viscous_slope: float

    kind = "stribeck_friction"
    category = "friction_law"
    answer = "friction_law"
    story = ("thesis eq. 2.3 (a Stribeck curve with a viscous term) and sec. 5.2.3: eq. 5.2's v_s, v_d are "
             "numerical choices, not a measured curve")
    parameter_specs = (
        ParameterSpec("stribeck_speed", "m/s", 1e-4, 0.1),
        ParameterSpec("viscous_slope", "s/m", 0.0, 1.0, "lin"),
    )
    reaches = ("slip_modes", "friction_law", "adams_run")

    @property
    def location(self) -> str:
        return "pads"

    def friction_law(self, law, kind: str, spec):
        if kind == "switch":
            raise InputError(f"twin '{self.name}' (stribeck_friction)", "has no switch-law form", kind,
                             'simulate this twin with the "adams" law')
        f = spec.friction
        return StribeckStepLaw(f.mu_s, f.mu_d, f.v_s, self.stribeck_speed, self.viscous_slope)


def _layer_frame(spec, contact) -> tuple[float, ...]:
    """(9,) the bushing frame of a pad's layer: columns radial, sliding, normal (global)."""
    radial, sliding = contact_directions(spec, contact)
    return tuple(np.column_stack([radial, sliding, np.array(contact.normal)]).ravel())


@dataclass(frozen=True)
class PadLayer(Twin):
    """Per pad a friction-layer body (``layer_mass`` kg at the contact point, inertia
    ``layer_mass * LAYER_RADIUS^2``) on a bushing to the pad: ``stiffness`` N/m and ``damping`` N*s/m
    in the two in-plane directions, :data:`LAYER_NORMAL_STIFFNESS` along the normal, ``stiffness *
    LAYER_RADIUS^2`` N*m/rad per rotation; the pad-disc contact acts on the layer. Bodies and bushings
    are named ``<name>_<contact>``."""
    name: str
    stiffness: float
    damping: float
    layer_mass: float

    kind = "pad_layer"
    category = "pad_compliance"
    answer = "pad_compliance"
    story = ("thesis sec. 5.2.3 and discussion D: the contact has no tangential compliance and the slip-to-stick "
             "transition is not described correctly; the friction material (11 mm) shears under the pad force")
    parameter_specs = (
        ParameterSpec("stiffness", "N/m", 1e5, 1e10),
        ParameterSpec("damping", "N*s/m", 0.0, 1e4, "lin"),
        ParameterSpec("layer_mass", "kg", 1e-3, 0.2),
    )
    reaches = _STRUCTURE

    @property
    def location(self) -> str:
        return "pads"

    def check(self, spec) -> None:
        _edit.require_new_name(self, spec, "the prefix of rigid bodies")
        for n in spec.contacts:
            if f"{self.name}_{n}" in set(spec.rigid) | set(spec.bushings):
                raise InputError(f"twin '{self.name}' (pad_layer)", "its layer names must be new", f"{self.name}_{n}",
                                 "rename the twin")

    def transform_spec(self, spec):
        contacts = dict(spec.contacts)
        kr = self.stiffness * LAYER_RADIUS ** 2
        for n, c in spec.contacts.items():
            layer = f"{self.name}_{n}"
            J = self.layer_mass * LAYER_RADIUS ** 2 * np.eye(3)
            spec = _edit.with_rigid(spec, S.RigidBody(layer, self.layer_mass, c.at, tuple(J.ravel()), _source(self)))
            spec = _edit.with_bushing(spec, layer, f"friction layer of {c.label}", c.pad, layer, c.at,
                                      (self.stiffness, self.stiffness, LAYER_NORMAL_STIFFNESS, kr, kr, kr),
                                      (self.damping, self.damping, 0.0, 0.0, 0.0, 0.0), _source(self),
                                      frame=_layer_frame(spec, c))
            contacts[n] = dataclasses.replace(c, pad=layer)
        return dataclasses.replace(spec, contacts=MappingProxyType(contacts))


@dataclass(frozen=True)
class BushingLossFactor(Twin):
    """Every bushing of the rig with rubber's hysteretic damping: c_i = ``loss_factor`` * k_i /
    (2 pi ``reference_frequency``) on all six axes (the viscous equivalent at that frequency),
    instead of the table's dampings (Table 5.4/6.2: ~0.01 of k_i at 40 Hz)."""
    name: str
    loss_factor: float
    reference_frequency: float

    kind = "bushing_loss_factor"
    category = "structural_damping"
    answer = "structural_damping"     # the library's structural_damping scales the bushings' damping (simpler form)
    story = ("thesis Tables 5.4/6.2: the bushings' damping is ~1 % of critical at the primary modes, rubber's loss "
             "factor is 0.1-0.3; Table 6.1: ADAMS's mode B damping ratio 0.033")
    parameter_specs = (
        ParameterSpec("loss_factor", "", 0.0, 1.0, "lin"),
        ParameterSpec("reference_frequency", "Hz", 1.0, 1000.0),
    )
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "bushings"

    def transform_spec(self, spec):
        factor = self.loss_factor / (2 * np.pi * self.reference_frequency)
        for n in spec.bushings:
            v = spec.bushing_values(n)
            spec = _edit.with_bushing_values(spec, n, S.BushingValues(v.k, tuple(factor * k for k in v.k), _source(self)))
        return spec


@dataclass(frozen=True)
class GuidePinCompliance(Twin):
    """The caliper's cylindrical guide-pin joints replaced by rubber-sleeved pins: a bushing per joint
    (frame z = the pin axis) with ``radial_stiffness`` N/m across the pin, ``tilt_stiffness``
    N*m/rad about the two cross axes, nothing along or about the pin (the joint's free motions).
    Bushings keep the joints' names."""
    name: str
    radial_stiffness: float
    tilt_stiffness: float

    kind = "guide_pin_compliance"
    category = "joint_compliance"
    answer = "outside"
    story = ("thesis sec. 5.2.1: joints 'overvalue' the structural stiffness; the caliper (Table 5.2, JOINT_23/24) "
             "slides on guide pins in rubber sleeves")
    parameter_specs = (
        ParameterSpec("radial_stiffness", "N/m", 1e5, 1e11),
        ParameterSpec("tilt_stiffness", "N*m/rad", 1e1, 1e8),
    )
    reaches = _STRUCTURE

    def _pins(self, spec) -> list[str]:
        return [n for n, j in spec.joints.items() if j.type == "cylindrical"]

    @property
    def location(self) -> str:
        return "guide pins"

    def check(self, spec) -> None:
        pins = self._pins(spec)
        if not pins or set(pins) & set(spec.bushings):
            raise InputError(f"twin '{self.name}' (guide_pin_compliance)", "needs cylindrical joints whose names are "
                             "not bushings", pins, "use a rig with guide-pin joints")

    def transform_spec(self, spec):
        pins = self._pins(spec)
        joints = [spec.joints[n] for n in pins]
        spec = _edit.with_joints(spec, drop=pins)
        kr, kt = self.radial_stiffness, self.tilt_stiffness
        for j in joints:
            e1, e2 = perpendicular_pair(j.axis)
            frame = tuple(np.column_stack([e1, e2, np.array(j.axis)]).ravel())
            spec = _edit.with_bushing(spec, j.name, f"guide pin {j.name}", j.a, j.b, j.at, (kr, kr, 0.0, kt, kt, 0.0),
                                      (0.0,) * 6, _source(self), frame=frame)
        return spec


@dataclass(frozen=True)
class DriveCompliance(Twin):
    """A compliance ``series_stiffness`` N/m (cylinder rod, load cell, clamps, the wire's wrap on the
    rim) in series with the wire: the wire's stiffness coefficient k L becomes
    ``k L * k_s / (k + k_s)`` (the load cell still reads the wire tension)."""
    name: str
    series_stiffness: float

    kind = "drive_compliance"
    category = "drive_compliance"
    answer = "outside"
    story = ("thesis sec. 3.2 and 4.2: the wire's stiffness was identified alone, hanging a 10 kg mass from a stiff "
             "beam; on the rig it is in series with the hydraulic cylinder's rod and the load cell (sec. 3.1)")
    parameter_specs = (ParameterSpec("series_stiffness", "N/m", 1e4, 1e10),)
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")   # the wire is in the stick state

    @property
    def location(self) -> str:
        return "wire"

    def transform_spec(self, spec):
        k = spec.wire.k
        wire = dataclasses.replace(spec.wire, stiffness_coefficient=spec.wire.stiffness_coefficient
                                   * self.series_stiffness / (k + self.series_stiffness))
        return dataclasses.replace(spec, wire=wire)


@dataclass(frozen=True)
class Resonator(Twin):
    """A loose part on a soft seat: a rigid body of ``mass`` kg (a 20 mm sphere's inertia) at ``node``
    (a flexible node or a rigid body) on a bushing whose translational stiffness puts its own
    resonance at ``frequency`` Hz (``mass (2 pi f)^2`` per axis; rotations 100x stiffer per m^2 at
    20 mm): a bracket, a cable loom or a sensor block whose mode sits among the rig's. Outside the
    library: no candidate adds a mode of its own in the band (a point mass is its limit far below the
    resonance)."""
    name: str
    node: str
    mass: float
    frequency: float

    kind = "resonator"
    category = "added_dof"
    answer = "outside"
    story = "thesis sec. 3.1: sensors, cables and brackets are bolted to the rig; none is in the model"
    parameter_specs = (
        ParameterSpec("mass", "kg", 1e-3, 20.0),
        ParameterSpec("frequency", "Hz", 1.0, 1e5),
    )
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return self.node

    def check(self, spec) -> None:
        BearingBody.check(self, spec)

    def transform_spec(self, spec):
        at = tuple(_edit.endpoint_point(spec, self.node))
        r = 0.02
        spec = _edit.with_rigid(spec, S.RigidBody(self.name, self.mass, at, tuple((0.4 * self.mass * r * r * np.eye(3)).ravel()),
                                                  _source(self)))
        k = self.mass * (2 * np.pi * self.frequency) ** 2
        return _edit.with_bushing(spec, self.name, f"seat of {self.name}", self.node, self.name, at,
                                  (k,) * 3 + (100.0 * k * r * r,) * 3, (0.0,) * 6, _source(self))


@dataclass(frozen=True)
class BallJointCompliance(Twin):
    """The suspension's spherical joints (ball joints) replaced by bushings of ``stiffness`` N/m per
    axis, rotations free (a worn or rubber-mounted ball joint). Bushings keep the joints' names.
    Outside the library: no candidate softens a joint (a mount softens a joint to ground)."""
    name: str
    stiffness: float

    kind = "ball_joint_compliance"
    category = "joint_compliance"
    answer = "outside"
    story = "thesis sec. 5.2.1: joints 'overvalue' the structural stiffness; the ball joints are ideal in the model"
    parameter_specs = (ParameterSpec("stiffness", "N/m", 1e5, 1e11),)
    # outside the loop that splits the wire load between the pads (the split moves by 9e-12, round-off)
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "ball joints"

    def _joints(self, spec) -> list[str]:
        return [n for n, j in spec.joints.items() if j.type == "spherical"]

    def check(self, spec) -> None:
        if not self._joints(spec) or set(self._joints(spec)) & set(spec.bushings):
            raise InputError(f"twin '{self.name}' (ball_joint_compliance)", "needs spherical joints whose names are "
                             "not bushings", self._joints(spec), "use a rig with ball joints")

    def transform_spec(self, spec):
        names = self._joints(spec)
        joints = [spec.joints[n] for n in names]
        spec = _edit.with_joints(spec, drop=names)
        for j in joints:
            spec = _edit.with_bushing(spec, j.name, f"ball joint {j.name}", j.a, j.b, j.at,
                                      (self.stiffness,) * 3 + (0.0,) * 3, (0.0,) * 6, _source(self))
        return spec


@dataclass(frozen=True)
class SectionScale(Twin):
    """The members ``members`` ((a, b), ...) of flexible body ``body`` with their section scaled by
    ``section_scale`` in every dimension (bending ~ scale^4, axial ~ scale^2; the body's mass is kept:
    :func:`model.rig.compile.fe.build_fe` scales the density to it, so mass moves between members):
    part of a cast body thinner or thicker than its beam frame. The library's nearest candidates scale
    a member group's stiffness (``member_stiffness``) or the whole body's (``structural_stiffness``)."""
    name: str
    body: str
    members: tuple
    section_scale: float

    kind = "section_scale"
    category = "structural_stiffness"
    answer = "structural_stiffness"
    story = "thesis sec. 5.1.2: the flexible bodies come from CAD the thesis did not make"
    parameter_specs = (ParameterSpec("section_scale", "", 0.3, 2.0),)
    reaches = _STRUCTURE

    @property
    def location(self) -> str:
        return self.body

    def check(self, spec) -> None:
        _edit.require_flex_body(spec, self.body, f"twin '{self.name}' (section_scale)")
        have = {(m.a, m.b) for m in spec.flex[self.body].members}
        missing = [m for m in self.members if tuple(m) not in have]
        if missing:
            raise InputError(f"twin '{self.name}' (section_scale)", f"members must be members of '{self.body}'",
                             missing, f"use some of {sorted(have)}")

    def transform_spec(self, spec):
        body = spec.flex[self.body]
        chosen = {tuple(m) for m in self.members}
        new = tuple(dataclasses.replace(m, dims=tuple((k, v * self.section_scale) for k, v in m.dims))
                    if (m.a, m.b) in chosen else m for m in body.members)
        return _edit.with_flex(spec, self.body, members=new)


@dataclass(frozen=True)
class SealDrag(Twin):
    """The piston seal takes ``drag`` N off the chamber force at 8 bar, growing with the square root of
    the pressure (an elastomer lip pressed harder): ``F = p A - drag sqrt(p / 8 bar)``. The library's
    ``pressure_law`` is affine in the force (gain and offset), ``pressure_calibration`` a factor."""
    name: str
    drag: float

    kind = "seal_drag"
    category = "pressure_calibration"
    answer = "pressure_calibration"
    story = "thesis sec. 3.1: the pressure is set by screwing a pin into the brake pipe; the piston seal holds some back"
    parameter_specs = (ParameterSpec("drag", "N", 0.0, 1000.0, "lin"),)
    reaches = ("stick_modes", "slip_modes", "break_away", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "chamber"

    def transform_spec(self, spec):
        ch = spec.chamber
        p = ch.pressure or (ch.force / ch.area if ch.area else 8e5)     # Pa: the condition's (operating_overrides)
        return dataclasses.replace(spec, chamber=dataclasses.replace(ch, force=ch.force - self.drag * np.sqrt(p / 8e5)))


TWINS: dict[str, type[Twin]] = {cls.kind: cls for cls in (BearingBody, RigFrame, StribeckFriction, PadLayer,
                                                           BushingLossFactor, GuidePinCompliance, DriveCompliance,
                                                           Resonator, BallJointCompliance, SectionScale, SealDrag)}


def build_twin(kind: str, name: str, **fields) -> Twin:
    """A twin of the registered ``kind`` named ``name`` with ``fields`` (SI)."""
    return build_registered(TWINS, kind, name, fields, "twin")


def twin_spec(spec, twin: Twin):
    """The rig spec copy with ``twin`` built in (checked). InputError for a twin that acts through a
    hook the spec cannot hold (``stribeck_friction``: compile with ``effects=(twin,)`` instead)."""
    if type(twin).friction_law is not Effect.friction_law or type(twin).mass_matrix is not Effect.mass_matrix:
        raise InputError(f"twin '{twin.name}' ({twin.kind})", "acts through a compile hook, not the spec", twin.kind,
                         "compile_rig(spec, effects=(twin,)) instead")
    twin.check(spec)
    return twin.transform_spec(spec)


def default_twins(spec) -> tuple[Twin, ...]:
    """One twin of each kind for ``spec``, values ESTIMATES with their basis:

    - ``hub_bearing``: 1.2 kg (a wheel bearing's outer ring, balls and cage of a mid-size car), ring
      radius 0.04 m, seat 2e8 N/m (ball-bearing radial stiffness 1e8-5e8 N/m) at the disc bearing's
      flexible node;
    - ``rig_frame``: 40 kg of frame moving with the suspension, clamps 5e7 N/m, 2000 N*s/m each;
    - ``stribeck``: drop speed 2 mm/s (slower than eq. 5.2's v_d = 1.8 mm/s cubic), viscous rise
      0.05 s/m (mu +0.0025 at 50 mm/s);
    - ``pad_layer``: 1.14e7 N/m, 250 N*s/m (the rig file's pad-stick estimate, now in series), 0.02 kg;
    - ``rubber_bushings``: loss factor 0.15 at 40 Hz (between modes A and B);
    - ``guide_pins``: 2e7 N/m across, 2000 N*m/rad tilt (rubber-sleeved steel pins);
    - ``drive_compliance``: 2e6 N/m in series (the wire's 3.5e5 N/m drops by 15 %);
    - ``resonator``: 0.3 kg at the bearing's node with its own mode at 90 Hz (a sensor block on a bracket);
    - ``ball_joints``: 5e7 N/m per axis (a rubber-mounted ball joint; steel ones are ~1e8-1e9);
    - ``upright``: the first flexible body's members from its first node thinner by 0.85 in section;
    - ``seal``: 150 N of seal drag at 8 bar.
    """
    hub = disc_joint(spec)
    node = next((e for e in (hub.a, hub.b) if "." in e), None)
    out = [] if node is None else [BearingBody("hub_bearing", node, 1.2, 0.04, 2e8),
                                   Resonator("resonator", node, 0.3, 90.0)]
    out += [RigFrame("rig_frame", 40.0, 5e7, 2000.0), StribeckFriction("stribeck", 2e-3, 0.05),
            PadLayer("pad_layer", 1.14e7, 250.0, 0.02), BushingLossFactor("rubber_bushings", 0.15, 40.0),
            GuidePinCompliance("guide_pins", 2e7, 2000.0), DriveCompliance("drive_compliance", 2e6),
            BallJointCompliance("ball_joints", 5e7), SealDrag("seal", 150.0)]
    body = max(spec.flex.values(), key=lambda b: len(b.members))
    first = body.members[0].a
    out.append(SectionScale("upright", body.name, tuple((m.a, m.b) for m in body.members if first in (m.a, m.b)), 0.85))
    return tuple(out)
