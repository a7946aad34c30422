"""Known-truth checks of each library effect: exact bookkeeping, limits, closed forms.

The rig is the thesis rig with the thesis-calibrated bushings (Table 6.2); its pads sit at
r_e = 0.137 m, both normal forces equal the chamber force (2200 N: the caliper floats along the
axle on its guide pins, so force balance along y is exact), the disc slides along -z at the pads.
"""
import numpy as np
import pytest
import scipy.linalg as sla

from core.errors import InputError
from model.friction import AdamsStepLaw, ExponentialLaw, SwitchLaw
from model.friction.shaped import VelocityDecayLaw
from model.rig.compile import compile_rig, compile_structure
from model.rig.compile.pipeline import LOCK_STIFFNESS
from model.rig.compile.statics import breakaway_wire_force
from model.rig.effects import (AddedMass, CompliantMount, FramedMount, FrictionLevels, PadCompliance, PressureCalibration,
                               PressureCentroid, SlipVelocityDecay, StructuralStiffness, WireDamping)
from model.rig.effects.loads import WIRE_DAMPING_EQ_4_7
from model.rig.friction import rig_friction_law
from model.rig.spec.params import with_values

KINDS = ("adams", "regularized", "switch")


def _undamped(state):
    return np.sqrt(np.abs(sla.eigh(0.5 * (state.K + state.K.T), state.M, eigvals_only=True))) / (2 * np.pi)


# -- structural ---------------------------------------------------------------------------------
def test_framed_mount_adds_its_frame_body_and_bushing(spec_calibrated):
    e = FramedMount("frame@JOINT_13", "JOINT_13", 6.0, 2e7, 2e5)
    spec = e.transform_spec(spec_calibrated)
    body = spec.rigid["frame@JOINT_13"]
    assert body.mass == 6.0 and body.com == spec_calibrated.flex["con1"].node("gnd")
    np.testing.assert_allclose(np.reshape(body.inertia, (3, 3)), 6.0 * 0.1 ** 2 * np.eye(3))   # r_g = 0.1 m
    assert "JOINT_13" not in spec.joints
    fix = spec.joints["frame@JOINT_13.fix"]
    assert (fix.type, fix.a, fix.b) == ("fixed", "con1.gnd", "frame@JOINT_13")
    bushing = spec.bushings["frame@JOINT_13"]
    assert (bushing.a, bushing.b) == ("frame@JOINT_13", "ground")
    assert spec.bushing_values("frame@JOINT_13").k == (2e7,) * 3 + (2e5,) * 3


def test_framed_mount_limits_and_its_mass_lowers_every_mode(spec_calibrated, model_calibrated):
    # (a) stiff springs, negligible frame: the fixed joint again (the 40 lowest stick modes, 1e-3 as the
    # massless mount's test: 1e12 N/m in series with <= 4.5e7 N/m bushings)
    ref = _undamped(model_calibrated.stick)
    stiff = compile_rig(spec_calibrated, effects=(FramedMount("f", "JOINT_13", 1e-3, 1e12, 1e10),))
    assert _undamped(stiff.stick)[:40] == pytest.approx(ref[:40], rel=1e-3)
    # (b) same springs: the frame's mass sits on the console node's coordinates, so the stiffness is the
    # massless mount's and the mass only grows: every frequency can only fall (Rayleigh quotient)
    massless = _undamped(compile_rig(spec_calibrated, effects=(CompliantMount("f", "JOINT_13", 1e6, 1e4),)).stick)
    light = _undamped(compile_rig(spec_calibrated, effects=(FramedMount("f", "JOINT_13", 1e-3, 1e6, 1e4),)).stick)
    heavy = _undamped(compile_rig(spec_calibrated, effects=(FramedMount("f", "JOINT_13", 20.0, 1e6, 1e4),)).stick)
    # 1 g on a 0.8 kg console: the modes below 150 Hz (where creep groan lives) to 1e-4; above, the
    # console's local modes feel the frame's rotary inertia (1e-5 kg*m^2, of the node's own) by ~1 %
    assert light[:10] == pytest.approx(massless[:10], rel=1e-4)
    assert np.all(heavy[:40] <= massless[:40] * (1 + 1e-9)) and heavy[:40].sum() < 0.99 * massless[:40].sum()


