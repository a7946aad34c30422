"""The effects of the library, one module per group (protocol: :mod:`model.rig.effects.base`).

- :mod:`.structural`: ``added_mass``, ``compliant_mount``, ``framed_mount``, ``compliant_foundation``
  (category compliant_mount), ``structural_stiffness``, ``member_stiffness`` (structural_stiffness),
  ``structural_damping``;
- :mod:`.contact`: ``friction_levels``, ``slip_velocity_decay``, ``friction_law_override`` (category
  friction_law), ``pad_compliance``, ``pressure_centroid`` (pressure_distribution);
- :mod:`.loads`: ``wire_damping``, ``pressure_calibration``, ``pressure_law`` (pressure_calibration).

:data:`LIBRARY` lists them in that order; :data:`model.rig.effects.EFFECTS` registers them by kind.
"""
from __future__ import annotations

from model.rig.effects.contact import (FrictionLawOverride, FrictionLevels, PadCompliance, PressureCentroid,
                                       SlipVelocityDecay)
from model.rig.effects.loads import PressureCalibration, PressureLaw, WireDamping
from model.rig.effects.structural import (AddedMass, CompliantFoundation, CompliantMount, FramedMount, MemberStiffness,
                                          StructuralDamping, StructuralStiffness)

LIBRARY = (AddedMass, CompliantMount, FramedMount, CompliantFoundation, StructuralStiffness, MemberStiffness,
           StructuralDamping, FrictionLevels, SlipVelocityDecay, FrictionLawOverride, PadCompliance, PressureCentroid,
           WireDamping, PressureCalibration, PressureLaw)

__all__ = ["AddedMass", "CompliantFoundation", "CompliantMount", "FramedMount", "FrictionLawOverride", "FrictionLevels",
           "LIBRARY", "MemberStiffness", "PadCompliance", "PressureCalibration", "PressureCentroid", "PressureLaw",
           "SlipVelocityDecay", "StructuralDamping", "StructuralStiffness", "WireDamping"]
