"""Event-driven switch-law simulation of the reduced rig: each pad sticks (a constraint) or slips.

The logic of :mod:`model.solve.event_driven` (one contact) generalised to several contacts; its
pieces are reused (phase constants, the shallow re-stick rule and its root refinement). Per pad i
the mode is STICK or SLIP_POS/SLIP_NEG (sign of the sliding-direction slip velocity ``u_w``):

* friction acts along the sliding direction ``w`` only (as the smooth laws' default in
  :mod:`model.rig.sim.smooth`; the radial pad direction is left to the structure);
* stuck pads form a constraint ``A_S q' = 0`` (rows ``w_i``); with ``M = I`` the constraint forces
  are ``lambda = -(A_S A_S^T)^-1 A_S a_free`` (friction forces on the system, one per pad);
  or, when the rig's pads have a tangential stick stiffness (``ReducedRig.compliant_stick``), a stuck
  pad hangs on its spring: ``F_i = -k_t (u_i - s_i) - c_t u_i'`` with ``u_i = w_i @ q`` and the anchor
  ``s_i`` fixed while it sticks (elasto-plastic friction, the bristle model of exudyn's
  ``ObjectConnectorCoordinateSpringDamperExt``); at a re-stick ``s_i`` is set so the force is
  continuous (it starts at the slip force), so no velocity jump and no projection;
* slipping pads carry ``-mode * mu(|u_w|) N`` (``mu`` the law's slip branch);
* events: a stuck pad breaks away when ``|lambda_i| = mu_s N_i`` (the slip then has the direction
  of ``-lambda_i``); a slipping pad re-sticks when ``u_w`` crosses zero and the constraint force
  needed is inside ``mu_s N``, otherwise it reverses. Every extremum of ``u_w`` ends a segment, so a
  shallow re-stick cannot be stepped over (:func:`model.solve.crossing.locate_crossing`).
  At a re-stick the velocity is projected (kinetic metric) on all stuck constraints (it moves only
  by the integrator's error).

The integrator is stiff-capable (LSODA with the exact phase Jacobian; Radau and BDF give the same
stick-slip frequency to 1e-7, measured on the stiff-knuckle rig): the pads' normal dampers make the
reduced model stiff.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from core.errors import EvaluationFailure
from model.rig.sim.result import SolverOutput
from model.rig.sim.smooth import SmoothEquations
from model.solve.crossing import locate_crossing
from model.solve.event_driven import SLIP_NEG, SLIP_POS, STICK


class _RigSwitch:
    def __init__(self, rig, law):
        self.rig, self.law, self.m = rig, law, rig.m
        self.smooth = SmoothEquations(rig, law)   # wire, normal forces, linear parts
        self.A = self.smooth.A                      # (n_c, 1, m): sliding direction rows
        self.calls = 0
        self._phases = {}
        self.compliant = rig.compliant_stick
        self.anchor = np.array(rig.anchor0, float) if self.compliant else np.zeros(rig.n_contacts)

    def _locked(self, key):
        """Stuck pads held by a constraint (none when the pads stick through springs)."""
        return [] if self.compliant else [i for i, md in enumerate(key) if md == STICK]

    def _base(self, t, q, qd):
        r = self.rig
        raw = r.wire_k * (r.elongation0 + r.speed * t - r.wire_g @ q) + r.wire_c * (r.speed - r.wire_g @ qd)
        return r.f0 - r.K @ q - r.C @ qd + max(raw, 0.0) * r.wire_g

    def normal(self, q, qd):
        r = self.rig
        return np.maximum(r.normal_force + r.g @ q * r.k_n + r.g @ qd * r.c_n, 0.0)

    def slip_force(self, i, qd, N, mode):
        """(1,) friction force on the system at slipping pad i (opposes the slip of sign ``mode``)."""
        s = abs(float(self.A[i, 0] @ qd))
        return np.array([-mode * abs(float(self.law.mu(max(s, 1e-300)))) * N[i]])

    def _phase(self, modes):
        """Cached per mode vector: stuck indices, slipping indices, Q = (A A^T)^-1 A (k, m)."""
        key = tuple(int(md) for md in modes)
        if key not in self._phases:
            stuck = self._locked(key)
            slipping = [(i, md) for i, md in enumerate(key) if md != STICK]
            Q = None
            if stuck:
                As = np.vstack([self.A[i] for i in stuck])
                Q = np.linalg.solve(As @ As.T, As)
                As_T = As.T
            self._phases[key] = (stuck, slipping, Q, As_T if stuck else None)
        return self._phases[key]

    def solve(self, t, q, qd, modes):
        """Acceleration (m,) and the per-pad friction forces (n_c, 1) for the mode vector."""
        stuck, slipping, Q, As_T = self._phase(modes)
        N = self.normal(q, qd)
        a = self._base(t, q, qd)
        forces = np.zeros((len(modes), 1))
        for i, md in slipping:
            forces[i] = self.slip_force(i, qd, N, md)
            a = a + self.A[i, 0] * forces[i, 0]
        if self.compliant:
            r = self.rig
            for i, md in enumerate(modes):
                if md == STICK:
                    w = self.A[i, 0]
                    forces[i, 0] = -r.k_t[i] * (w @ q - self.anchor[i]) - r.c_t[i] * (w @ qd)
                    a = a + w * forces[i, 0]
        if stuck:
            lam = -(Q @ a)
            a = a + As_T @ lam
            forces[stuck, 0] = lam
        return a, forces, N

    def rhs(self, modes):
        m = self.m

        def f(t, y):
            self.calls += 1
            return np.concatenate((y[m:], self.solve(t, y[:m], y[m:], modes)[0]))

        return f

    def jac(self, modes):
        """Exact Jacobian of the phase's right-hand side (the stick projection is constant in a phase)."""
        m, r = self.m, self.rig
        stuck = self._locked(modes)
        if stuck:
            As = np.vstack([self.A[i] for i in stuck])
            Pj = np.eye(m) - As.T @ np.linalg.solve(As @ As.T, As)
        else:
            Pj = np.eye(m)
        springs = [i for i, md in enumerate(modes) if md == STICK] if self.compliant else []

        def J(t, y):
            q, qd = y[:m], y[m:]
            Jq, Jv = -r.K.copy(), -r.C.copy()
            raw = r.wire_k * (r.elongation0 + r.speed * t - r.wire_g @ q) + r.wire_c * (r.speed - r.wire_g @ qd)
            if raw > 0:
                Jq -= r.wire_k * np.outer(r.wire_g, r.wire_g)
                Jv -= r.wire_c * np.outer(r.wire_g, r.wire_g)
            Nraw = r.normal_force + r.g @ q * r.k_n + r.g @ qd * r.c_n
            for i in springs:
                ww = np.outer(self.A[i, 0], self.A[i, 0])
                Jq -= r.k_t[i] * ww
                Jv -= r.c_t[i] * ww
            for i, md in enumerate(modes):
                if md == STICK:
                    continue
                w = self.A[i, 0]
                sp = max(abs(float(w @ qd)), 1e-300)
                mu, dmu = abs(float(self.law.mu(sp))), float(self.law.dmu_dv(sp))
                Jv -= max(Nraw[i], 0.0) * dmu * np.outer(w, w)
                if Nraw[i] > 0:
                    Jq -= md * mu * r.k_n[i] * np.outer(w, r.g[i])
                    Jv -= md * mu * r.c_n[i] * np.outer(w, r.g[i])
            out = np.zeros((2 * m, 2 * m))
            out[:m, m:] = np.eye(m)
            out[m:, :m] = Pj @ Jq
            out[m:, m:] = Pj @ Jv
            return out

        return J

    def events(self, modes, accel_sign):
        m, out = self.m, []
        for i, md in enumerate(modes):
            if md == STICK:
                def breakaway(t, y, i=i):
                    _, F, N = self.solve(t, y[:m], y[m:], modes)
                    return float(abs(F[i, 0]) - self.law.mu_s * N[i])
                breakaway.terminal, breakaway.direction = True, 1
                out.append((i, "breakaway", breakaway))
            else:
                def crossing(t, y, i=i):
                    return float(self.A[i, 0] @ y[m:])

                def extremum(t, y, i=i):
                    return float(self.A[i, 0] @ self.solve(t, y[:m], y[m:], modes)[0])
                crossing.terminal, crossing.direction = True, -md
                extremum.terminal, extremum.direction = True, -accel_sign[i]
                out += [(i, "crossing", crossing), (i, "extremum", extremum)]
        return out

    def project(self, qd, modes):
        stuck = self._locked(modes)
        if not stuck:
            return qd
        As = np.vstack([self.A[i] for i in stuck])
        return qd - As.T @ np.linalg.solve(As @ As.T, As @ qd)

    def settle_modes(self, t, y, modes):
        """Release stuck pads whose constraint force exceeds mu_s N (largest excess first)."""
        m = self.m
        modes = list(modes)
        for _ in range(len(modes)):
            _, F, N = self.solve(t, y[:m], y[m:], modes)
            excess = [(abs(F[i, 0]) - self.law.mu_s * N[i], i) for i, md in enumerate(modes) if md == STICK]
            worst = max(excess, default=(0.0, None))
            if worst[0] <= 1e-9 * self.law.mu_s * max(N.max(), 1.0):
                break
            i = worst[1]
            modes[i] = SLIP_POS if F[i, 0] < 0 else SLIP_NEG
            y = np.concatenate((y[:m], self.project(y[m:], modes)))
        return modes, y


