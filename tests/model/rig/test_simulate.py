"""Rig time simulation (issue 3 item 5): reduction, Jacobian, energy balance, stick-slip, switch law,
dataset round trip. Short runs on truncated models keep the file's runtime low.

"Stiff knuckle" below is the rig file with ``flex.knuckle.stiffness_scale = 2.717`` (10x the anchor
fit's 0.2717): there both pads stick and slip together and the stick-slip is the clean,
single-spring one the closed forms describe (see docs/rig_simulation.md for why the fitted knuckle
gives an irregular partial-slip regime instead).
"""
from __future__ import annotations

import argparse

import numpy as np
import pytest
import scipy.linalg as sla

from model.friction import SwitchLaw
from model.rig.compile import compile_rig
from model.rig.spec.load import load_rig
from model.rig.sim.analysis import energy_balance, gross_slips, stick_slip
from model.rig.sim.reduce import reduce_rig
from model.rig.sim.smooth import SmoothEquations
from model.rig.sim.simulate import simulate_rig
from model.rig.compile.statics import breakaway_wire_force

# rigid pad lock: the closed forms and the switch-vs-eq. 5.2 comparison below are for pads locked to
# the disc (eq. 5.2 has no stick stiffness); the rig file's stick springs are tested separately
STIFF_KNUCKLE = {"flex.knuckle.stiffness_scale": 2.717, "contact_law.tangential_stiffness": "rigid"}


@pytest.fixture(scope="module")
def calibrated():
    return compile_rig(load_rig("thesis", "thesis-calibrated"))


@pytest.fixture(scope="module")
def stiff():
    return compile_rig(load_rig("thesis", "thesis-calibrated"), STIFF_KNUCKLE)


@pytest.fixture(scope="module")
def stiff_adams(stiff):
    return simulate_rig(stiff, 2.2, cutoff_hz=200.0, sample_rate=2000.0)


def _stick_frequencies(M, K, A):
    T = sla.null_space(A)
    w2 = sla.eigh(T.T @ K @ T, T.T @ M @ T, eigvals_only=True)
    return np.sqrt(np.abs(w2)) / (2 * np.pi)


def test_reduced_model_keeps_the_stick_modes(calibrated):
    # truth: the compiled (unreduced) stick state; the reduced basis (modes < 200 Hz + static
    # correction) locked at both pads must give its modes below 80 Hz within 1 % (Rayleigh-Ritz:
    # only from above)
    rig = reduce_rig(calibrated, 200.0)
    K = rig.K + rig.wire_k * np.outer(rig.wire_g, rig.wire_g)
    f_red = _stick_frequencies(rig.M, K, np.vstack([rig.w, rig.r]))
    st = calibrated.stick
    f_full = np.sqrt(np.abs(sla.eigh(0.5 * (st.K + st.K.T), st.M, eigvals_only=True))) / (2 * np.pi)
    ref = f_full[(f_full > 1.0) & (f_full < 80.0)]
    got = f_red[(f_red > 1.0)][: ref.size]
    assert np.all(got >= ref * (1 - 1e-9))
    np.testing.assert_allclose(got, ref, rtol=0.01)


def test_smooth_jacobian_equals_finite_differences(calibrated):
    # truth: central differences of the right-hand side at a state in the Stribeck range
    rig = reduce_rig(calibrated, 200.0)
    eq = SmoothEquations(rig, calibrated.friction_law)
    rng = np.random.default_rng(3)
    y = np.concatenate([rng.normal(size=rig.m) * 1e-5, rng.normal(size=rig.m) * 1e-4])
    J = eq.jac(0.05, y)
    h = 1e-10
    Jn = np.column_stack([(eq.rhs(0.05, y + h * e) - eq.rhs(0.05, y - h * e)) / (2 * h) for e in np.eye(y.size)])
    # tolerance: central-difference truncation + round-off at this step, relative to the largest entry
    assert np.max(np.abs(J - Jn)) <= 1e-6 * np.max(np.abs(J))


