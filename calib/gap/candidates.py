"""Candidate effects of a diagnosis and the coordinates they are fitted in.

The candidates are the library's (:func:`model.rig.effects.candidates.candidate_effects`), or the
ones named with ``--candidates``. Each is fitted along one or two *directions*: a scalar ``s`` per
direction, 0 = the effect absent (the baseline rig), that moves one parameter or a group of
parameters of the same nature together. How ``s`` maps to a parameter follows from the value at
which the parameter means "no effect" (its null, :func:`null_value`) and its scale:

==============  ==================  ===============================  ===================================
rule            null                value at s                       examples
==============  ==================  ===============================  ===================================
``amount``      0                   ``s * a`` (s >= 0)               added mass, slip-velocity decay
``compliance``  infinite (rigid)    ``a / s`` (s >= 0)               mount stiffnesses (k and k_r together)
``factor``      finite, log scale   ``null * 1.5^s``                 stiffness scale, wire damping, pad k_t
``offset``      finite, lin scale   ``null + d * s``                 mu_s scale, mu_d/mu_s, pressure scale,
                                                                     pressure-centroid offsets
==============  ==================  ===============================  ===================================

``a`` is the candidate's start (the library's best prior estimate) when it differs from the null,
else 5 % of the parameter's physical range; ``d`` is 5 % of the range. A parameter in no direction
stays at the candidate's start (a mount's damping). ``s`` is bounded so every parameter stays inside
its physical bounds. For the evidence the internal coordinate of a parameter is ``ln v`` (log scale)
or ``v / range`` (lin), and ``dx/ds`` converts a posterior width in ``s`` to it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from core.errors import InputError
from model.rig.effects.base import Effect

FACTOR_STEP = math.log(1.5)
# kinds whose runs are slow on the switch law's exact path (a slip-velocity decay makes the switch
# simulator integrate its slip phases: ~20 s per 6 s run instead of ~0.5 s): screened with one run
SLOW_KINDS = ("slip_velocity_decay",)
RANGE_FRACTION = 0.05
# the directions of the library's kinds (parameters moved together); others: one per parameter
DIRECTIONS = {
    "added_mass": (("mass",),),
    "compliant_mount": (("stiffness", "rotational_stiffness"),),
    "framed_mount": (("stiffness", "rotational_stiffness"),),
    "structural_stiffness": (("scale",),),
    "friction_levels": (("static_scale",), ("kinetic_ratio",)),
    "slip_velocity_decay": (("decay",),),
    "pad_compliance": (("stiffness",),),
    "pressure_centroid": (("radial_offset",), ("circumferential_offset",)),
    "wire_damping": (("scale",),),
    "pressure_calibration": (("scale",),),
    "compliant_foundation": (("stiffness", "rotational_stiffness"),),
    "member_stiffness": (("scale",),),
    "structural_damping": (("flex_scale",), ("bushing_scale",)),
    "pressure_law": (("gain",), ("offset",)),
}


def null_value(effect: Effect, parameter: str, spec) -> float:
    """The value of ``parameter`` at which ``effect`` changes nothing on ``spec`` (module docstring)."""
    kind = effect.kind
    if (kind, parameter) in (("added_mass", "mass"), ("framed_mount", "frame_mass")):
        return 0.0
    if kind in ("compliant_mount", "framed_mount", "compliant_foundation"):
        if parameter == "base_mass":
            return float(effect.base_mass)
        return 0.0 if parameter == "damping" else math.inf
    if kind == "friction_levels":
        return spec.friction.mu_d / spec.friction.mu_s if parameter == "kinetic_ratio" else 1.0
    if kind == "pad_compliance":
        law = spec.contact_law
        if parameter == "stiffness":
            return law.tangential_stiffness
        return law.tangential_damping
    if kind in ("structural_stiffness", "wire_damping", "pressure_calibration", "member_stiffness",
                "structural_damping"):
        return 1.0
    if kind == "pressure_law":
        return 1.0 if parameter == "gain" else 0.0
    if kind in ("slip_velocity_decay", "pressure_centroid"):
        return 0.0
    return float(getattr(effect, parameter))   # unknown kind: its start is taken as "no change"


@dataclass(frozen=True)
class Axis:
    """One parameter's rule along a direction: ``rule``, ``null``, step ``a``, physical bounds, scale."""

    parameter: str
    rule: str
    null: float
    step: float
    lower: float
    upper: float
    scale: str

    def value(self, s: float) -> float:
        if self.rule == "amount":
            return s * self.step
        if self.rule == "compliance":
            return self.step / s
        if self.rule == "factor":
            return self.null * math.exp(FACTOR_STEP * s)
        return self.null + self.step * s

    def s_bounds(self) -> tuple[float, float]:
        if self.rule == "amount":
            return 0.0, self.upper / self.step
        if self.rule == "compliance":
            return 0.0, self.step / self.lower
        if self.rule == "factor":
            return math.log(self.lower / self.null) / FACTOR_STEP, math.log(self.upper / self.null) / FACTOR_STEP
        return (self.lower - self.null) / self.step, (self.upper - self.null) / self.step

    def internal(self, v: float) -> float:
        return math.log(v) if self.scale == "log" else v / (self.upper - self.lower)

    def internal_range(self) -> float:
        if self.scale == "log":
            return math.log(self.upper / max(self.lower, 1e-300))
        return 1.0

    def dx_ds(self, s: float) -> float:
        """d internal / d s at ``s`` (central difference; for the evidence)."""
        lo, hi = self.s_bounds()
        h = 1e-4 * max(abs(s), 1.0)
        a, b = max(s - h, lo + 1e-12 if self.rule in ("amount", "compliance") else lo), min(s + h, hi)
        va, vb = (min(max(self.value(x), self.lower), self.upper) for x in (a, b))
        return (self.internal(vb) - self.internal(va)) / (b - a)


