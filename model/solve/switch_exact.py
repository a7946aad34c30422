"""Exact event-driven simulation of the switch law (Coulomb, mu_s / mu_k) on a linear structure.

Between events every phase is linear time-invariant with constant and ramp inputs, so it is solved in
closed form (:class:`model.solve.lti_phase.LTIPhase`: the phase's eigen-decomposition, computed once
per pad-mode pattern and reused); events are located on the closed form with a bracket that cannot
step over a shallow crossing. No integrator, no tolerance other than the root location (~1e-14 s).

System (:class:`ContactSystem`, mass-normalised coordinates ``q``, ``M = I``)::

    q'' = f0 + f1 t - K q - C q' + T g_w + sum_i w_i F_i
    T   = k_w (e0 + v_w t - g_w q) + c_w (v_w - g_w q')      (a wire: must stay > 0, see below)
    u_i = w_i q' + u0_i                                      (slip velocity of contact i)
    N_i = N0_i + k_n,i g_i q + c_n,i g_i q'                  (normal force: must stay > 0)

Contact i is STICK or SLIP_POS / SLIP_NEG (sign of u_i). Slipping: ``F_i = -mode mu_k N_i``, linear
in the state. Stuck, two kinds:

* compliant (``k_t`` given): the contact hangs on its stick spring,
  ``F_i = -k_t (w_i q + u0_i t - s_i) - c_t u_i`` with the anchor ``s_i`` constant while it sticks
  and set at re-stick so that F is continuous (elasto-plastic, as :mod:`model.rig.sim_switch`);
* rigid (``k_t`` None): ``u_i = 0`` is a constraint; each phase is written in the stuck contacts'
  null-space coordinates (so the closed form never sees the constraint), its force ``F_i`` is the
  multiplier, and at re-stick the velocity is projected (kinetic metric) on the constraints.

Events (all linear functionals of the state, "safe" while > 0): break-away ``mu_s N_i -+ F_i``;
end of slip ``mode u_i`` (re-stick if the force then needed is within ``mu_s N_i``, else reversal);
a slack wire ``T`` and a lifting contact ``N_i``: these two make the structure nonlinear and are
reported as :class:`model.errors.EvaluationFailure` (use the integrator there).

State ``X = [q (m), q' (m), s (n_c), 1, t]``; every record of a run (events, samples) is in X.
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from model.errors import EvaluationFailure, InputError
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


@dataclass
class Event:
    """One transition: time s, contact index (-1: none), kind ("slip"|"stick"|"reversal"), the state
    just before (X_minus) and after (X_plus) the transition, the pad modes before and after, and the
    phase event that fired (``Phase.events`` entry: kind, contact, new mode) as ``trigger``."""
    t: float
    contact: int
    kind: str
    X_minus: np.ndarray
    X_plus: np.ndarray
    modes_minus: tuple
    modes_plus: tuple
    trigger: tuple = ()


@dataclass
class ExactRun:
    """What :func:`simulate_exact` returns on the grid (n,): X (n, n_state) state samples; outputs
    (n, n_out) from :meth:`Phase.output_rows` (q, q', q'', F, N, T); modes (n, n_c); events; the
    state and modes at the end; n_evaluations closed-form evaluations; unresolved tangencies."""
    t: np.ndarray
    X: np.ndarray
    outputs: np.ndarray
    modes: np.ndarray
    events: list
    X_end: np.ndarray
    modes_end: tuple
    t_end: float
    wall_time_s: float
    n_evaluations: int
    n_phases: int
    unresolved: int = 0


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


def _closed_form_phase(eng, ph, X, modes, grid, k_next, res, mds, delta, n_sub):
    """Scan one closed-form phase from X to its first event (or the end of the grid), writing the grid
    samples it covers into ``res``/``mds``: (event index or None, X at the event (before the
    transition) or at the end, next grid index, evaluations, unresolved tangencies)."""
    L = eng.layout
    t0, t_end = float(X[L.t]), float(grid[-1])
    lti = ph.lti
    z0 = ph.Pi @ X
    amp = lti.amplitudes(ph.event_closed, z0)
    weighted_eta = lti.eta(z0) * lti.weight
    MX, MU = ph.sample_maps()
    tol = eng.zero_tolerance(ph, X)
    before = lti.unresolved
    hit, n_chunk, first, n_eval = None, 32, True, 0
    span = t_end - t0
    tau_b0 = float(grid[k_next] - t0) if k_next < grid.size else span
    tau_a = None if tau_b0 <= 1e-15 else 0.0
    J = 0                                      # uniform points p_J = tau_b0 + J delta; outputs where J % n_sub == 0
    while True:
        tau_b = tau_b0 + J * delta
        n_left = int(np.floor((span - tau_b) / delta + 1e-6)) + 1
        n = max(1, min(n_chunk, n_left))            # detection points per chunk (grows to 4096)
        taus, E, absE = lti.sample(tau_a, tau_b, delta, n)
        n_eval += taus.size
        r = lti.first_root(amp, taus, tol, at_start=first, E=E, absE=absE)
        first = False
        tau_hit = r[0] if r is not None else np.inf
        j0 = 0 if tau_a is None else 1
        first_out = j0 + (-J) % n_sub
        n_take = len(range(first_out, taus.size, n_sub))
        if r is not None:
            n_take = min(n_take, int(np.searchsorted(taus[first_out::n_sub], tau_hit, side="left")))
        n_take = min(n_take, grid.size - k_next)
        if n_take:
            sl = slice(first_out, first_out + n_sub * (n_take - 1) + 1, n_sub)
            Y = E[sl] * weighted_eta
            U = lti.u_at(z0[lti.n:], taus[sl])
            dst = res[k_next:k_next + n_take]
            np.matmul(Y.view(float), MX, out=dst)
            dst += U @ MU
            mds[k_next:k_next + n_take] = modes
            k_next += n_take
        if r is not None:
            hit = r
            break
        if n >= n_left or k_next >= grid.size:
            break
        J += n
        tau_a = float(taus[-1])
        n_chunk = min(2 * n_chunk, 4096)
    tau = span if hit is None else hit[0]
    X_out = ph.Ebar @ lti.states(z0, np.array([tau]))[0]
    X_out[L.t] = t0 + tau
    return (None if hit is None else hit[1]), X_out, k_next, n_eval, lti.unresolved - before


def simulate_exact(system: ContactSystem, law: Friction, grid: np.ndarray, X0: np.ndarray | None = None,
                   modes0=None, *, max_step: float = 1e-4, max_events: int = 100_000,
                   stop=None, engine: Engine | None = None) -> ExactRun:
    """Run ``system`` with ``law`` over ``grid`` (n,) s (uniform, increasing) from ``X0`` (default: rest
    at grid[0], anchors ``s0``), all contacts stuck unless their force exceeds mu_s N.

    ``max_step`` s: the event scan samples at least this finely (the certificate makes any step safe;
    finer steps are cheaper near events). ``stop(event) -> bool``: end the run after an event (the
    outputs then cover the grid up to it). Raises EvaluationFailure (slack wire, lifting contact,
    chattering, a defective phase matrix)."""
    eng = Engine(system, law) if engine is None else engine
    L = eng.layout
    grid = np.asarray(grid, float)
    t_end = float(grid[-1])
    X = eng.initial_state(t0=float(grid[0])) if X0 is None else np.asarray(X0, float).copy()
    modes = tuple([STICK] * system.n_contacts) if modes0 is None else tuple(modes0)
    modes, X = eng.settle(X, modes)
    dt_grid = float(grid[1] - grid[0]) if grid.size > 1 else max_step
    n_sub = max(1, int(np.ceil(dt_grid / max_step - 1e-9)))
    delta = dt_grid / n_sub
    k_next = int(np.searchsorted(grid, X[L.t] - 1e-15))
    k_first = k_next
    n_out = eng.phase(modes).output_rows().shape[0]
    res = np.empty((grid.size, L.n + n_out))
    mds = np.empty((grid.size, system.n_contacts), int)
    events = []
    n_eval, n_phases, unresolved, same_time = 0, 0, 0, 0
    start = time.perf_counter()
    while True:
        t0 = float(X[L.t])
        ph = eng.phase(modes)
        n_phases += 1
        if len(events) > max_events:
            raise EvaluationFailure(f"more than {max_events} stick/slip transitions before t = {t0:.6g} s (chattering contacts)")
        if eng.law.delta > 0 and any(md != STICK for md in modes):
            from model.solve.switch_decay import integrated_phase

            hit, X_end, k_next, n = integrated_phase(eng, ph, X, modes, grid, k_next, res, mds)
        else:
            hit, X_end, k_next, n, unres = _closed_form_phase(eng, ph, X, modes, grid, k_next, res, mds, delta, n_sub)
            unresolved += unres
        n_eval += n
        if hit is None:
            X = X_end
            break
        k, X_minus = hit, X_end
        new_modes, X_plus, kind = eng.transition(X_minus, modes, ph.events[k])
        ev = Event(float(X_minus[L.t]), ph.events[k][1], kind, X_minus, X_plus, modes, new_modes, ph.events[k])
        same_time = same_time + 1 if events and ev.t - events[-1].t <= 1e-12 else 0
        if same_time > 4 * system.n_contacts + 4:
            raise EvaluationFailure(f"contacts chatter at t = {ev.t:.12g} s ({same_time} transitions at one instant: "
                                    f"{[(e.contact, e.kind) for e in events[-4:]]})")
        events.append(ev)
        X, modes = X_plus, new_modes
        if stop is not None and stop(ev):
            break
    wall = time.perf_counter() - start
    sl = slice(k_first, k_next)
    return ExactRun(grid[sl], res[sl, :L.n], res[sl, L.n:], mds[sl], events, X, modes, float(X[L.t]), wall, n_eval,
                    n_phases, unresolved)


def from_reference(system, law) -> tuple[ContactSystem, Friction, np.ndarray]:
    """The exact path's form of a :class:`model.reference.system.LinearFrictionSystem` (one contact,
    rigid stick) with a constant force and a constant surface speed (checked at a few times; a decaying
    slip law, ``delta > 0``, has its slip phases integrated, the rest stays closed form): the
    system, the law and the start state X0. Coordinates are mass-normalised, ``q = L^T x`` with
    ``M = L L^T``; the contact force of this module is minus the reference's ``F`` (sign of ``v_rel``)."""
    probe = (0.0, 0.37, 1.3, 10.0)
    f = np.asarray(system.force(0.0), float)
    v = float(system.surface_velocity(0.0))
    if any(not np.allclose(system.force(t), f, rtol=0, atol=0) or system.surface_velocity(t) != v for t in probe):
        raise InputError(f"system '{system.name}'", "needs a constant force and surface speed for the exact path",
                         "time-varying", "use model.solve.simulate_switch")
    Lc = np.linalg.cholesky(np.asarray(system.M, float))
    Li = np.linalg.inv(Lc)
    n = Lc.shape[0]
    cs = ContactSystem(K=Li @ system.K @ Li.T, C=Li @ system.C @ Li.T, f0=Li @ f, w=(Li @ system.w)[None, :],
                       g=np.zeros((1, n)), N0=np.array([float(system.normal_force)]), k_n=np.zeros(1), c_n=np.zeros(1),
                       u0=np.array([v]))
    eng = Engine(cs, Friction(float(law.mu_s), float(law.mu_k), float(getattr(law, "delta", 0.0))))
    X0 = eng.initial_state(Lc.T @ system.x0, Lc.T @ system.v0)
    return cs, eng.law, X0