def test_energy_balance_of_a_slip_phase(calibrated):
    # eq. (6.1)'s idea made exact: wire work + friction work + damping work = change of kinetic +
    # potential energy over a gross slip; work integrated by CVODES as extra states at rtol 1e-8,
    # so the residual must be at that level (1e-5 of the largest term leaves 1000x margin)
    traj = simulate_rig(calibrated, 0.3, cutoff_hz=200.0, sample_rate=5000.0, energy=True, rtol=1e-8, atol=1e-11)
    slips = gross_slips(traj)
    a, b = next((s, e) for s, e in slips if s > 0.1 and e - s > 5e-3)
    bal = energy_balance(traj, a - 2e-3, b + 2e-3)
    assert bal.friction_work < 0 and bal.damping_work < 0
    assert abs(bal.friction_work) > 0.1 * abs(bal.wire_work)     # a real slip: friction dissipates
    assert abs(bal.relative) < 1e-5


def test_stick_slip_exists_with_thesis_calibrated_bushings(calibrated):
    # the fitted rig sticks and slips; the rod force can never exceed the gross break-away
    # 2 mu_s N r_e / r_d (closed form, eq. 4.10 read backwards, ~1139 N)
    traj = simulate_rig(calibrated, 1.2, cutoff_hz=400.0, sample_rate=2000.0)
    ss = stick_slip(traj)
    assert ss.force.has_stick_slip, ss.force.reason
    gross = breakaway_wire_force(calibrated).gross
    assert traj.wire_tension.max() <= 1.01 * gross
    print(f"calibrated: f_ss {ss.force.frequency_hz:.3f} Hz, stick:slip {ss.force.stick_slip_ratio:.2f} "
          "(thesis ADAMS 3.61 Hz, ~9:1; rig 3.49 Hz)")


def test_clean_stick_slip_follows_the_single_spring_closed_form(stiff, stiff_adams):
    # closed form for a stick-slip where both pads hold: the rod force peaks at the gross break-away
    # T_b = 2 mu_s N r_e / r_d; during stick it rises at k_eff * v, k_eff = wire in series with the
    # stuck structure seen along the wire (from the compiled stick state)
    traj = stiff_adams
    ss = stick_slip(traj)
    assert ss.force.has_stick_slip, ss.force.reason
    T_b = breakaway_wire_force(stiff).gross
    late = traj.t > 0.5
    assert traj.wire_tension[late].max() == pytest.approx(T_b, rel=0.01)   # 1 %: creep below v_s of eq. 5.2
    st = stiff.stick
    gs = stiff.drive.g @ stiff.stick_from_free
    K_struct = st.K - stiff.drive.k * np.outer(gs, gs)
    c_struct = gs @ np.linalg.solve(K_struct, gs)
    k_eff = 1.0 / (1.0 / stiff.drive.k + c_struct)
    stick_iv = ss.force.stick_intervals
    rates = []
    for s, e in stick_iv:
        sel = (traj.t > s + 0.3 * (e - s)) & (traj.t < e - 0.1 * (e - s))
        if sel.sum() > 10:
            rates.append(np.polyfit(traj.t[sel], traj.wire_tension[sel], 1)[0])
    # 3 %: the eq. 5.2 "stick" creeps at up to v_s = 0.06 mm/s of the 3 mm/s pad speed (2 %)
    assert np.median(rates) == pytest.approx(k_eff * stiff.drive.speed, rel=0.03)


