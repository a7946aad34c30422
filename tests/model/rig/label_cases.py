"""The effects of the library and their twins as paths of one amount, for the label tests: each
``(effect_at(amount), start, end)`` goes from an amount where the rig is unmodified (to MAC 0.99) to
a value that moves the modes (and, for the effects that add a body, at a fixed local frequency of that
body, so the path crosses no mode: see :func:`tests.model.rig.added_body.continued`)."""
from __future__ import annotations


from model.friction import SwitchLaw
from model.rig.effects import library as L
from model.rig.effects import twins as T
from model.rig.effects.structural import FRAME_RADIUS_OF_GYRATION

FRAME_MASS = 5.0    # kg: the framed mount's frame, softened from rigid to 1e6 N/m (its own modes then at 71 Hz,
                    # above mode B: the path sweeps them down from 22 kHz without crossing A or B)


def _framed(k):
    return L.FramedMount("frame@JOINT_14", "JOINT_14", FRAME_MASS, k, k * FRAME_RADIUS_OF_GYRATION ** 2)


def _bearing(m):
    # the twin's own 1.2 kg on 2e8 N/m sits at 2.05 kHz; grown at that frequency
    return T.BearingBody("hub_bearing", "knuckle.hub", m, 0.04, 2e8 * m / 1.2)


# kind -> (effect at amount, start, end); every kind of EFFECTS and TWINS appears (the tests check)
PATHS = {
    "added_mass": (lambda m: L.AddedMass("mass@knuckle.hub", "knuckle.hub", m), 1e-3, 3.0),
    "compliant_mount": (lambda k: L.CompliantMount("mount@JOINT_9", "JOINT_9", k, k * 0.01), 1e12, 2e6),
    "framed_mount": (_framed, 1e11, 1e6),
    "structural_stiffness": (lambda s: L.StructuralStiffness("stiffness@knuckle", "knuckle", s), 1.0, 0.5),
    "friction_levels": (lambda s: L.FrictionLevels("friction_levels", s, 0.5), 1.0, 1.5),
    "friction_law_override": (lambda mu_d: L.FrictionLawOverride("coulomb", SwitchLaw(0.34, mu_d)), 0.26, 0.2),
    "slip_velocity_decay": (lambda d: L.SlipVelocityDecay("slip_decay", d), 1e-3, 100.0),
    "pad_compliance": (lambda k: L.PadCompliance("pad_compliance", k, 250.0), 1e10, 2e6),
    "pressure_centroid": (lambda x: L.PressureCentroid("pressure_centroid", x - 1e-3, 0.0), 1e-3, 0.021),
    "wire_damping": (lambda s: L.WireDamping("wire_damping", s), 1.0, 10.0),
    "pressure_calibration": (lambda s: L.PressureCalibration("pressure_calibration", s), 1.0, 1.5),
    "bearing_body": (_bearing, 1e-3, 1.2),
    "rig_frame": (lambda k: T.RigFrame("rig_frame", 40.0, k, 2000.0), 1e12, 5e7),
    "stribeck_friction": (lambda v: T.StribeckFriction("stribeck", v, 0.05), 1e-3, 2e-3),
    "pad_layer": (lambda k: T.PadLayer("pad_layer", k, 250.0, 0.02), 1e10, 1.14e7),
    "bushing_loss_factor": (lambda e: T.BushingLossFactor("rubber_bushings", e, 40.0), 1e-4, 0.3),
    "guide_pin_compliance": (lambda k: T.GuidePinCompliance("guide_pins", k, k * 1e-4), 1e11, 2e7),
    "drive_compliance": (lambda k: T.DriveCompliance("drive_compliance", k), 1e10, 2e6),
    # issue 16's richer category models and twins
    "compliant_foundation": (lambda k: L.CompliantFoundation("foundation", k, k * 0.1, 40.0), 1e12, 5e7),
    "member_stiffness": (lambda s: L.MemberStiffness("stiffness@knuckle.s_top", "knuckle", "s_top", s), 1.0, 0.6),
    "structural_damping": (lambda s: L.StructuralDamping("damping", s, s), 1.0, 3.0),
    "pressure_law": (lambda g: L.PressureLaw("pressure_law", g, 0.0), 1.0, 1.5),
    # measured: at section scale 0.8 and below (bending <= 0.41x) the continuation of B is mode 3 while MAC
    # names mode 4 (0.62 against 0.25, beyond the ambiguity margin, unflagged): the limit of a MAC label
    # under a strong local change (docs/mode_labels.md); the path stops at 0.9 (bending 0.66x)
    "section_scale": (lambda s: T.SectionScale("knuckle_upright", "knuckle", (("hub", "s_top"), ("s_top", "top")), s),
                      1.0, 0.9),
    # the part's own resonance held at 2 kHz, far above the band, while its mass grows
    "resonator": (lambda m: T.Resonator("resonator", "knuckle.hub", m, 2000.0), 1e-3, 1.0),
    "ball_joint_compliance": (lambda k: T.BallJointCompliance("ball_joints", k), 1e11, 5e7),
    "seal_drag": (lambda d: T.SealDrag("seal", d), 1e-3, 200.0),
}
