"""Compiled rig: statics against closed forms, K^-1 f, constraints, descriptors, errors."""
import numpy as np
import pytest
import scipy.linalg as sla

from core.errors import InputError
from model.rig.compile import compile_rig

R_D, R_E = 0.18, 0.137   # disc and effective pad radius, sec. 4.3.2


def test_pad_normal_forces_and_penetration_from_eq_5_1(model_calibrated):
    # floating caliper: each pad carries the full chamber force; delta = (N/k)^(1/e) with k = 1e5 N/mm^2
    for c in model_calibrated.contacts:
        assert c.normal_force == pytest.approx(2200.0, rel=1e-9)
        assert c.penetration == pytest.approx(np.sqrt(2200.0 / 1e11), rel=1e-9)   # 0.148 mm > d = 0.1 mm
        assert c.k_n == pytest.approx(2 * 1e11 * c.penetration, rel=1e-12)       # tangent of k delta^2
        assert c.c_n == pytest.approx(1e5)                                        # full c_max beyond d


def test_static_deflection_under_the_wire_preload_is_K_inverse_f(spec_calibrated, model_calibrated):
    m0 = compile_rig(spec_calibrated, {"wire.preload": "0 N"})
    m1 = model_calibrated
    Ts = m1.stick_from_free
    # stick tangent stiffness with the wire spring, load k_w*s0 on the wire row (slider at s0)
    d = m1.drive
    f = d.k * (d.s0 - m0.drive.s0) * d.g
    dz = Ts @ np.linalg.solve(m1.stick.K, Ts.T @ f)
    moved = m1.static.z - m0.static.z
    # the brake-force part is identical in both, so the difference is the preload response; the normal
    # law is nonlinear, so agreement is to the (tiny) change of pad penetration the preload causes
    assert np.linalg.norm(moved - dz) < 1e-6 * np.linalg.norm(dz)


def test_break_away_wire_force_is_2_mu_s_N_re_over_rd(model_calibrated, spec_calibrated):
    # disc moment balance: total circumferential pad force = T r_d / r_e exactly (small motion)
    m = model_calibrated
    total = m.static.pad_tangential_force[:, 0].sum()
    assert total == pytest.approx(m.static.wire_tension * R_D / R_E, rel=1e-6)
    assert np.abs(m.static.pad_tangential_force[:, 1]).max() < 1e-6 * total      # no net radial load
    from model.rig.compile.statics import breakaway_wire_force
    b = breakaway_wire_force(m)
    expected = 2 * 0.34 * 2200.0 * R_E / R_D       # = 1138.6 N (thesis eq. 4.10 inverted; Fig. 4.1 ~1100 N)
    assert b.gross == pytest.approx(expected, rel=1e-6)
    assert b.first_pad <= b.gross


def test_disc_spin_is_the_first_free_coordinate(model_calibrated):
    m = model_calibrated
    assert m.free.names[0] == "disc.spin"
    # a unit disc spin moves the disc rim sensor a9 at (0, 0, -0.18) by theta_y x r = (-0.18, 0, 0) per rad
    a9 = [i for i, c in enumerate(m.sensor_channels) if c.startswith("a9.")]
    spin_dir = np.array([0.0, 1.0, 0.0])
    expected = np.cross(spin_dir, np.array([0.0, 0.0, -0.18]))
    assert m.free.sensors[a9, 0] == pytest.approx(expected, abs=1e-12)
    # slip velocity row: a spin in the drive sense gives positive slip at r_e
    for c in m.contacts:
        assert abs(c.w[0]) == pytest.approx(R_E, rel=1e-9)
        assert c.w[0] * np.sign(m.drive.g[0]) > 0      # the wire pulls the disc in its sliding direction


def test_stick_state_is_free_plus_the_pad_stick_springs(model_calibrated, spec_calibrated):
    # rig file: stick compliance k_t, c_t on both in-plane pad directions (exactly, no other change)
    m = model_calibrated
    law = spec_calibrated.contact_law
    L = m.lock_rows
    np.testing.assert_allclose(m.stick.K - m.free.K, law.tangential_stiffness * L.T @ L, atol=1e-9 * np.abs(m.free.K).max())
    np.testing.assert_allclose(m.stick.C - m.free.C, law.tangential_damping * L.T @ L, atol=1e-9 * np.abs(m.free.C).max())
    # the static state is the equilibrium of structure + pad springs + eq. 5.1 normal forces under
    # chamber force and wire preload (free.K holds the wire spring and the linearised normal springs,
    # taken out again: the preload is a force, the normal law is the nonlinear k delta^e)
    K = m.free.K - m.drive.k * np.outer(m.drive.g, m.drive.g)
    for c in m.contacts:
        K = K - c.k_n * np.outer(c.g, c.g)
    z = m.static.z
    residual = (K + law.tangential_stiffness * L.T @ L) @ z + sum(c.normal_force * c.g for c in m.contacts) - m.static.f
    assert np.linalg.norm(residual) < 1e-8 * np.linalg.norm(m.static.f)


