"""The default candidate effects of a rig: a small set (~25 for the thesis rig) to screen in a gap diagnosis.

:func:`candidate_effects` ``(spec)`` enumerates, in this order:

===============================  ============================  =============================================
name                             effect                        start (basis)
===============================  ============================  =============================================
``mass@<body>``                  added_mass per rigid group     :data:`MASS_ESTIMATES` kg by body name, else
                                 (bodies on fixed joints), at   :data:`DEFAULT_MASS` (bolts, fluid, bearing)
                                 the member the estimates name
                                 or the heaviest; not the
                                 drive's slider
``mass@<hub node>``              added_mass at the flexible     :data:`MASS_ESTIMATES` (bearing outer ring)
                                 node of the disc's bearing
``mount@<joint>``                compliant_mount per fixed      :data:`MOUNT_STIFFNESS` N/m,
                                 joint to ground (consoles)     :data:`MOUNT_ROTATIONAL_STIFFNESS` N*m/rad
``foundation``                  compliant_foundation: one      :data:`FOUNDATION_STIFFNESS` N/m,
                                 base under every ground        :data:`FOUNDATION_ROTATIONAL_STIFFNESS`
                                 attachment                     N*m/rad, :data:`FOUNDATION_MASS` kg
``stiffness@<flex>``             structural_stiffness per       scale 1 (no change)
                                 flexible body
``stiffness@<flex>.<group>``     member_stiffness per member    scale 1 (no change)
                                 group (:func:`member_groups`)
``damping``                      structural_damping (flexible   1, 1 (no change)
                                 bodies, bushings)
``friction_levels``              mu_s scale, mu_d/mu_s ratio    1, the file's mu_d/mu_s (no change)
``slip_decay``                   slip_velocity_decay            0 s/m (no change)
``pad_compliance``               pad tangential stiffness       the file's value, else :data:`PAD_STIFFNESS`
``pressure_centroid``            r_e and arc offsets            0 m, 0 m (no change)
``wire_damping``                 eq. 4.9 coefficient scale      eq. 4.7 / the file's (3.166 for the thesis rig)
``pressure_law``                 chamber force gain and offset  1, 0 N (the file's 2200 N; 8 bar gives 1.028);
                                 (pressure_calibration is its   the gain alone is pressure_calibration's
                                 gain alone: not listed twice)  scale
===============================  ============================  =============================================

Every start lies inside the effect's bounds. Starts are the best prior estimate: the thesis's own
correction where it gives one (eq. 4.7 for the wire), an engineering estimate for masses and mounts
(the model lacks them; "no mass" is not a value), and "no change" where nothing is known. Each
candidate is meant to be added alone or with others at other locations; two effects on one joint
exclude each other (an InputError from :func:`model.rig.effects.check_effects`).
"""
from __future__ import annotations

import math

from model.rig.compile.assemble import merge_rigid
from model.rig.effects.base import Effect
from model.rig.effects.contact import FrictionLevels, PadCompliance, PressureCentroid, SlipVelocityDecay
from model.rig.effects.loads import WIRE_DAMPING_EQ_4_7, PressureLaw, WireDamping
from model.rig.effects.structural import (AddedMass, CompliantFoundation, CompliantMount, MemberStiffness,
                                          StructuralDamping, StructuralStiffness, member_groups)
from model.rig.effects import _edit
from model.rig.spec.geometry import disc_joint