def test_two_effects_on_one_joint_are_an_input_error(spec_calibrated):
    with pytest.raises(InputError) as err:
        compile_rig(spec_calibrated, effects=(CompliantMount("a", "JOINT_13", 1e6, 1e4),
                                              FramedMount("b", "JOINT_13", 1.0, 1e6, 1e4)))
    assert str(err.value) == ("effect 'b' (framed_mount) at 'JOINT_13': must name a fixed joint to ground, got "
                              "'JOINT_13'; use one of ['JOINT_14', 'JOINT_9']")


def test_structural_stiffness_is_the_rig_files_scale_multiplied(spec_calibrated):
    # the effect multiplies flex.knuckle.stiffness_scale (0.2717 in the file): the same compiled model
    # bit for bit; the body's fixed-interface frequencies scale by sqrt(2) exactly (K -> 2K, M kept)
    e = StructuralStiffness("stiffness@knuckle", "knuckle", 2.0)
    a = compile_rig(spec_calibrated, effects=(e,))
    b = compile_rig(spec_calibrated, {"flex.knuckle.stiffness_scale": 0.2717 * 2.0})
    np.testing.assert_array_equal(a.stick.K, b.stick.K)
    base = compile_structure(spec_calibrated)
    np.testing.assert_allclose(a.cb["knuckle"].fixed_frequencies_hz, np.sqrt(2.0) * base.cb["knuckle"].fixed_frequencies_hz,
                               rtol=1e-12)
    np.testing.assert_array_equal(a.cb["knuckle"].M, base.cb["knuckle"].M)


# -- friction -------------------------------------------------------------------------------------
def test_friction_levels_on_every_law_kind(spec_calibrated):
    e = FrictionLevels("friction_levels", 1.2, 0.5)
    laws = {k: rig_friction_law(spec_calibrated, k, (e,)) for k in KINDS}
    f = spec_calibrated.friction
    assert laws["adams"] == AdamsStepLaw(mu_s=1.2 * 0.34, mu_d=0.5 * 1.2 * 0.34, v_s=f.v_s, v_d=f.v_d)
    assert laws["switch"] == SwitchLaw(mu_s=1.2 * 0.34, mu_k=0.5 * 1.2 * 0.34)
    reg = laws["regularized"]
    assert isinstance(reg, ExponentialLaw)
    assert reg.mag * reg.fr == pytest.approx(1.2 * 0.34, rel=1e-15) and reg.fr == pytest.approx(2.0)
    # keeping the file's ratio mu_d/mu_s, the exponential curve is scaled as a whole: its peak too
    keep = FrictionLevels("keep", 1.2, 0.26 / 0.34)
    base_peak = rig_friction_law(spec_calibrated, "regularized").peak()[1]
    assert rig_friction_law(spec_calibrated, "regularized", (keep,)).peak()[1] == pytest.approx(1.2 * base_peak,
                                                                                                rel=1e-12)


def test_friction_levels_scale_the_break_away_and_leave_the_stick_state(spec_calibrated, model_calibrated):
    m = compile_rig(spec_calibrated, effects=(FrictionLevels("f", 1.2, 0.5),))
    # break-away = mu_s N r_e / r_d per pad and in total: linear in mu_s (the statics do not move)
    b0, b1 = breakaway_wire_force(model_calibrated), breakaway_wire_force(m)
    assert b1.gross == pytest.approx(1.2 * b0.gross, rel=1e-12) and b1.first_pad == pytest.approx(1.2 * b0.first_pad,
                                                                                                  rel=1e-12)
    np.testing.assert_array_equal(m.stick.K, model_calibrated.stick.K)
    np.testing.assert_array_equal(m.stick.C, model_calibrated.stick.C)
    assert not np.allclose(m.slip.K, model_calibrated.slip.K)   # mu0 = mu_d scaled: the mu0 k_n w g^T term