def test_states_are_positive_definite_and_stick_removes_the_locks(spec_calibrated):
    from model.rig.spec.params import with_values
    m = compile_rig(with_values(spec_calibrated, {"contact_law.tangential_stiffness": "rigid"}))
    for st in (m.free, m.stick):
        w2 = sla.eigh(0.5 * (st.K + st.K.T), st.M, eigvals_only=True)
        assert w2.min() > 0
    assert np.abs(m.lock_rows @ m.stick_from_free).max() < 1e-9
    # the 4 lock rows are partly redundant (both pads hang on one caliper assembly): they remove their rank
    assert m.free.n - m.stick.n == np.linalg.matrix_rank(m.lock_rows, tol=1e-9)


def test_rigidly_fixed_bodies_are_merged(model_calibrated, spec_calibrated):
    groups = model_calibrated.rigid_groups
    assert set(groups["caliper"]) == {"caliper", "outer_back_plate", "pad_outer"}
    assert set(groups["inner_back_plate"]) == {"piston", "inner_back_plate", "pad_inner"}
    names = {n.split(".")[0] for n in model_calibrated.full_names}
    assert "pad_outer" not in names and "piston" not in names


def test_overrides_change_the_model_and_errors_are_clear(spec_calibrated, model_calibrated):
    heavier = compile_rig(spec_calibrated, {"body.caliper.mass": "5.6 kg"})
    assert np.trace(heavier.free.M) > np.trace(model_calibrated.free.M)
    with pytest.raises(InputError, match=r"did you mean bushing\.B3\.k\.z"):
        compile_rig(spec_calibrated, {"bushing.B3.k.zz": 1.0})
    with pytest.raises(InputError, match=r"must be >= 0 N/m"):
        compile_rig(spec_calibrated, {"bushing.B3.k.z": -1.0})
    with pytest.raises(InputError, match=r"unit must be compatible with N/m"):
        compile_rig(spec_calibrated, {"bushing.B3.k.z": "300 N"})


def test_truncation_keeps_the_low_modes(spec_calibrated, model_calibrated):
    t = compile_rig(spec_calibrated, truncate_hz=400.0)
    assert t.stick.n < model_calibrated.stick.n
    f_full = np.sqrt(sla.eigh(model_calibrated.stick.K, model_calibrated.stick.M, eigvals_only=True)) / (2 * np.pi)
    f_t = np.sqrt(sla.eigh(t.stick.K, t.stick.M, eigvals_only=True)) / (2 * np.pi)
    # modal truncation of the undamped problem keeps those modes exactly, up to the round-off of
    # eigh on matrices spanning ~12 decades of stiffness (observed 3e-9)
    assert f_t == pytest.approx(f_full[f_full < 400.0], rel=1e-7)


def test_slip_linearisation_is_the_derivative_of_the_friction_force(spec_calibrated):
    # eq. (2.9): C_slip - C_free and K_slip - K_free must equal -dQ/dz' and -dQ/dz of the nonlinear pad
    # friction force Q = -sum mu(|v|) N(z, z') v/|v| . [w; r], v = (v0 + w z', r z'); checked by central
    # finite differences at a slip speed on the falling branch of eq. (5.2) (mu' != 0)
    m = compile_rig(spec_calibrated, {"friction.slip_speed": "1.0 mm/s"})
    v0 = 1.0e-3
    law = m.friction_law

    def Q(z, zd):
        out = np.zeros_like(z)
        for c in m.contacts:
            vw, vr = v0 + c.w @ zd, c.r @ zd
            speed = np.hypot(vw, vr)
            N = c.normal_force + c.k_n * (c.g @ z) + c.c_n * (c.g @ zd)
            out -= float(law.mu(speed)) * N * (vw * c.w + vr * c.r) / speed
        return out

    rng = np.random.default_rng(3)
    n = m.free.n
    zero = np.zeros(n)
    for _ in range(3):
        d = rng.standard_normal(n)
        hv = 1e-9 / np.linalg.norm(d)          # m/s scale well inside the smooth branch
        hz = 1e-9 / np.linalg.norm(d)
        dC = -(Q(zero, hv * d) - Q(zero, -hv * d)) / (2 * hv)
        dK = -(Q(hz * d, zero) - Q(-hz * d, zero)) / (2 * hz)
        assert dC == pytest.approx((m.slip.C - m.free.C) @ d, rel=1e-5, abs=1e-6 * np.abs(dC).max())
        assert dK == pytest.approx((m.slip.K - m.free.K) @ d, rel=1e-5, abs=1e-6 * np.abs(dK).max())