# kg, ESTIMATES of what the thesis says the model lacks (sec. 6.3: "ball bearings, bolts, brake fluids")
MASS_ESTIMATES = {
    "disc": 0.5,        # bearing inner ring + wheel studs (5 x 30 g) + hub bolts, rotating with the disc
    "caliper": 0.1,     # brake fluid in the housing (~20 ml, 1.05 kg/l), banjo and bleed bolts
    "piston": 0.05,     # fluid column behind the piston (30 mm bore)
    "ghost_1": 0.05,    # an M12 bolt of the ball-joint bracket (PART_10)
    "ghost_2": 0.05,    # the other bracket bolt (PART_11)
    "hub": 0.8,         # the bearing outer ring and balls, in the knuckle's hub bore (node name)
}
DEFAULT_MASS = 0.1           # kg, a bolt set or a fluid volume at a rigid body the table does not name
MOUNT_STIFFNESS = 1e7        # N/m, ESTIMATE: a bolted bracket on a welded steel frame, ~10x the UCA bushings
MOUNT_ROTATIONAL_STIFFNESS = 1e5   # N*m/rad, ESTIMATE: MOUNT_STIFFNESS times (0.1 m bolt pattern)^2
PAD_STIFFNESS = 1.14e7       # N/m, the rig file's estimate (normal law's tangent stiffness x G/E)
PAD_DAMPING = 250.0          # N*s/m, the rig file's estimate (loss factor 0.2 of the pad on that spring)
FOUNDATION_STIFFNESS = 1e8   # N/m, ESTIMATE: a welded frame clamped to a beam table, ~10x a bolted bracket
FOUNDATION_ROTATIONAL_STIFFNESS = 1e7   # N*m/rad, ESTIMATE: FOUNDATION_STIFFNESS times (0.3 m clamp spacing)^2
FOUNDATION_MASS = 40.0       # kg, ESTIMATE: the frame that moves with the suspension (the rig_frame twin's 40 kg)


def _clip(effect_cls, field: str, value: float) -> float:
    lo, hi = effect_cls.parameter_spec(field).bounds
    return min(max(value, lo), hi)


def _masses(spec) -> list[Effect]:
    groups, _ = merge_rigid(spec)
    drive = spec.joints[spec.drive.joint]
    moved = {drive.a, drive.b}            # the prescribed slider: a mass there changes nothing
    out = []
    for heaviest, group in groups.items():
        if moved & set(group.members):
            continue
        # at the member the estimates name (the piston of the piston-plate-pad group), else the heaviest
        name = next((b for b in group.members if b in MASS_ESTIMATES), heaviest)
        out.append(AddedMass(f"mass@{name}", name, _clip(AddedMass, "mass", MASS_ESTIMATES.get(name, DEFAULT_MASS))))
    hub = disc_joint(spec)
    for end in (hub.a, hub.b):
        if "." in end:   # the bearing's seat on a flexible body (knuckle.hub)
            node = end.partition(".")[2]
            out.append(AddedMass(f"mass@{end}", end, _clip(AddedMass, "mass", MASS_ESTIMATES.get(node, DEFAULT_MASS))))
    return out


def candidate_effects(spec) -> tuple[Effect, ...]:
    """The default candidate effects of ``spec`` (see the module docstring for names, starts, bases)."""
    out = _masses(spec)
    out += [CompliantMount(f"mount@{j}", j, MOUNT_STIFFNESS, MOUNT_ROTATIONAL_STIFFNESS)
            for j in _edit.grounded_fixed_joints(spec)]
    out.append(CompliantFoundation("foundation", FOUNDATION_STIFFNESS, FOUNDATION_ROTATIONAL_STIFFNESS, FOUNDATION_MASS))
    out += [StructuralStiffness(f"stiffness@{b}", b, 1.0) for b in spec.flex]
    out += [MemberStiffness(f"stiffness@{b}.{g}", b, g, 1.0) for b in spec.flex for g in member_groups(spec.flex[b])]
    out.append(StructuralDamping("damping", 1.0, 1.0))
    f, law = spec.friction, spec.contact_law
    out.append(FrictionLevels("friction_levels", 1.0, _clip(FrictionLevels, "kinetic_ratio", f.mu_d / f.mu_s)))
    out.append(SlipVelocityDecay("slip_decay", 0.0))
    stiff = law.tangential_stiffness if law.compliant_stick else PAD_STIFFNESS
    damp = law.tangential_damping if law.compliant_stick else PAD_DAMPING
    out.append(PadCompliance("pad_compliance", _clip(PadCompliance, "stiffness", stiff),
                             _clip(PadCompliance, "damping", damp)))
    out.append(PressureCentroid("pressure_centroid", 0.0, 0.0))
    coefficient = spec.wire.damping_coefficient
    scale = WIRE_DAMPING_EQ_4_7 / coefficient if coefficient > 0 and math.isfinite(coefficient) else 1.0
    out.append(WireDamping("wire_damping", _clip(WireDamping, "scale", scale)))
    out.append(PressureLaw("pressure_law", 1.0, 0.0))
    return tuple(out)
