"""Pad-mode phases of the exact switch-law path: the system, its rows on the state, the transitions.

:class:`ContactSystem` (the linear structure with contacts and a wire, mass-normalised) and
:class:`Friction`; :class:`Phase` holds one pad-mode pattern's linear rows on the state
``X = [q, q', s, 1, t]`` (acceleration, contact forces, normal forces, wire tension, slip velocities,
event functionals) and its closed form (:class:`model.solve.lti_phase.LTIPhase`, built on first use);
:class:`Engine` caches the phases and applies the transitions (break-away, re-stick, reversal) and
their linear reset maps. The physics is described in :mod:`model.solve.switch_exact`.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from core.errors import EvaluationFailure, InputError
from model.solve.event_driven import SLIP_NEG, SLIP_POS, STICK
from model.solve.lti_phase import LTIPhase

SETTLE_TOL = 1e-9        # relative excess of |F| over mu_s N accepted in stick (round-off of the located event)


@dataclass(frozen=True, eq=False)
class ContactSystem:
    """See the module docstring. Arrays: K, C (m, m) 1/s^2, 1/s; f0 (m,), f1 (m,) per s;
    wire_g (m,) or None; w, g (n_c, m); u0, N0, k_n, c_n (n_c,); k_t, c_t (n_c,) N/m, N*s/m or None
    (rigid stick); s0 (n_c,) m anchors at t = 0 (compliant only)."""
    K: np.ndarray
    C: np.ndarray
    f0: np.ndarray
    w: np.ndarray
    g: np.ndarray
    N0: np.ndarray
    k_n: np.ndarray
    c_n: np.ndarray
    f1: np.ndarray | None = None
    u0: np.ndarray | None = None
    wire_g: np.ndarray | None = None
    wire_k: float = 0.0
    wire_c: float = 0.0
    wire_e0: float = 0.0
    wire_speed: float = 0.0
    k_t: np.ndarray | None = None
    c_t: np.ndarray | None = None
    s0: np.ndarray | None = None

    @property
    def m(self) -> int:
        return self.K.shape[0]

    @property
    def n_contacts(self) -> int:
        return self.w.shape[0]

    @property
    def compliant(self) -> bool:
        return self.k_t is not None

    @property
    def n_state(self) -> int:
        return 2 * self.m + self.n_contacts + 2


@dataclass(frozen=True)
class Friction:
    """The switch law's coefficients: slip ``mu_k / (1 + delta |u|)``. With ``delta = 0`` (Coulomb) every
    phase is linear; with ``delta > 0`` the slip phases are integrated (:mod:`model.solve.switch_decay`)."""
    mu_s: float
    mu_k: float
    delta: float = 0.0


class Layout:
    """Index ranges of X = [q, q', s, 1, t]."""

    def __init__(self, m, nc):
        self.m, self.nc = m, nc
        self.q, self.v = slice(0, m), slice(m, 2 * m)
        self.s = slice(2 * m, 2 * m + nc)
        self.one, self.t = 2 * m + nc, 2 * m + nc + 1
        self.n = 2 * m + nc + 2


class Phase:
    """One pad-mode pattern of a :class:`ContactSystem`: its rows on X and its closed form.

    Attributes: accel (m, nX) q'' rows; force, normal (n_c, nX); tension (nX,) or None; slip (n_c, nX);
    Ebar (nX, nz) / Pi (nz, nX) embedding of the phase coordinates z = [x; u] (rigid stuck contacts
    removed); lti the closed form of z; events [(kind, contact, new_mode)] with rows (n_ev, nX)."""

    def __init__(self, system: ContactSystem, law: Friction, modes: tuple):
        s, L = system, Layout(system.m, system.n_contacts)
        self.modes, self.layout = modes, L
        m, nc, nX = s.m, s.n_contacts, L.n
        u0 = np.zeros(nc) if s.u0 is None else np.asarray(s.u0, float)
        f1 = np.zeros(m) if s.f1 is None else np.asarray(s.f1, float)
        N = np.zeros((nc, nX))
        N[:, L.q], N[:, L.v], N[:, L.one] = s.k_n[:, None] * s.g, s.c_n[:, None] * s.g, s.N0
        slip = np.zeros((nc, nX))
        slip[:, L.v], slip[:, L.one] = s.w, u0
        a = np.zeros((m, nX))
        a[:, L.q], a[:, L.v], a[:, L.one], a[:, L.t] = -s.K, -s.C, s.f0, f1
        tension = None
        if s.wire_g is not None:
            tension = np.zeros(nX)
            tension[L.q], tension[L.v] = -s.wire_k * s.wire_g, -s.wire_c * s.wire_g
            tension[L.one] = s.wire_k * s.wire_e0 + s.wire_c * s.wire_speed
            tension[L.t] = s.wire_k * s.wire_speed
            a += np.outer(s.wire_g, tension)
        F = np.zeros((nc, nX))
        for i, md in enumerate(modes):
            if md != STICK:
                F[i] = -md * law.mu_k * N[i]
            elif s.compliant:
                F[i, L.q], F[i, L.t], F[i, L.s.start + i] = -s.k_t[i] * s.w[i], -s.k_t[i] * u0[i], s.k_t[i]
                F[i] -= s.c_t[i] * slip[i]
        stuck_rigid = [] if s.compliant else [i for i, md in enumerate(modes) if md == STICK]
        for i in range(nc):
            if i not in stuck_rigid:
                a += np.outer(s.w[i], F[i])
        self.accel_free = a.copy()     # before the rigid constraints' forces (the decaying-slip phases need it)
        if stuck_rigid:
            W = s.w[stuck_rigid]
            WWt = W @ W.T
            lam = -np.linalg.solve(WWt, W @ a)
            F[stuck_rigid] = lam
            a = a + W.T @ lam
        self.accel, self.force, self.normal, self.tension, self.slip = a, F, N, tension, slip
        self.stuck_rigid = stuck_rigid
        # embedding of the phase coordinates
        if stuck_rigid:
            W = s.w[stuck_rigid]
            k = len(stuck_rigid)
            T = sla.null_space(W)
            p = T.shape[1]
            Wp = W.T @ np.linalg.inv(W @ W.T)
            U0 = u0[stuck_rigid]
            nx, nu = 2 * p, nc + k + 2
            Ebar = np.zeros((nX, nx + nu))
            Pi = np.zeros((nx + nu, nX))
            cs = slice(nx + nc, nx + nc + k)
            one, tt = nx + nc + k, nx + nc + k + 1
            Ebar[L.q, :p], Ebar[L.q, cs], Ebar[L.q, tt] = T, Wp, -Wp @ U0
            Ebar[L.v, p:nx], Ebar[L.v, one] = T, -Wp @ U0
            Pi[:p, L.q], Pi[p:nx, L.v] = T.T, T.T
            Pi[cs, L.q], Pi[cs, L.t] = W, U0
        else:
            nx, nu = 2 * m, nc + 2
            Ebar, Pi = np.eye(nX), np.eye(nX)
            one, tt = L.one, L.t
        Ebar[L.s, nx:nx + nc] = np.eye(nc)
        Ebar[L.one, one], Ebar[L.t, tt] = 1.0, 1.0
        if stuck_rigid:
            Pi[nx:nx + nc, L.s] = np.eye(nc)
            Pi[one, L.one], Pi[tt, L.t] = 1.0, 1.0
        self.Ebar, self.Pi, self.nx = Ebar, Pi, nx
        Rdot = np.zeros((nX, nX))
        Rdot[L.q, L.v] = np.eye(m)
        Rdot[L.v] = a
        Rdot[L.t, L.one] = 1.0
        self.Rdot = Rdot
        # events
        ev, rws = [], []
        for i, md in enumerate(modes):
            if md == STICK:
                ev += [("break", i, SLIP_NEG), ("break", i, SLIP_POS)]
                rws += [law.mu_s * N[i] - F[i], law.mu_s * N[i] + F[i]]
            else:
                ev.append(("stop", i, None))
                rws.append(md * slip[i])
        if tension is not None:
            ev.append(("slack", -1, None))
            rws.append(tension)
        for i in range(nc):
            if np.any(N[i, :L.s.start]):
                ev.append(("liftoff", i, None))
                rws.append(N[i])
        self.events = ev
        self.event_rows = np.array(rws).reshape(len(ev), nX)

    @functools.cached_property
    def lti(self) -> LTIPhase:
        """The closed form of the phase coordinates (built on first use: the rows alone serve derivatives)."""
        nx, Z = self.nx, self.Pi @ self.Rdot @ self.Ebar
        return LTIPhase(Z[:nx, :nx], Z[:nx, nx:], Z[nx:, nx:], name=f"phase {self.modes}")

    @functools.cached_property
    def event_closed(self):
        return self.lti.rows(self.event_rows @ self.Ebar)

    def output_rows(self) -> np.ndarray:
        """(n_out, nX): q'' (m), F (n_c), N (n_c), T (1, zero row without a wire)."""
        T = np.zeros((1, self.layout.n)) if self.tension is None else self.tension[None, :]
        return np.vstack([self.accel, self.force, self.normal, T])

    def sample_maps(self):
        """(MX, MU): ``[X | outputs] = [Re y, Im y] @ MX + u @ MU`` for modal samples
        ``y = exp(lam tau) * eta * weight`` and inputs ``u(tau)`` (outputs as :meth:`output_rows`)."""
        if "_maps" not in self.__dict__:
            lti, nx = self.lti, self.nx
            Q = np.hstack([np.eye(self.layout.n), self.output_rows().T])
            W = self.Ebar[:, :nx] @ lti.V
            # rows interleaved (Re y_1, Im y_1, Re y_2, ...) to match a complex array viewed as float
            MX = np.empty((2 * W.shape[1], Q.shape[1]))
            MX[0::2], MX[1::2] = W.real.T @ Q, -W.imag.T @ Q
            MU = (self.Ebar[:, :nx] @ lti.G + self.Ebar[:, nx:]).T @ Q
            self._maps = (MX, MU)
        return self._maps

    def derivative(self, X: np.ndarray) -> np.ndarray:
        """X' (nX,) in this phase."""
        return self.Rdot @ X


class Engine:
    """Phases of one system and law (cached by mode pattern) and the transition rules."""

    def __init__(self, system: ContactSystem, law: Friction):
        if not 0 <= law.mu_k <= law.mu_s:
            raise InputError("friction", "needs 0 <= mu_k <= mu_s", (law.mu_s, law.mu_k), "use a kinetic coefficient below the static one")
        self.system, self.law = system, law
        self.layout = Layout(system.m, system.n_contacts)
        self._phases: dict[tuple, Phase] = {}

    def phase(self, modes) -> Phase:
        key = tuple(int(md) for md in modes)
        if key not in self._phases:
            self._phases[key] = Phase(self.system, self.law, key)
        return self._phases[key]

    def initial_state(self, q0=None, v0=None, t0: float = 0.0) -> np.ndarray:
        s, L = self.system, self.layout
        X = np.zeros(L.n)
        if q0 is not None:
            X[L.q] = q0
        if v0 is not None:
            X[L.v] = v0
        if s.compliant:
            X[L.s] = s.s0 if s.s0 is not None else 0.0
        X[L.one], X[L.t] = 1.0, t0
        return X

    def project(self, X, modes):
        """Velocity of X projected (kinetic metric) on the rigid stuck contacts' constraints u_i = 0."""
        s, L = self.system, self.layout
        if s.compliant:
            return X
        stuck = [i for i, md in enumerate(modes) if md == STICK]
        if not stuck:
            return X
        W = s.w[stuck]
        u0 = np.zeros(s.n_contacts) if s.u0 is None else s.u0
        X = X.copy()
        X[L.v] -= W.T @ np.linalg.solve(W @ W.T, W @ X[L.v] + u0[stuck])
        return X

    def settle(self, X, modes):
        """Release stuck contacts whose force exceeds mu_s N (largest excess first)."""
        modes = list(modes)
        for _ in range(len(modes)):
            ph = self.phase(modes)
            F, N = ph.force @ X, ph.normal @ X
            excess = [(abs(F[i]) - self.law.mu_s * N[i], i) for i, md in enumerate(modes) if md == STICK]
            worst = max(excess, default=(0.0, None))
            if worst[0] <= SETTLE_TOL * self.law.mu_s * max(np.abs(N).max(), 1.0):
                break
            i = worst[1]
            modes[i] = SLIP_POS if F[i] < 0 else SLIP_NEG
            X = self.project(X, modes)
        return tuple(modes), X

    def transition(self, X, modes, event):
        """Apply ``event`` (kind, contact, new mode) at X: (new modes, X after, kind of record)."""
        kind, i, new_mode = event
        s, L = self.system, self.layout
        t = X[L.t]
        if kind in ("slack", "liftoff"):
            what = "the wire went slack" if kind == "slack" else f"contact {i} lost contact (normal force 0)"
            raise EvaluationFailure(f"exact switch path: {what} at t = {t:.9g} s; the closed form treats a taut wire "
                                    "and closed contacts only, simulate with solver='integrator'")
        modes = list(modes)
        if kind == "break":
            modes[i] = new_mode
            new, X = self.settle(X, modes)
            return new, X, "slip"
        trial = list(modes)
        trial[i] = STICK
        X = X.copy()
        if s.compliant:   # the spring takes over the slip force: anchor so that F is continuous
            ph = self.phase(modes)
            F, u = ph.force[i] @ X, ph.slip[i] @ X
            u0 = 0.0 if s.u0 is None else s.u0[i]
            X[L.s.start + i] = s.w[i] @ X[L.q] + u0 * t + (F + s.c_t[i] * u) / s.k_t[i]
        X = self.project(X, trial)
        new, X = self.settle(X, trial)
        return new, X, ("stick" if new[i] == STICK else "reversal")

    def projector(self, modes) -> np.ndarray:
        """(nX, nX) the linear map of :meth:`project` (identity for compliant contacts)."""
        s, L = self.system, self.layout
        P = np.eye(L.n)
        stuck = [i for i, md in enumerate(modes) if md == STICK]
        if s.compliant or not stuck:
            return P
        W = s.w[stuck]
        u0 = np.zeros(s.n_contacts) if s.u0 is None else s.u0
        S = W.T @ np.linalg.inv(W @ W.T)
        P[L.v, L.v] -= S @ W
        P[L.v, L.one] -= S @ u0[stuck]
        return P

    def reset_map(self, modes, trigger, new_modes) -> np.ndarray:
        """(nX, nX) R with X_plus = R X_minus for a transition with the given outcome (all transitions are
        linear in X once the discrete outcome is fixed): a break releases (projection on the contacts
        still stuck), a re-stick re-anchors the spring (compliant) or projects on the new constraint."""
        kind, i, _ = trigger
        if kind == "break":
            return self.projector(new_modes)
        s, L = self.system, self.layout
        R = np.eye(L.n)
        if s.compliant:
            ph = self.phase(modes)
            u0 = 0.0 if s.u0 is None else s.u0[i]
            row = (ph.force[i] + s.c_t[i] * ph.slip[i]) / s.k_t[i]
            row[L.q] += s.w[i]
            row[L.t] += u0
            R[L.s.start + i] = row
        trial = list(modes)
        trial[i] = STICK
        return self.projector(trial) @ R

    def zero_tolerance(self, ph: Phase, X) -> np.ndarray:
        """|h| below which an event function counts as zero at a phase start (round-off of its terms)."""
        return 1e-11 * (np.abs(ph.event_rows) @ np.abs(X)) + 1e-300
