"""Effects on the rig's loads: the wire's damping (eq. 4.9) and the chamber force (pressure calibration)."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from model.rig.effects.base import Effect, ParameterSpec

# eq. (4.7) gamma = eta_0 sqrt(m k) with the thesis's wire test (f_1, f_2, f_0 = 38.5, 40.7, 39.4 Hz,
# m = 10 kg, k_B L_B = 2.022e5 N): gamma = eta_0 sqrt(m k_B L_B) L^-0.5 = 79.41 N*s/m^0.5 * L^-0.5
# (calib.data.wire.wire_damping); eq. (4.9) prints 25.08, the same without the 10 kg
WIRE_DAMPING_EQ_4_7 = 79.41   # N*s/m^0.5


@dataclass(frozen=True)
class WireDamping(Effect):
    """The wire's damping coefficient (eq. 4.9, c = coefficient / sqrt(L)) multiplied by ``scale``.
    ``scale`` = 79.41 / 25.08 = 3.166 is eq. (4.7) with the 10 kg test mass that eq. (4.9) dropped
    (:data:`WIRE_DAMPING_EQ_4_7`); the viscous equivalent of the hysteretic loss is exact only at the
    test resonance, so the rig's value is an estimate either way."""
    name: str
    scale: float

    kind = "wire_damping"
    category = "wire_damping"
    story = ("thesis sec. 4.2, eq. 4.7-4.9: gamma = eta_0 sqrt(m k) printed as 25.08 L^-0.5, which is "
             "eta_0 sqrt(k) without the 10 kg mass (79.4 L^-0.5 with it); sec. 5.2.2 uses it for the wire")
    parameter_specs = (ParameterSpec("scale", "", 0.1, 10.0, meaning="factor on the wire's damping coefficient"),)
    reaches = ("stick_modes", "slip_modes", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "wire"

    def transform_spec(self, spec):
        wire = dataclasses.replace(spec.wire, damping_coefficient=spec.wire.damping_coefficient * self.scale)
        return dataclasses.replace(spec, wire=wire)


@dataclass(frozen=True)
class PressureCalibration(Effect):
    """The chamber (brake) force multiplied by ``scale``: the force on the piston differs from the
    rig file's p*pi*r_p^2 (transducer calibration, effective piston area, seal friction). The normal
    forces, the pads' contact stiffness and the break-away follow it."""
    name: str
    scale: float

    kind = "pressure_calibration"
    category = "pressure_calibration"
    story = ("thesis sec. 3.1, 4.3.2 and 5.2.2: the pressure is set by screwing a pin into the brake pipe and read "
             "by a transducer; 8 bar on r_p = 30 mm is 2262 N, the model uses 2200 N (7.8e5 Pa in eq. 4.10)")
    parameter_specs = (ParameterSpec("scale", "", 0.5, 1.5, "lin", "actual chamber force / the rig file's"),)
    # the pad split is linear elastic and independent of N (measured change 4e-12, round-off)
    reaches = ("stick_modes", "slip_modes", "break_away", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "chamber"

    def transform_spec(self, spec):
        return dataclasses.replace(spec, chamber=dataclasses.replace(spec.chamber, force=spec.chamber.force * self.scale))


@dataclass(frozen=True)
class PressureLaw(Effect):
    """The chamber (brake) force as an affine law of the rig file's: ``gain * F - offset`` N (``offset``
    N: a piston seal's drag, a transducer's zero; ``gain``: its calibration and the effective piston
    area). The normal forces, the pads' contact stiffness and the break-away follow it; a law that
    leaves no clamp force at a condition makes its static equilibrium fail there."""
    name: str
    gain: float
    offset: float = 0.0

    kind = "pressure_law"
    category = "pressure_calibration"
    story = ("thesis sec. 3.1 and 4.3.2: the pressure is set by screwing a pin into the brake pipe and read by a "
             "transducer; the piston seal holds some of the force back, and 8 bar on r_p = 30 mm is 2262 N where "
             "the model uses 2200 N")
    parameter_specs = (
        ParameterSpec("gain", "", 0.5, 1.5, "lin", "chamber force per rig-file force"),
        ParameterSpec("offset", "N", -1000.0, 1000.0, "lin", "force taken off at every pressure"),
    )
    reaches = ("stick_modes", "slip_modes", "break_away", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "chamber"

    def transform_spec(self, spec):
        ch = spec.chamber
        return dataclasses.replace(spec, chamber=dataclasses.replace(ch, force=self.gain * ch.force - self.offset))
