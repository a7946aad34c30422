"""The exact (closed-form) switch-law path of the rig against today's integrator path and the physics.

Regular regime = "stiff knuckle" of tests/model/rig/test_simulate.py (knuckle stiffness scale 2.717,
10x the anchor fit) at 8 bar (2262 N on r_p = 30 mm), the rig file's pad stick springs: both pads stick
and slip together. The integrator path (LSODA, rtol 1e-6) is the cross-check; its own error is the
tolerance of the comparison (measured: event times agree to 2.4e-7 s over 3 s; with rtol 1e-10 the
integrator moves onto the exact path to 2.5e-10 s over the first cycle, see docs/rig_simulation.md).
Short runs on a 200 Hz cut-off keep the integrator's cost at a few seconds.
"""
import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss
from threadpoolctl import threadpool_limits

from core.errors import EvaluationFailure, InputError
from model.friction import SwitchLaw
from model.rig.compile import compile_rig
from model.rig.spec.params import with_values
from model.rig.sim.exact import engine_for
from model.rig.sim.reduce import combine_pads, reduce_rig
from model.rig.sim.simulate import simulate_rig
from model.rig.compile.statics import breakaway_wire_force
from model.solve.event_driven import STICK
from model.solve.switch_exact import simulate_exact

LAW = SwitchLaw(mu_s=0.34, mu_k=0.26)
REGULAR = {"flex.knuckle.stiffness_scale": 2.717, "chamber.force": "2262 N"}


@pytest.fixture(autouse=True)
def _one_thread():
    with threadpool_limits(1):
        yield


@pytest.fixture(scope="module")
def regular(spec_calibrated):
    return compile_rig(with_values(spec_calibrated, REGULAR))


@pytest.fixture(scope="module")
def regular_runs(regular):
    with threadpool_limits(1):
        exact = simulate_rig(regular, 1.4, LAW, cutoff_hz=200.0, sample_rate=4000.0)
        integ = simulate_rig(regular, 1.4, LAW, cutoff_hz=200.0, sample_rate=4000.0, solver="integrator",
                             reduced=exact.rig)
    return exact, integ


def test_exact_path_is_the_default_for_the_switch_law_and_matches_the_integrator(regular_runs):
    exact, integ = regular_runs
    assert exact.solver == "exact" and integ.solver.startswith("event-driven/")
    assert [(i, k) for _, i, k in exact.events] == [(i, k) for _, i, k in integ.events]
    assert len(exact.events) >= 8                                   # 2 cycles of both pads slipping and re-sticking
    t_exact = np.array([t for t, _, _ in exact.events])
    t_integ = np.array([t for t, _, _ in integ.events])
    # 1e-6 s (issue acceptance): the integrator's rtol 1e-6 error, measured 9.2e-8 s
    np.testing.assert_allclose(t_exact, t_integ, rtol=0, atol=1e-6)
    slips = t_exact[[k == "slip" and i == 0 for _, i, k in exact.events]]
    slips_i = t_integ[[k == "slip" and i == 0 for _, i, k in integ.events]]
    # f_ss from the gross slip onsets: 0.5 % (issue acceptance; measured 2.265781 Hz both, 3e-8)
    assert 1 / np.diff(slips).mean() == pytest.approx(1 / np.diff(slips_i).mean(), rel=5e-3)
    # same samples: rod force within 0.05 N of ~1100 N (measured 0.0043 N: the integrator's time error on
    # the ~50 N/ms slope of a slip)
    assert np.max(np.abs(exact.wire_tension - integ.wire_tension)) < 0.05
    assert exact.signals.shape == integ.signals.shape and exact.channels == integ.channels


def test_rigid_lock_pads_match_the_integrator(spec_calibrated):
    # rigid tangential lock ("rigid" in the rig file): the stuck pads are constraints; the exact path
    # writes each phase in the stuck pads' null-space coordinates
    m = compile_rig(with_values(spec_calibrated, {"flex.knuckle.stiffness_scale": 2.717,
                                                  "contact_law.tangential_stiffness": "rigid"}))
    exact = simulate_rig(m, 0.8, LAW, cutoff_hz=200.0, sample_rate=2000.0, pads="combined")
    integ = simulate_rig(m, 0.8, LAW, cutoff_hz=200.0, sample_rate=2000.0, pads="combined", solver="integrator",
                         reduced=exact.rig)
    assert [k for _, _, k in exact.events] == [k for _, _, k in integ.events]
    np.testing.assert_allclose([t for t, _, _ in exact.events], [t for t, _, _ in integ.events], rtol=0, atol=1e-6)
    # exact stick: the slip velocity of a stuck rigid pad is zero to round-off, not to a tolerance band
    assert np.max(np.abs(exact.slip_velocity[exact.stick])) < 1e-12


