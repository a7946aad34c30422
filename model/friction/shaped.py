"""Friction laws with a velocity-dependent slip branch, for the rig's unmodelled-friction effects.

* :class:`VelocityDecayLaw` -- any memoryless law whose slip friction decays with the slip speed as
  the switch law's eq. (2.4) slip branch does, ``1 / (1 + delta |v|)``, counted from the law's peak so
  that the static coefficient (the peak, the break-away) is kept exactly. On eq. (5.2) the slip
  branch beyond v_d is then ``mu_d / (1 + delta (|v| - v_s))``: the switch law
  ``SwitchLaw(mu_s, mu_d, delta)`` shifted by v_s (relative difference ``delta v_s / (1 + delta |v|)``,
  below 1.2 % for delta <= 200 s/m and the rig's v_s = 0.06 mm/s).
* :class:`StribeckStepLaw` -- eq. (5.2)'s cubic rise to mu_s at v_s, then an exponential Stribeck drop
  towards mu_d with a characteristic speed and a viscous (rising) slope: a curve of another shape
  than eq. (5.2) or the decay above can make (the slip branch rises again at high speed).

Both follow :mod:`model.friction.laws`'s convention (``mu`` has the sign of ``v``, m/s) and accept
floats, numpy arrays and casadi symbols.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from core.errors import InputError
from model.friction._ops import ops_for
from model.friction.laws import adams_step

OPERATING_SPEED = 1.0   # m/s: the slip speeds StribeckStepLaw.peak searches (rig slips stay below ~0.1 m/s)


@dataclass(frozen=True)
class VelocityDecayLaw:
    """``mu(v) = base.mu(v) / (1 + delta * max(|v| - onset, 0))``.

    base : a memoryless law (``mu``, ``dmu_dv``, ``peak``); delta : s/m, >= 0; onset : m/s, the speed
    the decay starts at (default: the base law's peak speed, so ``peak()`` is the base law's).
    """
    base: object
    delta: float
    onset: float | None = None

    def __post_init__(self):
        if not (math.isfinite(self.delta) and self.delta >= 0):
            raise InputError("friction parameter 'delta'", "must be >= 0 s/m", self.delta, "use a decay in s/m, e.g. 20")
        onset = float(self.base.peak()[0]) if self.onset is None else float(self.onset)
        if not (math.isfinite(onset) and onset >= 0):
            raise InputError("friction parameter 'onset'", "must be a finite speed >= 0 m/s", onset,
                             "give the speed the decay starts at (the base law has no finite peak)")
        object.__setattr__(self, "onset", onset)

    def _factor(self, v, op):
        s = op.abs(v)
        excess = op.where(s > self.onset, s - self.onset, 0 * s)
        D = 1.0 / (1.0 + self.delta * excess)
        dD = op.where(s > self.onset, -self.delta * op.sign(v) * D * D, 0 * s)
        return D, dD

    def mu(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        return self.base.mu(v) * self._factor(v, op)[0]

    def dmu_dv(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        D, dD = self._factor(v, op)
        return self.base.dmu_dv(v) * D + self.base.mu(v) * dD

    def peak(self) -> tuple[float, float]:
        """The base law's peak (the decay starts there and only lowers the curve beyond it)."""
        return self.base.peak()


@dataclass(frozen=True)
class StribeckStepLaw:
    """Eq. (5.2)'s cubic from -mu_s at -v_s to mu_s at v_s, then for ``|v| >= v_s``
    ``sign(v) * (mu_d + (mu_s - mu_d) exp(-(|v| - v_s) / v_stribeck) + slope (|v| - v_s))``.

    mu_s, mu_d : -; v_s : m/s; v_stribeck : m/s, the drop's characteristic speed; slope : s/m (>= 0),
    the viscous rise of the slip branch.
    """
    mu_s: float = 0.34
    mu_d: float = 0.26
    v_s: float = 0.06e-3
    v_stribeck: float = 1.0e-3
    slope: float = 0.0

    def __post_init__(self):
        for name, ok, rule in (("v_s", self.v_s > 0, "must be > 0 m/s"), ("v_stribeck", self.v_stribeck > 0,
                               "must be > 0 m/s"), ("slope", self.slope >= 0, "must be >= 0 s/m"),
                               ("mu_d", 0 <= self.mu_d <= self.mu_s, f"must be in [0, mu_s = {self.mu_s}]")):
            if not ok:
                raise InputError(f"friction parameter '{name}'", rule, getattr(self, name), "give a physical value")

    def _eval(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        s = op.abs(v)
        inner, d_inner = adams_step(v, -self.v_s, -self.mu_s, self.v_s, self.mu_s)
        x = s - self.v_s
        drop = (self.mu_s - self.mu_d) * op.exp(-x / self.v_stribeck)
        outer = self.mu_d + drop + self.slope * x
        d_outer = -drop / self.v_stribeck + self.slope
        val = op.where(s < self.v_s, inner, op.sign(v) * outer)
        der = op.where(s < self.v_s, d_inner, d_outer)
        return val, der

    def mu(self, v):
        return self._eval(v)[0]

    def dmu_dv(self, v):
        return self._eval(v)[1]

    def peak(self) -> tuple[float, float]:
        """Maximum over |v| <= OPERATING_SPEED: the slip branch is convex, so it is at v_s or at the
        range's end (where the viscous slope may have lifted it above mu_s)."""
        end = float(self.mu(OPERATING_SPEED))
        return (self.v_s, self.mu_s) if self.mu_s >= end else (OPERATING_SPEED, end)
