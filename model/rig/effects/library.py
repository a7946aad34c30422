"""The effects of the library, one module per group (protocol: :mod:`model.rig.effects.base`).

- :mod:`.structural`: ``added_mass``, ``compliant_mount``, ``framed_mount`` (both category
  compliant_mount), ``structural_stiffness``;
- :mod:`.contact`: ``friction_levels``, ``slip_velocity_decay``, ``friction_law_override`` (category
  friction_law), ``pad_compliance``, ``pressure_centroid`` (pressure_distribution);
- :mod:`.loads`: ``wire_damping``, ``pressure_calibration``.

:data:`LIBRARY` lists them in that order; :data:`model.rig.effects.EFFECTS` registers them by kind.
"""
from __future__ import annotations

from model.rig.effects.contact import (FrictionLawOverride, FrictionLevels, PadCompliance, PressureCentroid,
                                       SlipVelocityDecay)
from model.rig.effects.loads import PressureCalibration, WireDamping
from model.rig.effects.structural import AddedMass, CompliantMount, FramedMount, StructuralStiffness

LIBRARY = (AddedMass, CompliantMount, FramedMount, StructuralStiffness, FrictionLevels, SlipVelocityDecay,
           FrictionLawOverride, PadCompliance, PressureCentroid, WireDamping, PressureCalibration)

__all__ = ["AddedMass", "CompliantMount", "FramedMount", "FrictionLawOverride", "FrictionLevels", "LIBRARY",
           "PadCompliance", "PressureCalibration", "PressureCentroid", "SlipVelocityDecay", "StructuralStiffness",
           "WireDamping"]