def _energy(rig, X, modes, L):
    q, v, s = X[..., L.q], X[..., L.v], X[..., L.s]
    K = 0.5 * (rig.K + rig.K.T)
    e = 0.5 * np.einsum("...i,...i", v, v) + 0.5 * np.einsum("...i,ij,...j", q, K, q) - q @ rig.f0
    for i, md in enumerate(modes):
        if md == STICK:
            e = e + 0.5 * rig.k_t[i] * (q @ rig.w[i] - s[..., i]) ** 2
    return e


def test_energy_balance_per_phase(regular):
    # eq. (6.1)'s idea, exact per phase: kinetic + potential (structure, constant force f0, the stuck pads'
    # springs) changes by the work of the wire, of the slip friction and of the dampers (C, c_t). Power
    # integrated by composite 16-point Gauss-Legendre on 0.5 ms panels of the closed form; 1e-9 of the
    # largest term (measured <= 1.4e-11 over 7 phases; a wrong sign or a missing force term is >= 1e-3).
    rig = reduce_rig(regular, 200.0)
    eng = engine_for(rig, LAW)
    L = eng.layout
    run = simulate_exact(eng.system, eng.law, np.array([0.0, 0.6]), engine=eng)
    x16, w16 = leggauss(16)
    checked = 0
    for before, after in zip(run.events[:-1], run.events[1:]):
        modes = before.modes_plus
        ph = eng.phase(modes)
        t0, t1 = before.t, after.t
        n_panels = max(1, int(np.ceil((t1 - t0) / 5e-4)))
        edges = np.linspace(t0, t1, n_panels + 1)
        tq = (0.5 * (edges[:-1, None] + edges[1:, None]) + 0.5 * np.diff(edges)[:, None] * x16).ravel()
        wq = (0.5 * np.diff(edges)[:, None] * w16).ravel()
        z0 = ph.Pi @ before.X_plus
        X = ph.lti.states(z0, tq - t0) @ ph.Ebar.T
        v = X[:, L.v]
        T, F, u = X @ ph.tension, X @ ph.force.T, X @ ph.slip.T
        wire = T * (v @ rig.wire_g)
        friction = sum(F[:, i] * u[:, i] for i, md in enumerate(modes) if md != STICK)
        damping = -np.einsum("ti,ij,tj->t", v, rig.C, v) - sum(rig.c_t[i] * u[:, i] ** 2 for i, md in enumerate(modes)
                                                                if md == STICK)
        W = [float(wq @ p) if np.ndim(p) else 0.0 for p in (wire, friction, damping)]
        dE = _energy(rig, after.X_minus, modes, L) - _energy(rig, before.X_plus, modes, L)
        scale = max(abs(x) for x in W + [dE])
        assert abs(sum(W) - dE) <= 1e-9 * scale, (modes, W, dE)
        checked += 1
    assert checked >= 4


def test_break_away_happens_at_mu_s_n_and_at_the_static_wire_force(spec_calibrated):
    # 600 N static preload, stiff knuckle: both pads stick at t = 0 (inner pad 0.86 N per N of wire, 516 N <
    # mu_s N = 748 N). (a) the first slip is located where |F| = mu_s N (1e-9: the root's own tolerance);
    # (b) the rod force then equals the stick statics' break-away of the more loaded pad
    # (model.rig.compile.statics.breakaway_wire_force, linear scaling of the static pad forces); measured 1101.274 vs
    # 1101.282 N at t = 0.501 s; 1e-3: the drive start excites mode A (31 Hz), decayed by then
    m = compile_rig(with_values(spec_calibrated, {"flex.knuckle.stiffness_scale": 2.717, "wire.preload": "600 N"}))
    rig = reduce_rig(m, 200.0)
    eng = engine_for(rig, LAW)
    run = simulate_exact(eng.system, eng.law, np.array([0.0, 1.0]), engine=eng,
                         stop=lambda ev: ev.kind == "slip")
    ev = run.events[0]
    assert ev.kind == "slip" and all(md == STICK for md in ev.modes_minus)
    ph = eng.phase(ev.modes_minus)
    F, N = ph.force @ ev.X_minus, ph.normal @ ev.X_minus
    assert abs(F[ev.contact]) == pytest.approx(LAW.mu_s * N[ev.contact], rel=1e-9)
    tension = ph.tension @ ev.X_minus
    assert tension == pytest.approx(breakaway_wire_force(m, LAW.mu_s).first_pad, rel=1e-3)


