"""Friction laws: the friction coefficient as a function of relative velocity.

Convention for every law here: ``mu(v)`` has the sign of the relative velocity ``v`` (m/s), so the
friction force on the body that sees the surface move at ``v`` relative to it is ``+mu(v) * N``
along that motion, and the dissipated power ``mu(v) * N * v`` is never negative. Laws are frozen
dataclasses; ``mu`` and ``dmu_dv`` (1/(m/s)) accept floats, numpy arrays (vectorised) and casadi
symbols.

Sources (Fransson 2016, the seed thesis): Appendix B code and eq. (2.2); eq. (2.3); eq. (5.2) with
ADAMS's STEP; eq. (2.4) (switch model, Leine et al. 1998); LuGre (Canudas de Wit et al. 1995) as the
path-dependent law the thesis's discussion (D) asks for.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from core.errors import InputError
from model.friction._ops import ops_for


def _require(name: str, value: float, rule: str, ok: bool, fix: str) -> None:
    if not ok:
        raise InputError(f"friction parameter '{name}'", rule, value, fix)


@dataclass(frozen=True)
class ExponentialLaw:
    """The regularized law that Appendix B's code computes (``xprim3_3m``).

    ``mu(v) = mag*(1-exp(-beta*|eps*v|)) * (1+(fr-1)*exp(-alfa*|eps*v|)) * sign(eps*v)``

    Eq. (2.2) as printed reads ``mu_k*[1 - exp(-beta|eps|v)*(1+(mu_s/mu_k-1)*exp(-alfa|eps v|))]``,
    which is ``mu_k*(1-fr) < 0`` just above v = 0 (friction pushing along the slip); the code's
    product form is the one the thesis ran and is implemented here. ``mag`` is the kinetic
    coefficient (the limit at large speed), ``fr`` the static/kinetic ratio the curve would reach
    if rise and decay did not overlap; with the thesis's alfa = 50, beta = 1000 they do, and the peak
    is about 1.187*mag (see :meth:`peak`), not fr*mag.
    """

    mag: float = 0.402
    fr: float = 1.25
    alfa: float = 50.0
    beta: float = 1000.0
    epsi: float = 100.0

    def __post_init__(self):
        _require("mag", self.mag, "must be >= 0", self.mag >= 0, "use the kinetic coefficient, e.g. 0.4")
        _require("fr", self.fr, "must be >= 1 (static >= kinetic)", self.fr >= 1, "use mu_s/mu_k, e.g. 1.25")
        _require("alfa", self.alfa, "must be >= 0", self.alfa >= 0, "use a decay rate in s/m, e.g. 50")
        _require("beta", self.beta, "must be > 0", self.beta > 0, "use a rise rate in s/m, e.g. 1000")
        _require("epsi", self.epsi, "must be != 0", self.epsi != 0, "use a scale factor, e.g. 100")

    def _speed(self, s, op):
        g = self.mag * (1 - op.exp(-self.beta * s)) * (1 + (self.fr - 1) * op.exp(-self.alfa * s))
        dg = self.mag * (self.beta * op.exp(-self.beta * s) * (1 + (self.fr - 1) * op.exp(-self.alfa * s))
                         - (1 - op.exp(-self.beta * s)) * (self.fr - 1) * self.alfa * op.exp(-self.alfa * s))
        return g, dg

    def mu(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        g, _ = self._speed(op.abs(self.epsi * v), op)
        return g * op.sign(self.epsi * v)

    def dmu_dv(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        _, dg = self._speed(op.abs(self.epsi * v), op)
        return dg * abs(self.epsi)

    def peak(self) -> tuple[float, float]:
        """Relative velocity (m/s) and value of the curve's maximum: the effective static coefficient."""
        if self.fr == 1 or self.alfa == 0:
            return np.inf, self.mag * self.fr
        d = lambda s: float(self._speed(s, ops_for(s))[1])  # noqa: E731
        hi = 1.0 / self.beta
        while d(hi) > 0:
            hi *= 2
        s = brentq(d, 0.0, hi, xtol=1e-18, rtol=1e-15)
        return s / abs(self.epsi), float(self._speed(s, ops_for(s))[0])