def test_slip_velocity_decay_closed_forms(spec_calibrated):
    e = SlipVelocityDecay("slip_decay", 50.0)
    switch = rig_friction_law(spec_calibrated, "switch", (e,))
    assert switch == SwitchLaw(mu_s=0.34, mu_k=0.26, delta=50.0)
    adams = rig_friction_law(spec_calibrated, "adams", (e,))
    assert isinstance(adams, VelocityDecayLaw) and adams.onset == 0.06e-3
    v = np.array([2e-3, 5e-3, 3e-2, -1e-2])   # beyond v_d = 1.8 mm/s
    # closed form: eq. 5.2's mu_d, decayed from v_s on
    np.testing.assert_allclose(adams.mu(v), np.sign(v) * 0.26 / (1 + 50.0 * (np.abs(v) - 0.06e-3)), rtol=1e-15)
    # switch and eq. 5.2 differ by the shift v_s: relative 50*6e-5/(1 + 50|v|) < 0.3 %
    np.testing.assert_allclose(adams.mu(v), switch.mu(v), rtol=50.0 * 0.06e-3)
    below = np.linspace(-0.06e-3, 0.06e-3, 7)
    np.testing.assert_array_equal(adams.mu(below), rig_friction_law(spec_calibrated, "adams").mu(below))
    assert adams.peak() == (0.06e-3, 0.34)
    assert SlipVelocityDecay("none", 0.0).friction_law(switch, "switch", spec_calibrated) is switch
    with pytest.raises(InputError) as err:
        e.friction_law(switch, "switch", spec_calibrated)
    assert str(err.value) == ("effect 'slip_decay' (slip_velocity_decay): needs a switch law without decay, got 50.0; "
                              "use one slip_velocity_decay effect per model")


def test_slip_velocity_decay_enters_the_slip_state_as_eq_2_9_says(spec_calibrated, model_calibrated):
    # slip state = free + sum_c [N mu'(v0) w w^T + mu0 N / v0 r r^T + mu0 c_n w g^T] (C), + mu0 k_n w g^T (K):
    # the difference to the base model is the same sum with the law's differences at v0 = 3.04 mm/s
    m = compile_rig(spec_calibrated, effects=(SlipVelocityDecay("d", 50.0),))
    v0 = spec_calibrated.friction.slip_speed
    l0, l1 = model_calibrated.friction_law, m.friction_law
    dmu, d_slope = float(l1.mu(v0) - l0.mu(v0)), float(l1.dmu_dv(v0) - l0.dmu_dv(v0))
    dC = sum(c.normal_force * d_slope * np.outer(c.w, c.w) + dmu * c.normal_force / v0 * np.outer(c.r, c.r)
             + dmu * c.c_n * np.outer(c.w, c.g) for c in m.contacts)
    dK = sum(dmu * c.k_n * np.outer(c.w, c.g) for c in m.contacts)
    scale = np.abs(m.slip.C).max()
    assert np.abs((m.slip.C - model_calibrated.slip.C) - dC).max() <= 1e-9 * scale
    assert np.abs((m.slip.K - model_calibrated.slip.K) - dK).max() <= 1e-9 * np.abs(m.slip.K).max()
    assert d_slope < 0   # the decay makes the slope at the operating point negative: destabilising (eq. 2.5)
    assert breakaway_wire_force(m) == breakaway_wire_force(model_calibrated)   # the peak is kept


# -- pads, loads ----------------------------------------------------------------------------------
def test_pad_compliance_is_the_contact_laws_stick_spring(spec_calibrated):
    e = PadCompliance("pad_compliance", 3e6, 100.0)
    a = compile_rig(spec_calibrated, effects=(e,))
    b = compile_rig(spec_calibrated, {"contact_law.tangential_stiffness": 3e6, "contact_law.tangential_damping": 100.0})
    np.testing.assert_array_equal(a.stick.K, b.stick.K)
    np.testing.assert_array_equal(a.static.pad_tangential_force, b.static.pad_tangential_force)
    # stick = free + k_t on both in-plane pad directions (exact)
    np.testing.assert_array_equal(a.stick.K, a.free.K + 3e6 * a.lock_rows.T @ a.lock_rows)
    # the stiff limit k_t = LOCK_STIFFNESS (1e10 N/m) is the rigid lock's pad split, bit for bit (the
    # rigid lock splits the pad forces with exactly those springs)
    stiff = compile_rig(spec_calibrated, effects=(PadCompliance("p", LOCK_STIFFNESS, 0.0),))
    rigid = compile_rig(spec_calibrated, {"contact_law.tangential_stiffness": "rigid"})
    np.testing.assert_array_equal(stiff.static.pad_tangential_force, rigid.static.pad_tangential_force)