def test_reset_maps_reproduce_the_transitions(regular):
    # the shooting Jacobian uses one linear map per transition; it must be the transition itself
    eng = engine_for(combine_pads(reduce_rig(regular, 200.0)), LAW)
    run = simulate_exact(eng.system, eng.law, np.array([0.0, 1.0]), engine=eng)
    kinds = {e.kind for e in run.events}
    assert {"slip", "stick"} <= kinds
    for e in run.events:
        R = eng.reset_map(e.modes_minus, e.trigger, e.modes_plus)
        np.testing.assert_allclose(R @ e.X_minus, e.X_plus, rtol=1e-13, atol=1e-15)


def test_solver_choice_for_the_switch_law(regular):
    with pytest.raises(InputError, match="delta"):
        simulate_rig(regular, 0.05, SwitchLaw(0.34, 0.26, delta=3.0), cutoff_hz=200.0, solver="exact")
    with pytest.raises(InputError, match="for the switch law"):
        simulate_rig(regular, 0.05, LAW, cutoff_hz=200.0, solver="cvodes")
    decaying = simulate_rig(regular, 0.05, SwitchLaw(0.34, 0.26, delta=3.0), cutoff_hz=200.0, sample_rate=2000.0)
    assert decaying.solver.startswith("event-driven/")       # a decaying law keeps the integrator by default


def test_a_slack_wire_is_reported_not_papered_over(spec_calibrated):
    # mu_d = 0.05: the rod force falls by 2 (T_b - T_d) ~ 1.9 kN after a break-away at ~1.1 kN, the wire goes
    # slack; the closed form covers a taut wire only, so the exact path stops with the time and the fix
    m = compile_rig(with_values(spec_calibrated, {"flex.knuckle.stiffness_scale": 2.717}))
    with pytest.raises(EvaluationFailure, match="wire went slack at t = .*solver='integrator'"):
        simulate_rig(m, 0.6, SwitchLaw(0.34, 0.05), cutoff_hz=200.0, sample_rate=2000.0)


@pytest.mark.slow
def test_same_cycle_sequence_as_the_integrator_on_the_thesis_calibrated_rig(model_calibrated):
    # the anchor case (fitted knuckle, irregular partial-slip regime, 4 s ~ 14 cycles at 12.5 kHz): the issue
    # asks for the same cycle sequence for >= 10 cycles. The two paths drift apart by the integrator's error
    # amplified by the unstable period-1 orbit (|multiplier| ~1.6): measured 1e-7 s after the first cycle,
    # 4e-4 s after 14 (the integrator at rtol 1e-10 follows the exact path to 2e-8 s there)
    exact = simulate_rig(model_calibrated, 4.0, LAW)
    integ = simulate_rig(model_calibrated, 4.0, LAW, solver="integrator", reduced=exact.rig)
    seq = [(i, k) for _, i, k in exact.events]
    assert seq == [(i, k) for _, i, k in integ.events]
    assert sum(1 for i, k in seq if k == "slip" and i == 0) >= 10


def test_a_high_cut_off_still_gives_mass_normalised_coordinates():
    """At 1000 Hz the static-correction columns are nearly dependent on the modes: one M-orthonormalisation
    pass left |M - I| = 1.8e-6 on the thesis-calibrated rig at 10 bar (measured), above the exact path's
    1e-6 ("must have M = I" stopped the gap suite's model-variant runs); the second pass leaves ~2e-13."""
    from calib.data.rig_sim import operating_overrides
    from model.rig.compile import compile_rig
    from model.rig.sim.exact import contact_system
    from model.rig.sim.reduce import reduce_rig
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", "thesis-calibrated")
    rig = reduce_rig(compile_rig(spec, operating_overrides(spec, 10e5, 4e-3)), 1000.0)
    assert np.abs(rig.M - np.eye(rig.m)).max() < 1e-9
    contact_system(rig)     # accepted
