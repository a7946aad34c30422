"""The Poincare map of the exact switch-law rig and its exact Jacobian (shooting's building block).

Periodicity modulo the drive. The disc spin is a cyclic coordinate: in the reduced rig the pure disc
spin ``d`` (``P d`` = the free coordinate z[0]) has ``K d = 0``, ``C d = 0``, ``g d = 0``,
``f0 . d = 0`` (checked: |K d| / |K| ~ 1e-13), so the equations are invariant under

    (q, s, t) -> (q + q_d D, s + (w q_d + u0) D, t + D),      q_d = d v / (g_w . d),

the rig at time t + D with the disc turned on by the drive advance v D (the wire elongation
``e0 + v t - g_w q``, the stick springs ``w q - s`` and the normal forces do not change). A stick-slip
cycle is periodic in the quotient: ``Y = X - t_X D_vec`` (``D_vec = [q_d, 0, w q_d + u0, 0, 1]``),
the state moved back to t = 0. (A system with no wire has ``q_d = 0``: time shift only.)

Poincare map. Section: the break-away of one pad (default: the gross slip onset, a pad breaking
away while every pad sticks). ``P(Y)`` runs the exact path (:mod:`model.solve.switch_exact`) from Y
with the section's pad modes to the k-th next section event and shifts back; any number of
pad-slip patterns may happen in between. Every phase is linear and every transition is linear in
the state once the discrete outcome is fixed, so ``P`` is smooth wherever the event pattern does not
change, and its Jacobian is exact: per phase ``exp(Z tau)`` and the event-time correction
``dX = (I - X' c^T / (c . X')) exp(Z tau) dX0`` (the saltation term), per transition its reset
matrix. A fixed point is found by Newton on ``P(Y) - Y`` (the section event fixes the phase, so
``DP - I`` is regular: the flow direction is a zero multiplier of DP, there is no multiplier 1).

Parameter sensitivities of ``P`` (for :func:`model.rig.orbit.limit_cycle.frequency_gradient`): forward
through the same closed forms -- the Frechet derivative of ``exp(A tau)`` in the eigenbasis
(:meth:`model.solve.lti_phase.LTIPhase.flow_derivative`), the event-row and reset-row derivatives,
the drive's shift. The rows are polynomials of degree <= 2 in the system's fields (the re-stick
anchor's ``1 / k_t`` aside), so a central difference with a 1e-6 relative step is exact to ~1e-10.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from core.errors import EvaluationFailure
from model.solve.event_driven import STICK
from model.solve.switch_exact import ContactSystem, Engine, Friction, Phase, simulate_exact


@dataclass(frozen=True)
class Section:
    """Break-away of ``contact`` leaving the pads in ``modes_plus``; ``gross``: from all pads stuck."""
    contact: int
    modes_plus: tuple
    gross: bool

    def matches(self, ev) -> bool:
        return (ev.kind == "slip" and ev.contact == self.contact and tuple(ev.modes_plus) == self.modes_plus
                and (not self.gross or all(md == STICK for md in ev.modes_minus)))


@dataclass(frozen=True, eq=False)
class Point:
    """A system, its law and the symmetry direction ``d`` (m,) of the cyclic coordinate (None: time shift only)."""
    system: ContactSystem
    law: Friction
    d: np.ndarray | None = None

    def drift_vector(self) -> np.ndarray:
        """D_vec (nX,) of the module docstring."""
        s = self.system
        m, nc = s.m, s.n_contacts
        qd = np.zeros(m)
        if self.d is not None and s.wire_g is not None:
            qd = self.d * s.wire_speed / float(s.wire_g @ self.d)
        u0 = np.zeros(nc) if s.u0 is None else s.u0
        return np.r_[qd, np.zeros(m), s.w @ qd + u0, 0.0, 1.0]


def shifted(point: Point, X: np.ndarray) -> np.ndarray:
    """The state moved back to t = 0 along the drive symmetry."""
    n = X.size
    return X - X[n - 1] * point.drift_vector()


def _axpy(point: Point, h: float, dpoint: Point) -> Point:
    """point + h dpoint, field by field (None stays None; integer-like structure is unchanged)."""
    def comb(a, b):
        if a is None or b is None:
            return a
        return np.asarray(a, float) + h * np.asarray(b, float) if isinstance(a, np.ndarray) else a + h * b
    sys_kw = {f.name: comb(getattr(point.system, f.name), getattr(dpoint.system, f.name))
              for f in dataclasses.fields(ContactSystem)}
    law = Friction(point.law.mu_s + h * dpoint.law.mu_s, point.law.mu_k + h * dpoint.law.mu_k)
    return Point(ContactSystem(**sys_kw), law, point.d)


def zero_direction(point: Point) -> Point:
    """A Point of zero derivatives with the structure of ``point``."""
    kw = {f.name: (None if getattr(point.system, f.name) is None else 0 * np.asarray(getattr(point.system, f.name), float))
          for f in dataclasses.fields(ContactSystem)}
    for name in ("wire_k", "wire_c", "wire_e0", "wire_speed"):
        kw[name] = 0.0
    return Point(ContactSystem(**kw), Friction(0.0, 0.0), point.d)


def _relative_size(point: Point, dpoint: Point) -> float:
    """Largest relative change of a field per unit step along ``dpoint``."""
    r = max(abs(dpoint.law.mu_s) / point.law.mu_s, abs(dpoint.law.mu_k) / max(point.law.mu_k, 1e-300))
    for f in dataclasses.fields(ContactSystem):
        a, b = getattr(point.system, f.name), getattr(dpoint.system, f.name)
        if a is None or b is None:
            continue
        size = float(np.max(np.abs(a))) if np.size(a) else 0.0
        if size > 0:
            r = max(r, float(np.max(np.abs(b))) / size)
    return r


class _Rows:
    """Directional derivatives of a phase's rows and of the reset maps by central differences with a
    step changing the fields by 1e-6 relative: the rows are polynomials of degree <= 2 in the fields
    (no truncation error) except the re-stick anchor's 1/k_t (truncation ~1e-12); round-off ~1e-10."""

    def __init__(self, point: Point, dpoint: Point):
        r = _relative_size(point, dpoint)
        eps = 1e-6 / r if r > 0 else 1.0
        self.eps = eps
        self.plus = Engine(_axpy(point, eps, dpoint).system, _axpy(point, eps, dpoint).law)
        self.minus = Engine(_axpy(point, -eps, dpoint).system, _axpy(point, -eps, dpoint).law)
        self.dvec = (_axpy(point, eps, dpoint).drift_vector() - _axpy(point, -eps, dpoint).drift_vector()) / (2 * eps)

    def phase(self, modes, ev_index):
        a, b = Phase(self.plus.system, self.plus.law, modes), Phase(self.minus.system, self.minus.law, modes)
        d = lambda x, y: (x - y) / (2 * self.eps)   # noqa: E731
        return d(a.Rdot, b.Rdot), d(a.event_rows[ev_index], b.event_rows[ev_index])

    def reset(self, modes, trigger, new_modes):
        return (self.plus.reset_map(modes, trigger, new_modes) - self.minus.reset_map(modes, trigger, new_modes)) / (2 * self.eps)


