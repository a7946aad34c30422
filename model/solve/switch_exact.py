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
  and set at re-stick so that F is continuous (elasto-plastic, as :mod:`model.rig.sim.switch`);
* rigid (``k_t`` None): ``u_i = 0`` is a constraint; each phase is written in the stuck contacts'
  null-space coordinates (so the closed form never sees the constraint), its force ``F_i`` is the
  multiplier, and at re-stick the velocity is projected (kinetic metric) on the constraints.

Events (all linear functionals of the state, "safe" while > 0): break-away ``mu_s N_i -+ F_i``;
end of slip ``mode u_i`` (re-stick if the force then needed is within ``mu_s N_i``, else reversal);
a slack wire ``T`` and a lifting contact ``N_i``: these two make the structure nonlinear and are
reported as :class:`core.errors.EvaluationFailure` (use the integrator there).

State ``X = [q (m), q' (m), s (n_c), 1, t]``; every record of a run (events, samples) is in X.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from core.errors import EvaluationFailure, InputError
from model.solve.event_driven import STICK
from model.solve.switch_phases import ContactSystem, Engine, Friction, Layout, Phase

__all__ = ["ContactSystem", "Engine", "Event", "ExactRun", "Friction", "Layout", "Phase", "from_reference",
           "simulate_exact"]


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