@dataclass(frozen=True)
class _Hit:
    """The event that ended a segment: ``kind`` "breakaway" | "crossing" | "extremum" at pad ``contact``."""
    kind: str
    contact: int


def _accel_signs(eq, t, y, modes, previous=None):
    m = eq.m
    a = eq.solve(t, y[:m], y[m:], modes)[0]
    out = []
    for i, md in enumerate(modes):
        ai = float(eq.A[i, 0] @ a)
        out.append(np.sign(ai) if abs(ai) > 1e-12 else float(md))
    return out


def simulate_switch_rig(rig, law, grid, rtol: float = 1e-6, atol: float = 1e-9, max_events: int = 100_000,
                        method: str = "LSODA"):
    """Integrate the reduced rig with the switch ``law`` over ``grid`` (s): a
    :class:`model.rig.sim.simulate.SolverOutput` with the exact stick flags and the events."""
    eq = _RigSwitch(rig, law)
    m, nc = rig.m, rig.n_contacts
    t, t_end = 0.0, float(grid[-1])
    y = np.zeros(2 * m)
    modes, y = eq.settle_modes(t, y, [STICK] * nc)
    accel = _accel_signs(eq, t, y, modes)
    ts, ys, ms, anchors, events = [], [], [], [], []
    start = time.perf_counter()
    while t < t_end:
        if len(events) > max_events:
            raise EvaluationFailure(f"more than {max_events} stick/slip transitions before t = {t:.6g} s (chattering pads)")
        evs = eq.events(modes, accel)
        sol = solve_ivp(eq.rhs(tuple(modes)), (t, t_end), y, method=method, rtol=rtol, atol=atol, jac=eq.jac(modes),
                        events=[e[2] for e in evs], dense_output=True)
        if sol.status == -1:
            raise EvaluationFailure(f"{method} failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        t_next = float(sol.t[-1])
        hit = None
        if sol.status == 1:
            k = next(k for k, te in enumerate(sol.t_events) if te.size and abs(te[-1] - t_next) <= 1e-12 * max(1, t_next))
            hit = _Hit(evs[k][1], evs[k][0])
        # shallow re-stick: a slipping pad's u_w changed sign inside a segment that ended elsewhere
        for i, md in enumerate(modes):
            if md != STICK and md * float(rig.w[i] @ sol.sol(t_next)[m:]) < 0:
                t_c = locate_crossing(lambda s, i=i: float(rig.w[i] @ sol.sol(s)[m:]), t, t_next)
                if t_c < t_next:
                    t_next, hit = t_c, _Hit("crossing", i)
        chunk = grid[(grid >= t) & ((grid < t_next) if sol.status == 1 else (grid <= t_end))]
        if chunk.size:
            ts.append(chunk)
            ys.append(sol.sol(chunk).T)
            ms.append(np.tile(modes, (chunk.size, 1)))
            anchors.append(np.tile(eq.anchor, (chunk.size, 1)))
        if sol.status != 1:
            break
        y = sol.sol(t_next).copy()
        t = t_next
        kind, i = hit.kind, hit.contact
        if kind == "extremum":
            accel[i] = -accel[i]
            continue
        if kind == "breakaway":
            _, F, _ = eq.solve(t, y[:m], y[m:], modes)
            modes[i] = SLIP_POS if F[i, 0] < 0 else SLIP_NEG
            events.append((t, i, "slip"))
        else:
            trial = list(modes)
            trial[i] = STICK
            if eq.compliant:   # the spring takes over the slip force: anchor so that F is continuous
                _, F, _ = eq.solve(t, y[:m], y[m:], modes)
                w = rig.w[i]
                eq.anchor[i] = w @ y[:m] + (F[i, 0] + rig.c_t[i] * (w @ y[m:])) / rig.k_t[i]
            y = np.concatenate((y[:m], eq.project(y[m:], trial)))
            new, y = eq.settle_modes(t, y, trial)
            if new[i] == STICK:
                events.append((t, i, "stick"))
            else:
                events.append((t, i, "reversal"))
            modes = new
        accel = _accel_signs(eq, t, y, modes)
    wall = time.perf_counter() - start
    T = np.concatenate(ts)
    Y = np.concatenate(ys)
    MD = np.concatenate(ms)
    AN = np.concatenate(anchors)
    q, qd = Y[:, :m], Y[:, m:]
    qdd = np.empty_like(q)
    Ff = np.empty((T.size, nc))
    N = np.empty((T.size, nc))
    for k in range(T.size):
        eq.anchor = AN[k]
        a, F, Nk = eq.solve(T[k], q[k], qd[k], tuple(MD[k]))
        qdd[k], Ff[k], N[k] = a, F[:, 0], Nk
    tension = eq.smooth.tension(T, q, qd)
    return SolverOutput(q, qd, qdd, Ff, N, tension, f"event-driven/{method}", wall, eq.calls, stick=MD == STICK,
                        events=events)