def test_switch_and_adams_laws_agree_on_the_stick_slip_frequency(stiff):
    # same mu_s / mu_d and the same contact model (the two pads as one equivalent contact, see
    # combine_pads): eq. 5.2's steep regularisation (v_s = 0.06 mm/s) is then close to exact stick.
    # (With separate pads the two stick models differ in kind: the exact stick locks the moment
    # between the pads, eq. 5.2's viscous stick lets it creep away; see docs/rig_simulation.md.)
    switch = simulate_rig(stiff, 2.2, SwitchLaw(mu_s=0.34, mu_k=0.26), cutoff_hz=200.0, sample_rate=2000.0,
                          pads="combined")
    adams = simulate_rig(stiff, 2.2, cutoff_hz=200.0, sample_rate=2000.0, pads="combined")
    f_switch = stick_slip(switch).force.frequency_hz
    f_adams = stick_slip(adams).force.frequency_hz
    assert f_switch == pytest.approx(f_adams, rel=0.03)   # 3 %: "within a few %" (issue 3)
    assert any(kind == "stick" for _, _, kind in switch.events)
    assert np.all(switch.slip_velocity[switch.stick] == pytest.approx(0.0, abs=1e-9))   # exact stick


def test_data_generate_rig_round_trips(tmp_path, stiff_adams):
    from calib.commands import data
    from calib.data.dataset import load_dataset
    from calib.data.processing import stick_slip_from_rod_force

    parser = argparse.ArgumentParser()
    data.register(parser.add_subparsers(dest="command"))
    out = tmp_path / "sim"
    args = parser.parse_args(["data", "generate", "thesis", "--pressure", "8bar", "--speed", "4mm/s", "--duration",
                              "2.2 s", "--cutoff", "200 Hz", "--set", "flex.knuckle.stiffness_scale=2.717",
                              # the stiff_adams fixture's setting, named: the command's defaults are the
                              # baseline (nominal bushings, switch law) since issue 17
                              "--bushings", "thesis-calibrated", "--friction", "adams",
                              "--out", str(out), "--json"])
    assert args.func(args) == 0
    ds = load_dataset(out / "dataset")
    assert ds.condition.brake_pressure == pytest.approx(8e5) and ds.condition.ramp_speed == pytest.approx(4e-3)
    assert len(ds.channels) == 30 and ds.sample_rate == 12_500.0
    # 8 bar on r_p = 30 mm is 2262 N, not the file's 2200 N: break-away scales with N
    f_ds = stick_slip_from_rod_force(ds).frequency_hz
    import json

    summary = json.loads((out / "summary.json").read_text())
    f_sim = summary["stick_slip_frequency_rod_force_hz"]
    assert f_ds == pytest.approx(f_sim, abs=1.0 / ds.duration)   # within the spectral resolution 1/T
    assert summary["dataset_stick_slip_frequency_rod_force_hz"] == pytest.approx(f_ds)
    # clean sawtooth (stiff knuckle): the rod-force and the disc-velocity analyses give one frequency
    assert summary["stick_slip_frequency_hz"] == pytest.approx(f_sim, rel=0.02)   # disc vs rod force, clean case


