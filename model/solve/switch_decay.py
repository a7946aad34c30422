"""Slip phases of a decaying switch law (``mu_k / (1 + delta |u|)``) inside the exact event-driven path.

With ``delta > 0`` a slip phase is not linear, so :func:`model.solve.switch_exact.simulate_exact`
integrates it (DOP853, rtol 1e-12) while the stick phases stay closed form and the transitions are
the same. Events are the phase's functionals (break-away of stuck contacts, end of slip, slack
wire, lift-off) as terminal roots of the dense output; every extremum of a slipping contact's slip
velocity ends a segment, so a slip velocity that dips through zero within one step cannot be
stepped over (the rule of :mod:`model.solve.event_driven`); this path has no curvature certificate.
Limitation: a rigid stuck contact's force uses the slipping contacts' friction at ``mu_k`` in the
admissibility check at a transition (exact for one contact, the Leine benchmark).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from core.errors import EvaluationFailure
from model.solve.event_driven import STICK

RTOL, ATOL = 1e-12, 1e-14


class _Decaying:
    """Right-hand side, forces and event functions of one phase with decaying slip friction."""

    def __init__(self, eng, ph, modes):
        s, L = eng.system, eng.layout
        self.eng, self.ph, self.L, self.modes = eng, ph, L, modes
        self.delta = eng.law.delta
        self.slipping = [i for i, md in enumerate(modes) if md != STICK]
        self.rigid = ph.stuck_rigid
        if self.rigid:
            W = s.w[self.rigid]
            self.Wr, self.WWt = W, W @ W.T

    def forces(self, X):
        """(accel (…, m), F (…, n_c)) at states X (…, nX)."""
        ph, s = self.ph, self.eng.system
        F = X @ ph.force.T
        a = X @ ph.accel_free.T
        for i in self.slipping:
            u = X @ ph.slip[i]
            decayed = F[..., i] / (1.0 + self.delta * np.abs(u))
            a = a + np.multiply.outer(decayed - F[..., i], s.w[i])
            F[..., i] = decayed
        if self.rigid:
            lam = -np.linalg.solve(self.WWt, (a @ self.Wr.T).T).T
            a = a + lam @ self.Wr
            F[..., self.rigid] = lam
        return a, F

    def rhs(self, t, y):
        L = self.L
        out = np.zeros_like(y)
        out[L.q] = y[L.v]
        out[L.v] = self.forces(y)[0]
        out[L.t] = 1.0
        return out

    def event_value(self, k, X):
        """Phase event k at X with the decayed forces (break-away of a stuck contact sees the true F)."""
        kind, i, new_mode = self.ph.events[k]
        if kind == "break":
            _, F = self.forces(X)
            N = self.ph.normal[i] @ X
            return self.eng.law.mu_s * N + (F[i] if new_mode > 0 else -F[i])
        return float(self.ph.event_rows[k] @ X)


def integrated_phase(eng, ph, X, modes, grid, k_next, res, mds):
    """As :func:`model.solve.switch_exact._closed_form_phase` for a phase with decaying slip friction
    (event index or None, X at the event or the end, next grid index, right-hand side evaluations)."""
    L = eng.layout
    t_end = float(grid[-1])
    eq = _Decaying(eng, ph, modes)
    calls = 0
    dirs = {i: 0 for i in eq.slipping}   # next extremum's crossing direction (alternates; unknown at the start)
    while True:
        t0 = float(X[L.t])
        funcs = []
        for k in range(len(ph.events)):
            f = (lambda t, y, k=k: eq.event_value(k, y))
            f.terminal, f.direction = True, -1
            funcs.append(f)
        for i in eq.slipping:          # extrema of the slip velocity end a segment (monotone u inside)
            g = (lambda t, y, i=i: float(eq.eng.system.w[i] @ eq.forces(y)[0]))
            g.terminal, g.direction = True, dirs[i]
            funcs.append(g)
        sol = solve_ivp(eq.rhs, (t0, t_end), X, method="DOP853", rtol=RTOL, atol=ATOL, events=funcs, dense_output=True,
                        first_step=min(1e-6, max(t_end - t0, 1e-12)))
        calls += sol.nfev
        if sol.status == -1:
            raise EvaluationFailure(f"decaying slip phase failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        t1 = float(sol.t[-1])
        hit = None
        if sol.status == 1:
            hit = next(j for j, te in enumerate(sol.t_events) if te.size and abs(te[-1] - t1) <= 1e-12 * max(1.0, t1))
            if hit >= len(ph.events):      # an extremum: the next one of this contact crosses the other way
                i = eq.slipping[hit - len(ph.events)]
                before = float(eq.eng.system.w[i] @ eq.forces(sol.sol(t0 + (1 - 1e-6) * (t1 - t0)))[0])
                dirs[i] = 1 if before > 0 else -1
        # a slip velocity that changed sign inside the segment (it ended at an extremum): locate the crossing
        for k, (kind, i, _) in enumerate(ph.events):
            if kind == "stop" and modes[i] * float(ph.slip[i] @ sol.sol(t1)) < 0:
                t1 = brentq(lambda t: float(ph.slip[i] @ sol.sol(t)), t0, t1, xtol=1e-15, rtol=1e-15)
                hit = k
        sel = (grid >= t0) & ((grid < t1) if hit is not None else (grid <= t1))
        idx = np.flatnonzero(sel)
        idx = idx[idx >= k_next]
        if idx.size:
            Xs = sol.sol(grid[idx]).T
            a, F = eq.forces(Xs)
            O = ph.output_rows()
            lin = Xs @ O.T
            m, nc = eng.system.m, eng.system.n_contacts
            lin[:, :m], lin[:, m:m + nc] = a, F
            res[idx] = np.hstack([Xs, lin])
            mds[idx] = modes
            k_next = int(idx[-1]) + 1
        X = sol.sol(t1).copy()
        X[L.t] = t1
        if hit is not None and hit < len(ph.events):
            return hit, X, k_next, calls
        if sol.status == 0 or t1 >= t_end:
            return None, X, k_next, calls