@dataclass(frozen=True)
class GaussianStribeckLaw:
    """Eq. (2.3): ``mu = a1*exp(a2*v^2) + a3*v + a4``, applied to the speed and signed.

    As printed the law is a curve for v >= 0 (it is not odd). Here ``mu(v) = r(v)*(a1*exp(a2*v^2) +
    a3*|v| + a4)`` with ``r = tanh(v/v_reg)`` so that it is odd and smooth; ``v_reg = 0`` gives the
    sign function (discontinuous at 0, for use with event-driven integration only). With a2 < 0,
    ``a1 + a4`` is the static and ``a4`` the kinetic coefficient, ``a3`` a viscous term.
    """

    a1: float = 0.08
    a2: float = -1.0e6   # 1/(m/s)^2
    a3: float = 0.0      # 1/(m/s)
    a4: float = 0.26
    v_reg: float = 1.0e-5  # m/s

    def __post_init__(self):
        _require("a2", self.a2, "must be <= 0 so the curve decays", self.a2 <= 0, "use a negative value, e.g. -1e6")
        _require("v_reg", self.v_reg, "must be >= 0", self.v_reg >= 0, "use a small velocity, e.g. 1e-5")

    def _parts(self, v, op):
        s = op.abs(v)
        h = self.a1 * op.exp(self.a2 * s * s) + self.a3 * s + self.a4
        dh = 2 * self.a2 * s * self.a1 * op.exp(self.a2 * s * s) + self.a3  # d/ds
        if self.v_reg == 0:
            r, dr = op.sign(v), 0 * v
        else:
            r = op.tanh(v / self.v_reg)
            dr = (1 - r * r) / self.v_reg
        return h, dh, r, dr

    def mu(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        h, _, r, _ = self._parts(v, op)
        return r * h

    def dmu_dv(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        h, dh, r, dr = self._parts(v, op)
        return dr * h + r * dh * op.sign(v)


def adams_step(x, x0, h0, x1, h1):
    """ADAMS's STEP: cubic from (x0, h0) to (x1, h1), flat outside; x0 < x1. Returns (value, d/dx)."""
    op = ops_for(x)
    x = op.asarray(x)
    span = x1 - x0
    d = (x - x0) / span
    val = h0 + (h1 - h0) * d * d * (3 - 2 * d)
    der = (h1 - h0) * 6 * d * (1 - d) / span
    if op is not ops_for(0.0):  # casadi expression
        val = op.where(x <= x0, h0, op.where(x >= x1, h1, val))
        der = op.where(x <= x0, 0, op.where(x >= x1, 0, der))
        return val, der
    val = np.where(x <= x0, h0, np.where(x >= x1, h1, val))
    der = np.where((x <= x0) | (x >= x1), 0.0, der)
    return val, der


@dataclass(frozen=True)
class AdamsStepLaw:
    """The ADAMS contact friction law of eq. (5.2), built on ADAMS's cubic STEP.

    The printed branches have a typo: the third branch is written for ``-v_s < v < v_d``; the listed
    properties (mu(+-v_s) = -+mu_s, mu(0) = 0, mu(+-v_d) = -+mu_d) need ``-v_s < v < v_s``. Also,
    the middle branch's STEP is printed as ``step(|v|, v_d, mu_d, v_s, mu_s)`` with x0 > x1, which
    ADAMS's STEP does not accept; the intended curve is ``step(|v|, v_s, mu_s, v_d, mu_d)`` (the same
    cubic, written with x0 < x1). ADAMS's sign is negative for positive v (it is the force opposing
    the motion of the body that moves at v); this class keeps the project convention (``mu`` has
    the sign of the relative velocity): ``mu = -mu_ADAMS`` (see :meth:`mu_adams`).
    """

    mu_s: float = 0.34
    mu_d: float = 0.26
    v_s: float = 0.06e-3  # m/s
    v_d: float = 1.8e-3   # m/s

    def __post_init__(self):
        _require("v_s", self.v_s, "must be > 0", self.v_s > 0, "use a stiction velocity, e.g. '0.06 mm/s'")
        _require("v_d", self.v_d, f"must be > v_s = {self.v_s} m/s", self.v_d > self.v_s,
                 "use a transition velocity above v_s, e.g. '1.8 mm/s'")
        _require("mu_s", self.mu_s, "must be >= 0", self.mu_s >= 0, "use the static coefficient, e.g. 0.34")
        _require("mu_d", self.mu_d, "must be >= 0", self.mu_d >= 0, "use the dynamic coefficient, e.g. 0.26")

    def _eval(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        s = op.abs(v)
        inner, d_inner = adams_step(v, -self.v_s, -self.mu_s, self.v_s, self.mu_s)
        mid, d_mid = adams_step(s, self.v_s, self.mu_s, self.v_d, self.mu_d)
        sg = op.sign(v)
        val = op.where(s < self.v_s, inner, op.where(s <= self.v_d, mid * sg, self.mu_d * sg))
        der = op.where(s < self.v_s, d_inner, op.where(s <= self.v_d, d_mid, 0 * v))
        return val, der

    def mu(self, v):
        return self._eval(v)[0]

    def dmu_dv(self, v):
        return self._eval(v)[1]

    def mu_adams(self, v):
        """Eq. (5.2) with ADAMS's own sign (negative for positive v)."""
        return -self.mu(v)

    def peak(self) -> tuple[float, float]:
        return self.v_s, self.mu_s


@dataclass(frozen=True)
class SwitchLaw:
    """The non-smooth law of eq. (2.4): set-valued at zero relative velocity (Leine's switch model).

    In slip ``mu(v) = sign(v) * mu_k / (1 + delta*|v|)`` (``delta`` = 0: Coulomb with a kinetic
    coefficient; ``mu_k = mu_s`` with ``delta`` > 0 is the law of Leine et al. 1998); at ``v = 0`` the
    coefficient is any value in ``[-mu_s, mu_s]`` (:meth:`mu_set`), fixed by the stick constraint.
    An event-driven solver (``model.solve.event_driven``) uses ``mu_s`` and :meth:`mu` for v != 0.
    ``mu(0)`` returns 0 (the set's midpoint) so that plotting the curve is defined.
    """

    mu_s: float = 0.5
    mu_k: float = 0.4
    delta: float = 0.0  # s/m

    def __post_init__(self):
        _require("mu_k", self.mu_k, f"must be in [0, mu_s = {self.mu_s}]", 0 <= self.mu_k <= self.mu_s,
                 "use a kinetic coefficient not above the static one")
        _require("delta", self.delta, "must be >= 0", self.delta >= 0, "use a decay in s/m, e.g. 3")

    def mu(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        return op.sign(v) * self.mu_k / (1 + self.delta * op.abs(v))

    def dmu_dv(self, v):
        """Slope of the slip branch (v != 0); at v = 0 the law has no derivative (returns 0 there)."""
        op = ops_for(v)
        v = op.asarray(v)
        return op.where(v == 0, 0 * v, -self.mu_k * self.delta / (1 + self.delta * op.abs(v)) ** 2)

    def mu_set(self, v) -> tuple[float, float]:
        """The admissible interval of mu at the scalar velocity ``v``."""
        if v == 0:
            return -self.mu_s, self.mu_s
        m = float(self.mu(v))
        return m, m

    def peak(self) -> tuple[float, float]:
        return 0.0, self.mu_s


@dataclass(frozen=True)
class LuGreLaw:
    """LuGre (Canudas de Wit et al. 1995), written for the friction coefficient (force / N).

    Bristle state ``z`` (m): ``dz/dt = v - sigma0*|v|*z/g(v)``, ``g(v) = mu_c + (mu_s-mu_c)*exp(-(v/v_s)^2)``;
    ``mu = sigma0*z + sigma1*dz/dt + sigma2*v``. Path dependent: friction depends on the history
    through z, which gives pre-sliding, hysteresis and a lower re-stick friction than break-away.
    :meth:`mu` and :meth:`dmu_dv` give the steady-state curve (z at its equilibrium), the same
    interface as the memoryless laws; :meth:`mu_state`, :meth:`dz_dt` and their partials are for
    time integration.
    """

    mu_s: float = 0.34
    mu_c: float = 0.26
    v_s: float = 1.0e-3       # m/s, Stribeck velocity
    sigma0: float = 1.0e5     # 1/m, bristle stiffness per unit normal force
    sigma1: float = 300.0     # s/m, bristle damping per unit normal force
    sigma2: float = 0.0       # s/m, viscous

    def __post_init__(self):
        for name in ("sigma0", "v_s", "mu_c"):
            _require(name, getattr(self, name), "must be > 0", getattr(self, name) > 0, "use a positive value")

    def g(self, v):
        op = ops_for(v)
        return self.mu_c + (self.mu_s - self.mu_c) * op.exp(-(v / self.v_s) ** 2)

    def dz_dt(self, v, z):
        op = ops_for(v, z)
        return v - self.sigma0 * op.abs(v) * z / self.g(v)

    def mu_state(self, v, z):
        return self.sigma0 * z + self.sigma1 * self.dz_dt(v, z) + self.sigma2 * v

    def mu(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        return op.sign(v) * self.g(v) + self.sigma2 * v

    def dmu_dv(self, v):
        op = ops_for(v)
        v = op.asarray(v)
        dg = -2 * v / self.v_s ** 2 * (self.mu_s - self.mu_c) * op.exp(-(v / self.v_s) ** 2)
        return op.sign(v) * dg + self.sigma2

    def peak(self) -> tuple[float, float]:
        return 0.0, self.mu_s


FRICTION_LAWS = {
    "regularized": ExponentialLaw,
    "stribeck": GaussianStribeckLaw,
    "adams": AdamsStepLaw,
    "switch": SwitchLaw,
    "lugre": LuGreLaw,
}
