"""Pad-disc effects: the friction law's levels and velocity dependence, the pads' tangential
compliance, the normal-pressure centroid.

Friction effects act through the ``friction_law`` hook on the law of every kind that
:func:`model.rig.friction.rig_friction_law` builds ("adams" eq. 5.2, "regularized", "switch"), so they
reach the slip-state linearisation, the break-away (the law's peak), the static-friction feature and
both driven runs. Path dependence (LuGre, thesis discussion D) is not here: the rig's time paths take
memoryless laws ``mu(v)`` only (docs/effects.md, "Not in the library").
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from core.errors import InputError
from model.friction import AdamsStepLaw, ExponentialLaw, SwitchLaw
from model.friction.shaped import VelocityDecayLaw
from model.rig.effects.base import STRUCTURAL_PATHS, Effect, ParameterSpec
from model.rig.spec.geometry import contact_directions, disc_joint

_FRICTION = ("slip_modes", "break_away", "friction_law", "adams_run", "switch_run")


@dataclass(frozen=True)
class FrictionLawOverride(Effect):
    """Use ``law`` (an object with ``mu(v)``, ``dmu_dv(v)``, ``peak()``, v in m/s, e.g. from
    :mod:`model.friction.laws`) on every analysis path instead of the rig file's law. A developer's
    tool without parameters; the library's friction effects carry theirs. A law that is not a
    :class:`~model.friction.SwitchLaw` sends the "switch" driven run to the smooth solver."""
    name: str
    law: object

    kind = "friction_law_override"
    category = "friction_law"
    story = "thesis sec. 2.1.1: the friction law can be written in several forms (eq. 2.2, 2.3, 5.2)"
    reaches = _FRICTION

    def check(self, spec) -> None:
        if not (hasattr(self.law, "mu") and hasattr(self.law, "dmu_dv")):
            raise InputError(f"effect '{self.name}' (friction_law_override)", "law must have mu(v) and dmu_dv(v)",
                             type(self.law).__name__, "use a law from model.friction.laws")

    @property
    def location(self) -> str:
        return "pads"

    def friction_law(self, law, kind: str, spec):
        return self.law


def _with_levels(law, static_scale: float, kinetic_ratio: float, effect: str):
    """``law`` with mu_s -> static_scale * mu_s and mu_d (mu_k, mag) -> kinetic_ratio * (new mu_s)."""
    if isinstance(law, AdamsStepLaw):
        mu_s = static_scale * law.mu_s
        return dataclasses.replace(law, mu_s=mu_s, mu_d=kinetic_ratio * mu_s)
    if isinstance(law, SwitchLaw):
        mu_s = static_scale * law.mu_s
        return dataclasses.replace(law, mu_s=mu_s, mu_k=kinetic_ratio * mu_s)
    if isinstance(law, ExponentialLaw):   # mu_s = mag * fr: the level the curve would reach without overlap
        mu_s = static_scale * law.mag * law.fr
        return dataclasses.replace(law, mag=kinetic_ratio * mu_s, fr=1.0 / kinetic_ratio)
    if isinstance(law, VelocityDecayLaw):   # the decay starts at the new law's peak
        return VelocityDecayLaw(_with_levels(law.base, static_scale, kinetic_ratio, effect), law.delta)
    raise InputError(f"effect '{effect}' (friction_levels)", "acts on eq. 5.2, the exponential and the switch law",
                     type(law).__name__, "put friction_levels before effects that replace the law")


@dataclass(frozen=True)
class FrictionLevels(Effect):
    """Static and kinetic friction levels: mu_s -> ``static_scale`` * mu_s, mu_d ->
    ``kinetic_ratio`` * (new mu_s), on the law of every kind (eq. 5.2 mu_s/mu_d, the switch law's
    mu_s/mu_k, the exponential law's mag*fr/mag). The ratio keeps mu_d <= mu_s for every value in the
    bounds; ``kinetic_ratio`` = mu_d/mu_s of the rig file leaves mu_d's share unchanged."""
    name: str
    static_scale: float
    kinetic_ratio: float

    kind = "friction_levels"
    category = "friction_law"
    story = ("thesis sec. 4.3.2 and 5.2.3: mu_s = 0.34 from eq. 4.10 (the printed inputs give 0.328, and the "
             "break-away holds any sprag contribution, discussion C), mu_d = 0.26 'approximated'")
    parameter_specs = (
        ParameterSpec("static_scale", "", 0.5, 2.0, "lin", "factor on the static coefficient mu_s"),
        ParameterSpec("kinetic_ratio", "", 0.3, 1.0, "lin", "mu_d / mu_s after the effect"),
    )
    reaches = _FRICTION

    @property
    def location(self) -> str:
        return "pads"

    def friction_law(self, law, kind: str, spec):
        return _with_levels(law, self.static_scale, self.kinetic_ratio, self.name)


@dataclass(frozen=True)
class SlipVelocityDecay(Effect):
    """Slip friction decaying with the slip speed, ``1 / (1 + decay |v|)``, the switch law's eq. (2.4)
    form (Leine et al. 1998): on the switch law its ``delta`` (the exact closed-form switch
    simulator then falls back to integrating the slip phases), on the smooth laws a
    :class:`~model.friction.shaped.VelocityDecayLaw` counted from their peak (mu_s and the break-away
    unchanged). ``decay`` s/m; 0 changes nothing."""
    name: str
    decay: float

    kind = "slip_velocity_decay"
    category = "friction_law"
    story = ("thesis sec. 2.1.1-2.2.1 and eq. 2.4: a friction coefficient falling with the sliding speed is what "
             "makes stick-slip self-excited; sec. 5.2.3: eq. 5.2 holds mu_d constant above v_d = 1.8 mm/s, while the "
             "rig runs at 1-10 mm/s and slips faster")
    parameter_specs = (ParameterSpec("decay", "s/m", 0.0, 300.0, "lin", "delta of mu_k / (1 + delta |v|)"),)
    reaches = ("slip_modes", "friction_law", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "pads"

    def friction_law(self, law, kind: str, spec):
        if self.decay == 0:
            return law
        if isinstance(law, SwitchLaw):
            if law.delta != 0:
                raise InputError(f"effect '{self.name}' (slip_velocity_decay)", "needs a switch law without decay",
                                 law.delta, "use one slip_velocity_decay effect per model")
            return dataclasses.replace(law, delta=self.decay)
        return VelocityDecayLaw(law, self.decay)


@dataclass(frozen=True)
class PadCompliance(Effect):
    """The pads' tangential (stick) compliance: ``stiffness`` N/m and ``damping`` N*s/m per pad and
    in-plane direction, in series with the friction interface (friction-layer shear, asperities).
    Sets the rig file's ``contact_law.tangential_stiffness`` / ``tangential_damping``: the statics'
    pad load split, the stick state and the switch-law run's elasto-plastic stick. The eq. (5.2) run
    and the slip state have no stick spring (eq. 5.2's stick is the law's creep below v_s): they see
    the effect only through the static state they start from."""
    name: str
    stiffness: float
    damping: float = 0.0

    kind = "pad_compliance"
    category = "pad_compliance"
    story = ("thesis sec. 5.2.3: ADAMS's contact has no tangential stiffness, its stick is eq. 5.2's creep below "
             "v_s; discussion D: the slip-to-stick transition is not described correctly")
    parameter_specs = (
        ParameterSpec("stiffness", "N/m", 1e5, 1e10, meaning="tangential stick stiffness per pad and direction"),
        ParameterSpec("damping", "N*s/m", 0.0, 1e4, "lin", "tangential stick damping per pad and direction"),
    )
    # the slip state and the eq. 5.2 run only through the static configuration (slip eigenvalues ~1e-7)
    reaches = STRUCTURAL_PATHS

    @property
    def location(self) -> str:
        return "pads"

    def transform_spec(self, spec):
        law = dataclasses.replace(spec.contact_law, tangential_stiffness=self.stiffness, tangential_damping=self.damping)
        return dataclasses.replace(spec, contact_law=law)


@dataclass(frozen=True)
class PressureCentroid(Effect):
    """The pads' normal-force centroid moved off the pad centre (the contact points of the rig file):
    ``radial_offset`` m outwards from the axle (the effective friction radius r_e of eq. 4.10 grows by
    it) and ``circumferential_offset`` m along the arc at that radius in the disc surface's sliding
    direction (positive: towards the trailing edge). Both pads alike. A non-uniform pressure moves the line of the normal force;
    the sprag-slip geometric lock itself (a friction force growing beyond mu N) needs a tilting pad
    contact and is not modelled."""
    name: str
    radial_offset: float
    circumferential_offset: float = 0.0

    kind = "pressure_centroid"
    category = "pressure_distribution"
    story = ("thesis discussion C: the pad-disc pressure is expected to be hyperbolic from wedging (Fig. 7.1), "
             "its centroid angled towards the friction force; the model keeps the pads parallel with a central "
             "normal force. Sec. 4.3.2: r_e = 0.137 m enters mu_s = 0.34 (eq. 4.10)")
    parameter_specs = (
        ParameterSpec("radial_offset", "m", -0.025, 0.025, "lin", "centroid shift outwards from the axle"),
        ParameterSpec("circumferential_offset", "m", -0.04, 0.04, "lin", "centroid shift along the disc's sliding direction"),
    )
    reaches = STRUCTURAL_PATHS

    @property
    def location(self) -> str:
        return "pads"

    def transform_spec(self, spec):
        rev = disc_joint(spec)
        centre = np.array(rev.at)
        moved = {}
        for n, c in spec.contacts.items():
            radial, sliding = contact_directions(spec, c)
            rel = np.array(c.at) - centre
            r = rel @ radial + self.radial_offset
            angle = self.circumferential_offset / r      # along the arc at the new radius
            at = centre + (rel - (rel @ radial) * radial) + r * (np.cos(angle) * radial + np.sin(angle) * sliding)
            moved[n] = dataclasses.replace(c, at=tuple(float(x) for x in at))
        return dataclasses.replace(spec, contacts=MappingProxyType(moved))