def free_indices(system: ContactSystem) -> np.ndarray:
    """Indices of X that a section state varies: q, q' and (compliant) the anchors."""
    m, nc = system.m, system.n_contacts
    return np.arange(2 * m + (nc if system.compliant else 0))


def return_map(point: Point, Y: np.ndarray, section: Section, k: int = 1, *, engine: Engine | None = None,
               t_max: float = 10.0, directions=(), max_step: float = 1e-4):
    """P^k(Y): run from the section state Y (t = 0) to the k-th next section event.

    Returns (Y_next (nX,), T s, events, DP (n_free, n_free), dT_dY (n_free,), [(dP/dp (n_free,), dT/dp)]
    for each direction (a :class:`Point` of field derivatives)). Raises EvaluationFailure if the
    section is not reached within ``t_max`` s."""
    eng = Engine(point.system, point.law) if engine is None else engine
    L = eng.layout
    count = [0]

    def stop(ev):
        if section.matches(ev):
            count[0] += 1
        return count[0] >= k

    run = simulate_exact(eng.system, eng.law, np.array([0.0, t_max]), X0=Y, modes0=section.modes_plus, stop=stop,
                         engine=eng, max_step=max_step)
    if count[0] < k:
        raise EvaluationFailure(f"the section (break-away of pad {section.contact}) was not reached {k} times "
                                f"within {t_max:g} s")
    free = free_indices(eng.system)
    J = np.zeros((L.n, free.size))
    J[free, np.arange(free.size)] = 1.0
    rows = [_Rows(point, dp) for dp in directions]
    dX = [np.zeros(L.n) for _ in directions]
    modes, X_start = eng.settle(np.asarray(Y, float), section.modes_plus)
    if modes != tuple(section.modes_plus):
        raise EvaluationFailure(f"the section state is not consistent: pads {modes} instead of {section.modes_plus}")
    J = eng.projector(modes) @ J
    for ev in run.events:
        modes = ev.modes_minus
        ph = eng.phase(modes)
        lti = ph.lti
        tau = ev.t - X_start[L.t]
        M = ph.Ebar @ lti.transition(tau) @ ph.Pi
        kev = ph.events.index(ev.trigger)
        c = ph.event_rows[kev]
        Xdot = ph.Rdot @ ev.X_minus
        rate = float(c @ Xdot)
        if abs(rate) < 1e-300:
            raise EvaluationFailure(f"grazing {ev.kind} of pad {ev.contact} at t = {ev.t:.9g} s: the map is not differentiable there")
        R = eng.reset_map(modes, ev.trigger, ev.modes_plus)
        MJ = M @ J
        J = R @ (MJ - np.outer(Xdot, c @ MJ) / rate)
        z_s = ph.Pi @ X_start
        for j, r in enumerate(rows):
            dRdot, dc = r.phase(modes, kev)
            dZ = ph.Pi @ dRdot @ ph.Ebar
            nx = ph.nx
            flow = ph.Ebar[:, :nx] @ lti.flow_derivative(dZ[:nx, :nx], dZ[:nx, nx:], tau, z_s)
            dx = M @ dX[j] + flow
            dtau = -(c @ dx + dc @ ev.X_minus) / rate
            dX[j] = R @ (dx + Xdot * dtau) + r.reset(modes, ev.trigger, ev.modes_plus) @ ev.X_minus
        X_start = ev.X_plus
    X_end = run.events[-1].X_plus
    T = float(X_end[L.t])
    Dv = point.drift_vector()
    S = np.eye(L.n) - np.outer(Dv, np.eye(L.n)[L.t])    # Y = X - X_t D_vec
    DP = (S @ J)[free]
    dT_dY = J[L.t]
    out = [((S @ dX[j] - T * r.dvec)[free], float(dX[j][L.t])) for j, r in enumerate(rows)]
    return S @ X_end, T, run.events, DP, dT_dY, out
