"""Exact event-driven switch-law simulation of the reduced rig (closed form per phase, no integrator).

The reduced rig (:class:`model.rig.sim.reduce.ReducedRig`, ``M = I``) with the switch law and no
velocity decay is piecewise linear: between events every force is linear in the state (wire taut:
``k_w (e0 + v t - g q) + c_w (v - g q')``; stuck pad on its spring; slipping pad
``-mode mu_d (N0 + k_n g q + c_n g q')``), so :mod:`model.solve.switch_exact` solves each phase in
closed form and locates break-away (``|F| = mu_s N``), re-stick (``u = 0``) and reversal with a
certified bracket to ~1e-14 s. Same physics and transition rules as the integrator path
(:mod:`model.rig.sim.switch`), which stays for laws with velocity decay and as the cross-check.

A slack wire or a pad losing contact makes the structure nonlinear; the run then stops with an
:class:`~core.errors.EvaluationFailure` naming the time (neither happens in the 4 mm/s runs).
"""
from __future__ import annotations

import time

import numpy as np

from core.errors import InputError
from model.friction import SwitchLaw
from model.solve.event_driven import STICK
from model.solve.switch_exact import ContactSystem, Engine, Friction, simulate_exact


def contact_system(rig) -> ContactSystem:
    """The :class:`ContactSystem` of a reduced rig (its fields are used as they are; ``M`` must be I)."""
    # reduce_rig's M-orthonormalisation leaves |M - I| ~ 1e-8; the integrator path takes M = I as well
    if not np.allclose(rig.M, np.eye(rig.m), rtol=0, atol=1e-6):
        raise InputError("reduced rig", "must have M = I (mass-normalised coordinates)", "M != I", "reduce with reduce_rig")
    springs = {}
    if rig.compliant_stick:
        springs = {"k_t": np.asarray(rig.k_t, float), "c_t": np.asarray(rig.c_t, float), "s0": np.asarray(rig.anchor0, float)}
    return ContactSystem(K=rig.K, C=rig.C, f0=rig.f0, w=rig.w, g=rig.g, N0=np.asarray(rig.normal_force, float),
                         k_n=np.asarray(rig.k_n, float), c_n=np.asarray(rig.c_n, float), wire_g=rig.wire_g,
                         wire_k=rig.wire_k, wire_c=rig.wire_c, wire_e0=rig.elongation0, wire_speed=rig.speed, **springs)


def friction_of(law) -> Friction:
    """The two coefficients of a switch law without velocity decay (the exact path's requirement)."""
    if not isinstance(law, SwitchLaw):
        raise InputError("friction law", "the exact path needs the switch law", type(law).__name__,
                         "use SwitchLaw, or solver='cvodes' for a smooth law")
    if law.delta != 0:
        raise InputError("switch law delta", "must be 0 for the exact path (a decaying slip friction is not linear)",
                         law.delta, "use solver='integrator' for a velocity-dependent switch law")
    return Friction(mu_s=float(law.mu_s), mu_k=float(law.mu_k))


def engine_for(rig, law) -> Engine:
    return Engine(contact_system(rig), friction_of(law))


def simulate_exact_rig(rig, law, grid, *, max_step: float = 1e-4, max_events: int = 100_000, engine=None):
    """Simulate the reduced rig with the switch ``law`` (delta = 0) over ``grid`` (s) from its static
    state: a :class:`model.rig.sim.simulate.SolverOutput` (exact stick flags, events to ~1e-14 s)."""
    from model.rig.sim.result import SolverOutput

    eng = engine_for(rig, law) if engine is None else engine
    start = time.perf_counter()
    run = simulate_exact(eng.system, eng.law, grid, max_step=max_step, max_events=max_events, engine=eng)
    m, nc = rig.m, rig.n_contacts
    L = eng.layout
    q, qd = run.X[:, L.q], run.X[:, L.v]
    o = run.outputs
    qdd, F, N, T = o[:, :m], o[:, m:m + nc], o[:, m + nc:m + 2 * nc], o[:, m + 2 * nc]
    wall = time.perf_counter() - start
    events = [(e.t, e.contact, e.kind) for e in run.events]
    return SolverOutput(q, qd, qdd, F, N, np.maximum(T, 0.0), "exact", wall, run.n_evaluations,
                        stick=run.modes == STICK, events=events)