def test_pressure_centroid_moves_the_pads_and_scales_the_break_away_with_r_e(spec_calibrated, model_calibrated):
    e = PressureCentroid("pressure_centroid", 0.01, 0.02)
    spec = e.transform_spec(spec_calibrated)
    # pads at x = -r_e, z = 0: radial = -x, the disc slides along -z there; the centroid moves 0.01 m
    # outwards and 0.02 m along the arc of radius 0.147 m
    a = 0.02 / 0.147
    for name, y in (("inner", -0.014), ("outer", 0.014)):
        np.testing.assert_allclose(spec.contacts[name].at, (-0.147 * np.cos(a), y, -0.147 * np.sin(a)), atol=1e-15)
    m = compile_rig(spec_calibrated, effects=(e,))
    # gross break-away 2 mu_s N r_e / r_d (disc moment balance, eq. 4.10 read backwards): N stays the
    # chamber force, so it scales with r_e exactly
    assert [c.normal_force for c in m.contacts] == pytest.approx([2200.0, 2200.0], rel=1e-12)
    assert breakaway_wire_force(m).gross == pytest.approx(
        breakaway_wire_force(model_calibrated).gross * 0.147 / 0.137, rel=1e-9)


def test_wire_damping_scales_the_eq_4_9_coefficient_and_only_the_damping(spec_calibrated, model_calibrated):
    # eq. 4.7 with the thesis's wire test: eta_0 = (40.7 - 38.5)/39.4, k_B L_B = (2 pi 39.4)^2 * 10 kg * 0.33 m
    eta0 = (40.7 - 38.5) / 39.4
    assert WIRE_DAMPING_EQ_4_7 == pytest.approx(eta0 * np.sqrt(10.0 * (2 * np.pi * 39.4) ** 2 * 10.0 * 0.33), abs=0.01)
    e = WireDamping("wire_damping", WIRE_DAMPING_EQ_4_7 / 25.08)
    m = compile_rig(spec_calibrated, effects=(e,))
    assert m.drive.c == pytest.approx(WIRE_DAMPING_EQ_4_7 / np.sqrt(0.57), rel=1e-12)   # 105.2 N*s/m
    g = m.drive.g
    np.testing.assert_allclose(m.free.C - model_calibrated.free.C, (m.drive.c - model_calibrated.drive.c) * np.outer(g, g),
                               atol=1e-9 * np.abs(m.free.C).max())
    np.testing.assert_array_equal(m.stick.K, model_calibrated.stick.K)


def test_pressure_calibration_scales_the_normal_forces_and_the_break_away(spec_calibrated, model_calibrated):
    e = PressureCalibration("pressure_calibration", 2262.0 / 2200.0)   # 8 bar on r_p = 30 mm
    m = compile_rig(spec_calibrated, effects=(e,))
    assert [c.normal_force for c in m.contacts] == pytest.approx([2262.0, 2262.0], rel=1e-12)
    assert breakaway_wire_force(m).gross == pytest.approx(breakaway_wire_force(model_calibrated).gross * 2262 / 2200,
                                                          rel=1e-12)
    same = compile_rig(with_values(spec_calibrated, {"chamber.force": 2200.0 * (2262.0 / 2200.0)}))
    np.testing.assert_array_equal(m.stick.K, same.stick.K)