def test_elasto_plastic_stick_holds_its_spring_and_slips_at_mu_s_n():
    # the rig file's pad stick springs (k_t = 1.14e7 N/m, c_t = 250 N*s/m), switch law, stiff knuckle:
    # (a) separate pads, 600 N preload (both pads below mu_s N): the run starts in equilibrium, the
    # springs' anchors hold the static pad forces;
    # then pads combined: (c) every break-away happens at |F| = mu_s N and every slip carries mu_d N;
    # (d) the force is continuous at re-stick (elasto-plastic: the spring takes over the slip force)
    spec = load_rig("thesis", "thesis-calibrated")
    from model.rig.spec.params import with_values
    law = SwitchLaw(mu_s=0.34, mu_k=0.26)
    m600 = compile_rig(with_values(spec, {"flex.knuckle.stiffness_scale": 2.717, "wire.preload": "600 N"}))
    start = simulate_rig(m600, 0.02, law, cutoff_hz=200.0, sample_rate=20_000.0)
    acc0 = np.abs(start.signals[0, :27]).max()
    # (a) measured 0.011 m/s^2 (the truncated basis' projection of the full static state); 0.1 m/s^2
    # is 0.3 % of the 30-40 m/s^2 a slip gives; a wrong anchor sign gives hundreds
    assert acc0 < 0.1, acc0
    assert not start.events                      # nothing slips in 20 ms from 600 N (break-away ~870 N)
    m = compile_rig(with_values(spec, {"flex.knuckle.stiffness_scale": 2.717}))
    traj = simulate_rig(m, 1.0, law, cutoff_hz=200.0, sample_rate=20_000.0, pads="combined")
    rig = traj.rig
    N = traj.normal_force[:, 0]
    F = traj.friction_force[:, 0]
    kinds = [k for _, _, k in traj.events]
    assert "slip" in kinds and "stick" in kinds
    for t_ev, _, kind in traj.events:
        k = np.searchsorted(traj.t, t_ev)
        if kind == "slip" and 0 < k < traj.t.size - 1:
            # (c) 1 %: 20 kHz output grid around the event, N varies by < 0.1 %
            assert abs(F[k - 1]) == pytest.approx(law.mu_s * N[k - 1], rel=0.01)
    slipping = ~traj.stick[:, 0]
    np.testing.assert_allclose(np.abs(F[slipping]), law.mu_k * N[slipping], rtol=1e-9)          # (c)
    stuck = traj.stick[:, 0]
    assert np.all(np.abs(F[stuck]) <= law.mu_s * N[stuck] * (1 + 1e-9))
    # (d) the largest jump of F between output samples is a slip onset (mu_s -> mu_d), never a re-stick
    jumps = np.abs(np.diff(F))
    restick = np.flatnonzero(np.diff(stuck.astype(int)) == 1)
    assert np.all(jumps[restick] < 0.02 * law.mu_k * N[restick])   # 2 %: spring motion in one 50 us sample
    assert rig.compliant_stick and rig.k_t[0] == pytest.approx(2 * 1.14e7)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "not met with converged numerics: the exact switch path (now the default) gives 3.409 Hz over 6 s "
    "(-5.6 % vs 3.61 Hz), and so does the integrator path at rtol 1e-10 (3.40872 Hz; rtol 1e-8: 3.4285, "
    "rtol 1e-6: 3.622 Hz). The regime is irregular (unstable period-1 orbit, multiplier -1.59, "
    "model/rig/orbit/limit_cycle.py), so the earlier pass measured the integrator's error; see docs/rig_simulation.md"))
def test_anchor_stick_slip_frequency_within_5_percent_of_the_thesis_adams_model(calibrated):
    # issue 3 acceptance (model-to-model anchor): thesis sec. 6.1, ADAMS f_ss = 3.61 Hz with the
    # Table 6.2 bushings; 5 % is the tolerance. Switch law (mu_s 0.34 / mu_d 0.26) with the
    # pads' elasto-plastic stick springs (rig file estimate 1.14e7 N/m, 250 N*s/m), 6 s from the
    # 1000 N static state, rod-force saw-tooth (Fig. 4.1's quantity), the analyzer's own start
    # detection. Converged (exact path = integrator at rtol 1e-10): 3.4087 Hz over 19 cycles, -5.6 %.
    # Counting only after 1 s gives 3.4592 Hz (-4.2 %): in this irregular regime (no stable orbit) a
    # run's f_ss depends on the window, so neither number is a well-defined model output (the
    # limit-cycle search says "irregular"); the anchor is recorded as not met rather than the window
    # chosen to pass.
    from signals.stickslip import analyze_force

    traj = simulate_rig(calibrated, 6.0, SwitchLaw(mu_s=0.34, mu_k=0.26), sample_rate=2000.0)
    ss = analyze_force(traj.t, traj.wire_tension)
    assert ss.has_stick_slip and ss.n_cycles >= 15, ss.reason
    assert ss.frequency_hz == pytest.approx(3.61, rel=0.05)
    assert traj.wire_tension.max() <= 1.01 * breakaway_wire_force(calibrated).gross   # never above T_b
