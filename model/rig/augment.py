"""Effects by composition: augmentations applied at compile time without editing the rig file.

Pass a tuple of these to :func:`model.rig.compile.compile_rig` (``augmentations=...``):

- :class:`PointMass`: a mass (kg) at a point (m) of a body, e.g. the bearing balls or brake fluid
  the thesis says the model leaves out (sec. 6.3).
- :class:`GroundCompliance`: replace a joint that fixes a body to ground by a 6x6 spring-damper in
  global axes, e.g. the "softer frame" the thesis suspects behind its high frequencies (sec. 6.3).
- :class:`FrictionLawOverride`: use another friction law (any object with ``mu(v)`` and
  ``dmu_dv(v)``, e.g. from :mod:`model.friction.laws`) in the slip-state linearisation and in the
  compiled model's friction descriptor.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError


@dataclass(frozen=True)
class PointMass:
    """``mass`` kg at ``at`` (m, global) on ``body`` (a rigid body or ``"<flex>.<node>"``)."""
    body: str
    mass: float
    at: tuple[float, float, float] | None = None

    def __post_init__(self):
        if not (np.isfinite(self.mass) and self.mass > 0):
            raise InputError(f"augmentation PointMass on '{self.body}'", "mass must be > 0 kg", self.mass, "give a positive mass")


@dataclass(frozen=True)
class GroundCompliance:
    """Replace grounded fixed joint ``joint`` by springs ``k`` (N/m x3, N*m/rad x3) and dampers ``c``."""
    joint: str
    k: tuple[float, float, float, float, float, float]
    c: tuple[float, float, float, float, float, float] = (0.0,) * 6

    def __post_init__(self):
        for name, v in (("k", self.k), ("c", self.c)):
            if len(v) != 6 or min(v) < 0:
                raise InputError(f"augmentation GroundCompliance at '{self.joint}'", f"{name} must be 6 values >= 0", v,
                                 "give (x, y, z, rx, ry, rz) in N/m and N*m/rad (N*s/m, N*m*s/rad)")


@dataclass(frozen=True)
class FrictionLawOverride:
    """Use ``law`` (an object with ``mu(v)``, ``dmu_dv(v)``, v in m/s) instead of the file's eq. (5.2)."""
    law: object

    def __post_init__(self):
        if not (hasattr(self.law, "mu") and hasattr(self.law, "dmu_dv")):
            raise InputError("augmentation FrictionLawOverride", "law must have mu(v) and dmu_dv(v)", type(self.law).__name__,
                             "use a law from model.friction.laws")


Augmentation = PointMass | GroundCompliance | FrictionLawOverride