@dataclass(frozen=True)
class Candidate:
    """A candidate effect at its start (``effect``) and its fit ``directions`` (tuples of :class:`Axis`)."""

    effect: Effect
    directions: tuple

    @property
    def name(self) -> str:
        return self.effect.name

    @property
    def category(self) -> str:
        return self.effect.category

    @property
    def location(self) -> str:
        return self.effect.location

    @property
    def n_directions(self) -> int:
        return len(self.directions)

    def one_sided(self, k: int) -> bool:
        return self.directions[k][0].rule in ("amount", "compliance")

    def screening_steps(self, k: int) -> tuple[float, ...]:
        """The direction coordinates screened along direction ``k``: 1 and 3 from the null one-sided,
        -1 and 1 two-sided, -0.5 and 0.5 for a factor (x/÷ 1.22: a whole knuckle 1.5x softer moves its
        modes past their neighbours, and the matched modes of the screening runs swap), one run at 2
        for :data:`SLOW_KINDS`."""
        if self.effect.kind in SLOW_KINDS:
            return (2.0,) if self.one_sided(k) else (1.0,)
        if self.one_sided(k):
            return (1.0, 3.0)
        return (-0.5, 0.5) if self.directions[k][0].rule == "factor" else (-1.0, 1.0)

    def s_bounds(self) -> list[tuple[float, float]]:
        out = []
        for axes in self.directions:
            lo, hi = -math.inf, math.inf
            for a in axes:
                a_lo, a_hi = a.s_bounds()
                lo, hi = max(lo, a_lo), min(hi, a_hi)
            out.append((lo, hi))
        return out

    def at(self, s) -> Effect | None:
        """The effect at direction coordinates ``s`` (None: every direction at its null, no effect)."""
        if all(abs(v) < 1e-12 for v in s):
            return None
        e = self.effect
        for axes, sk in zip(self.directions, s):
            for a in axes:
                if a.rule in ("amount", "compliance") and sk <= 0:
                    v = a.lower if a.rule == "amount" else a.upper   # the nearest physical value to "absent"
                else:
                    v = a.value(sk)
                e = e.with_parameter(a.parameter, float(min(max(v, a.lower), a.upper)))
        return e

    def parameters_at(self, s) -> dict:
        """{effect.<name>.<param>: SI value} at ``s`` (the start's value for parameters in no direction)."""
        e = self.at(s) or self.effect
        return {f"effect.{self.name}.{p.name}": p.value for p in e.parameters()}


def _axis(effect: Effect, parameter: str, spec) -> Axis:
    p = {q.name: q for q in effect.parameters()}[parameter]
    null = null_value(effect, parameter, spec)
    span = p.upper - p.lower
    if null == 0.0 and p.lower < 0.0:
        rule, step = "offset", RANGE_FRACTION * span
    elif null == 0.0:
        rule = "amount"
        step = p.value if p.value > 0 else RANGE_FRACTION * span
    elif math.isinf(null):
        rule, step = "compliance", p.value
    elif p.scale == "log":
        rule, step = "factor", FACTOR_STEP
    else:
        rule, step = "offset", RANGE_FRACTION * span
    return Axis(parameter, rule, float(null), float(step), float(p.lower), float(p.upper), p.scale)


def make_candidate(effect: Effect, spec) -> Candidate:
    """The :class:`Candidate` of ``effect`` with its directions (module docstring)."""
    groups = DIRECTIONS.get(effect.kind, tuple((p,) for p in effect.parameter_fields))
    directions = []
    for group in groups:
        axes = tuple(_axis(effect, p, spec) for p in group if p in effect.parameter_fields)
        if axes:
            directions.append(axes)
    if not directions:
        raise InputError(f"candidate '{effect.name}' ({effect.kind})", "needs a numeric parameter to fit", None,
                         "choose an effect with parameters")
    return Candidate(effect, tuple(directions))


def select_candidates(spec, names=None) -> tuple[Candidate, ...]:
    """The library's default candidates of ``spec``, or those named ``names`` (InputError for an unknown name)."""
    from model.rig.effects.candidates import candidate_effects

    pool = {e.name: e for e in candidate_effects(spec)}
    if names:
        unknown = [n for n in names if n not in pool]
        if unknown:
            raise InputError("--candidates", f"must name candidates of rig '{spec.name}'", unknown,
                             f"choose from {sorted(pool)}")
        chosen = [pool[n] for n in dict.fromkeys(names)]
    else:
        chosen = list(pool.values())
    return tuple(make_candidate(e, spec) for e in chosen)


def describe(candidate: Candidate, s=None) -> dict:
    e = candidate.effect if s is None else (candidate.at(s) or candidate.effect)
    d = e.describe()
    return {**d, "parameters": candidate.parameters_at(s) if s is not None else d["parameters"]}


__all__ = ["Axis", "Candidate", "describe", "make_candidate", "null_value", "select_candidates"]