def test_friction_effects_reach_both_driven_runs_as_their_laws_say(spec_calibrated):
    # 1100 N preload: the inner pad (break-away 870 N) slips from the start. Switch law: every slipping
    # sample carries mu_k' N / (1 + delta |u|), the decay of the effect on the levels of the other effect
    # (1e-9: the same expression evaluated twice); eq. 5.2: the smooth solver's force is mu(|u|) N along
    # -u (1e-6: its speed floor 1e-12 m/s is 1e-6 of the slowest slip counted)
    effects = (FrictionLevels("friction_levels", 1.1, 0.7), SlipVelocityDecay("slip_decay", 50.0))
    m = compile_rig(with_values(spec_calibrated, {"wire.preload": "1100 N"}), effects=effects)
    from model.rig.sim.simulate import simulate_rig

    switch = rig_friction_law(m.spec, "switch", m.effects)
    assert switch == SwitchLaw(mu_s=1.1 * 0.34, mu_k=0.7 * 1.1 * 0.34, delta=50.0)
    run = simulate_rig(m, 0.1, switch, cutoff_hz=200.0, sample_rate=2000.0)
    slipping = ~run.stick
    assert slipping.sum() > 10
    u, N, F = run.slip_velocity[slipping], run.normal_force[slipping], run.friction_force[slipping]
    np.testing.assert_allclose(np.abs(F), switch.mu_k / (1 + 50.0 * np.abs(u)) * N, rtol=1e-9)
    adams = rig_friction_law(m.spec, "adams", m.effects)
    run = simulate_rig(m, 0.1, adams, cutoff_hz=200.0, sample_rate=2000.0)
    moving = np.abs(run.slip_velocity) > 1e-6
    u, N, F = run.slip_velocity[moving], run.normal_force[moving], run.friction_force[moving]
    np.testing.assert_allclose(F, -adams.mu(u) * N, rtol=1e-6)


@pytest.mark.parametrize("effects, message", [
    ((AddedMass("m", "wheel", 1.0),),
     "effect 'm' (added_mass) on 'wheel': must name a rigid body or '<flex>.<node>', got 'wheel'; use a body of the "
     "rig, e.g. caliper"),
    ((AddedMass("m", "knuckle.nowhere", 1.0),),
     "effect 'm' (added_mass) on 'knuckle.nowhere': must name a rigid body or '<flex>.<node>', got "
     "'knuckle.nowhere'; use a body of the rig, e.g. caliper"),
    ((CompliantMount("m", "JOINT_99", 1e6, 1e4),),
     "effect 'm' (compliant_mount) at 'JOINT_99': must name a fixed joint to ground, got 'JOINT_99'; use one of "
     "['JOINT_13', 'JOINT_14', 'JOINT_9']"),
    ((StructuralStiffness("s", "disc", 2.0),),
     "effect 's' (structural_stiffness) on 'disc': must name a flexible body, got 'disc'; use one of ['bjb', 'con1', "
     "'con2', 'con3', 'fork', 'knuckle', 'lca', 'tierod', 'uca']"),
    ((FramedMount("frame.13", "JOINT_13", 1.0, 1e6, 1e4),),
     "effect 'frame.13' (framed_mount): its name becomes a bushing and must not contain '.', got 'frame.13'; use "
     "'@', '_' or '-' instead"),
    ((CompliantMount("B3", "JOINT_13", 1e6, 1e4),),
     "effect 'B3' (compliant_mount): its name becomes a bushing and must not be a body, bushing or spring of the "
     "rig, got 'B3'; rename the effect"),
    ((WireDamping("w", 2.0), PressureCalibration("w", 1.1)),
     "effect 'w': names must be unique among a model's effects, got 'w'; rename one of them"),
], ids=["unknown body", "unknown node", "unknown joint", "not flexible", "dotted name", "taken name", "duplicate"])
def test_bad_effects_word_for_word(spec_calibrated, effects, message):
    with pytest.raises(InputError) as err:
        compile_rig(spec_calibrated, effects=effects)
    assert str(err.value) == message


def test_out_of_bounds_values_word_for_word():
    with pytest.raises(InputError) as err:
        FrictionLevels("friction_levels", 3.0, 0.7)
    assert str(err.value) == ("effect 'friction_levels' (friction_levels): static_scale must be a number in [0.5, 2], "
                              "got 3.0; give static_scale within its physical bounds")
    with pytest.raises(InputError) as err:
        SlipVelocityDecay("slip_decay", float("nan"))
    assert str(err.value) == ("effect 'slip_decay' (slip_velocity_decay): decay must be a number in [0, 300] s/m, got "
                              "nan; give decay within its physical bounds")
