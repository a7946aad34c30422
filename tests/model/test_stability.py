"""Known-truth tests of model.stability: closed forms, finite differences, and the SDOF criterion."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, linear_sum_assignment

from core.errors import InputError
from model.friction import ExponentialLaw, LuGreLaw, SwitchLaw
from model.reference import THESIS_3DOF_FRICTION, SdofParameters, ThreeDofParameters, sdof_system, three_dof_system
from model.stability import (
    bifurcation_map,
    linearize_sliding,
    negative_damping_criterion,
    quadratic_eigenvalues,
    real_part_crossings,
    sliding_eigenvalues,
)

# Thesis section 2.2.1 Case A: m = 2 kg, k = 10 kN/m, N = 10 kN, law (mag 0.4, fr 1.25, alfa 50, beta 1000, epsi 100).
CASE_A = ExponentialLaw(mag=0.4, fr=1.25, alfa=50.0, beta=1000.0, epsi=100.0)
M_SDOF, K_SDOF, N_SDOF = 2.0, 1.0e4, 1.0e4


def sdof_with_damping(gamma: float):
    """Mass on belt of eq. (2.6) plus a viscous damper gamma (N s/m) to ground."""
    return dataclasses.replace(sdof_system(SdofParameters(m=M_SDOF, k=K_SDOF, N=N_SDOF)), C=np.array([[gamma]]))


def residual(M, C, K, lam, x):
    """Backward error of an eigenpair of the quadratic problem (dimensionless)."""
    r = np.linalg.norm((lam ** 2 * M + lam * C + K) @ x)
    return r / ((abs(lam) ** 2 * np.linalg.norm(M, 2) + abs(lam) * np.linalg.norm(C, 2) + np.linalg.norm(K, 2))
                * np.linalg.norm(x))


@pytest.mark.parametrize("seed", range(5))
def test_proportionally_damped_2dof_matches_closed_form(seed):
    rng = np.random.default_rng(seed)
    m1, m2 = rng.uniform(0.5, 5.0, 2)
    k1, k2 = rng.uniform(1e3, 1e5, 2)
    M = np.diag([m1, m2])
    K = np.array([[k1 + k2, -k2], [-k2, k2]])
    # det(K - w^2 M) = 0: m1 m2 w^4 - (m1 k2 + m2 (k1 + k2)) w^2 + k1 k2 = 0, solved in closed form.
    b = m1 * k2 + m2 * (k1 + k2)
    disc = math.sqrt(b * b - 4 * m1 * m2 * k1 * k2)
    omegas = np.sqrt([(b - disc) / (2 * m1 * m2), (b + disc) / (2 * m1 * m2)])
    # Rayleigh damping C = a M + b K decouples the modes: zeta_i = a / (2 w_i) + b_k w_i / 2 (kept < 1).
    a, bk = 0.05 * omegas[0], 0.2 / omegas[1]
    C = a * M + bk * K
    zeta = a / (2 * omegas) + bk * omegas / 2
    expected = np.concatenate([-zeta * omegas + s * 1j * omegas * np.sqrt(1 - zeta ** 2) for s in (-1, 1)])
    modes = quadratic_eigenvalues(M, C, K)
    # Sorted by frequency, then real part, then imaginary part: pairs (-i, +i) of mode 1, then mode 2.
    expected = expected[[0, 2, 1, 3]]
    # QZ is backward stable and this problem is well conditioned: 1e-10 relative to the largest |lambda|.
    np.testing.assert_allclose(modes.eigenvalues, expected, rtol=0, atol=1e-10 * omegas[1])
    np.testing.assert_allclose(modes.frequency_hz, np.repeat(omegas * np.sqrt(1 - zeta ** 2) / (2 * np.pi), 2),
                               rtol=1e-10)
    np.testing.assert_allclose(modes.damping_ratio, np.repeat(zeta, 2), rtol=1e-9)
    for j in range(4):
        x = modes.eigenvectors[:, j]
        assert residual(M, C, K, modes.eigenvalues[j], x) < 1e-13
        # Proportional damping keeps the undamped (real) mode shape: x2/x1 = (k1 + k2 - w^2 m1) / k2.
        w = omegas[j // 2]
        np.testing.assert_allclose(x[1] / x[0], (k1 + k2 - w ** 2 * m1) / k2, rtol=1e-9)


def test_linearized_damping_equals_finite_difference_jacobian():
    """C_eff - C must equal -d(-w F)/dx' with F = mu(w.x' + v_s) N (central differences)."""
    system = three_dof_system(ThreeDofParameters())
    law = THESIS_3DOF_FRICTION
    for v_rel0 in (2e-4, 1e-3, 3e-3, -1e-3):  # falling branch (5e-5 .. 5e-3 m/s) and the mirrored one
        lin = linearize_sliding(system, law, v_rel0)
        v0 = np.array([0.3, 0.3 + v_rel0, 0.3])  # w = [0, 1, -1]: v_rel = v2 - v3 = v_rel0
        assert system.relative_velocity(0.0, v0) == pytest.approx(v_rel0, rel=1e-12)

        def generalized_friction(v):
            return -system.w * float(law.mu(system.relative_velocity(0.0, v))) * system.normal_force

        # The law's fastest scale is 1/(beta*epsi) = 1e-5 m/s: h = 1e-9 m/s gives truncation ~(h/1e-5)^2 =
        # 1e-8 relative; round-off of the difference quotient is ~eps*|F|/h (F ~ 0.48*7200 N).
        h = 1e-9
        jac = np.column_stack([(generalized_friction(v0 + h * e) - generalized_friction(v0 - h * e)) / (2 * h)
                               for e in np.eye(3)])
        scale = np.abs(lin.friction_damping).max()
        assert scale > 1.0  # the slope is really nonzero here, so the comparison can fail
        roundoff = 10 * np.finfo(float).eps * 0.48 * system.normal_force / h
        np.testing.assert_allclose(lin.C_eff - system.C, -jac, rtol=0, atol=1e-6 * scale + roundoff)


def test_sdof_criterion_agrees_with_eigenvalue_sign_over_gamma_and_speed():
    gammas = np.linspace(-4e4, 4e4, 41) + 13.0  # offset so no sample sits exactly on c_eff = 0
    speeds = np.geomspace(1e-5, 1e-1, 29)       # through the rise (< 4.8e-5 m/s), the fall and the flat part
    verdicts = set()
    for gamma in gammas:
        system = sdof_with_damping(gamma)
        for v in speeds:
            crit = negative_damping_criterion(gamma, CASE_A, v, N_SDOF)
            modes = sliding_eigenvalues(system, CASE_A, v)
            assert crit.unstable == (modes.max_real_part > 0), (gamma, v)
            assert crit.effective_damping == pytest.approx(gamma + N_SDOF * float(CASE_A.dmu_dv(v)), rel=1e-12)
            # trace of the companion matrix: sum of both eigenvalues = -c_eff / m (exact identity).
            assert modes.eigenvalues.real.sum() == pytest.approx(-crit.effective_damping / M_SDOF, rel=1e-9, abs=1e-9)
            verdicts.add(crit.unstable)
    assert verdicts == {True, False}


def test_printed_eq_2_5_sign_contradicts_the_eigenvalues():
    """Undamped mass on a falling curve: eigenvalues are unstable; the printed 'gamma - mu' N' is > 0."""
    v = 1e-3  # on the falling branch of Case A (peak at 4.8e-5 m/s)
    crit = negative_damping_criterion(0.0, CASE_A, v, N_SDOF)
    modes = sliding_eigenvalues(sdof_with_damping(0.0), CASE_A, v)
    printed = 0.0 - crit.dmu_dv_rel * N_SDOF
    assert crit.dmu_dv_rel < 0 and modes.max_real_part > 0 and crit.unstable
    assert printed > 0  # printed form, slope w.r.t. v_rel, would call this stable


def test_three_dof_rigid_body_modes_without_friction_slope_match_closed_form():
    p = ThreeDofParameters()
    system = three_dof_system(p)
    modes = quadratic_eigenvalues(system.M, system.C, system.K)
    # K and C are singular along x1 = x2 (free drivetrain): a defective double zero eigenvalue.
    assert modes.rigid_body.sum() == 2 and not modes.infinite.any()
    # Without friction slope the rest decouples: relative m1-m2 mode (reduced mass) and m3 on k3, c3.
    mu_red = p.m1 * p.m2 / (p.m1 + p.m2)
    expected = np.concatenate([np.roots([mu_red, p.c1, p.k1]), np.roots([p.m3, p.c3, p.k3])])
    got = modes.eigenvalues[~modes.rigid_body]
    by_imag = lambda z: np.array(sorted(z, key=lambda e: e.imag))  # noqa: E731  (imag parts are distinct)
    np.testing.assert_allclose(by_imag(got), by_imag(expected), rtol=1e-10)


def test_three_dof_with_friction_slope_has_one_zero_eigenvalue_along_the_rigid_mode():
    system = three_dof_system(ThreeDofParameters())
    modes = sliding_eigenvalues(system, THESIS_3DOF_FRICTION, 1e-3)
    assert modes.rigid_body.sum() == 1
    x = modes.eigenvectors[:, modes.rigid_body][:, 0]
    np.testing.assert_allclose(x, np.array([1.0, 1.0, 0.0]) / math.sqrt(2), atol=1e-9)  # null vector of K
    lin = linearize_sliding(system, THESIS_3DOF_FRICTION, 1e-3)
    for lam, vec in zip(modes.eigenvalues, modes.eigenvectors.T):
        assert residual(lin.M, lin.C_eff, lin.K, lam, vec) < 1e-12


def test_singular_mass_gives_infinite_eigenvalues_and_static_condensation():
    m, k1, k2, k3 = 3.0, 2e4, 1e4, 5e3
    M = np.diag([m, 0.0])  # second coordinate massless
    K = np.array([[k1 + k2, -k2], [-k2, k2 + k3]])
    modes = quadratic_eigenvalues(M, np.zeros((2, 2)), K)
    assert modes.infinite.tolist() == [False, False, True, True]
    # Static condensation of the massless coordinate: k_eff = k1 + k2 - k2^2 / (k2 + k3).
    omega = math.sqrt((k1 + k2 - k2 ** 2 / (k2 + k3)) / m)
    np.testing.assert_allclose(modes.finite_eigenvalues, [-1j * omega, 1j * omega], rtol=0, atol=1e-9 * omega)


def test_singular_pencil_is_rejected():
    M, C, K = np.diag([1.0, 0.0]), np.zeros((2, 2)), np.diag([1.0, 0.0])
    with pytest.raises(InputError, match=r"is singular \(some coordinate has no mass, damping or stiffness\)"):
        quadratic_eigenvalues(M, C, K)


def test_bifurcation_over_damping_finds_the_closed_form_crossing():
    v0 = 1e-3
    gamma_star = -N_SDOF * float(CASE_A.dmu_dv(v0))  # c_eff = 0 there
    gammas = gamma_star + np.linspace(-100.0, 100.0, 8)  # no sample on gamma_star; |c_eff| < 2 sqrt(mk) = 283
    bmap = bifurcation_map(sdof_with_damping, CASE_A, gammas, v0, parameter_name="gamma")
    assert len(bmap.crossings) == 1
    c = bmap.crossings[0]
    # Re lambda = -c_eff / 2m is linear in gamma, so linear interpolation is exact up to rounding.
    assert c.parameter == pytest.approx(gamma_star, rel=1e-9)
    assert (c.kind, c.direction) == ("hopf", "stabilizing")
    # Im is omega sqrt(1 - zeta^2), interpolated linearly between zeta = +-0.05: error < omega * zeta^2 / 2.
    assert c.frequency_hz == pytest.approx(math.sqrt(K_SDOF / M_SDOF) / (2 * math.pi), rel=2e-3)
    np.testing.assert_allclose(bmap.real_part.max(axis=1),
                               -(gammas - gamma_star) / (2 * M_SDOF), rtol=1e-9, atol=1e-9)


def test_bifurcation_over_sliding_speed_finds_both_closed_form_crossings():
    gamma = 100.0
    speeds = np.geomspace(1e-5, 1e-2, 120)
    build = lambda v: sdof_with_damping(gamma)  # noqa: E731
    excess = lambda v: gamma + N_SDOF * float(CASE_A.dmu_dv(v))  # noqa: E731  (c_eff, N s/m)
    v_peak = CASE_A.peak()[0]
    rising = brentq(excess, v_peak, 1e-4, xtol=1e-18)  # c_eff = 0 just past the peak (mu' = 0) ...
    falling = brentq(excess, 1e-3, 1e-2, xtol=1e-18)   # ... and where the fall flattens out
    bmap = bifurcation_map(build, CASE_A, speeds, lambda v: v, parameter_name="v_rel0")
    # Unstable (c_eff < 0) between the two roots, stable outside; both are Hopf (c_eff = 0 gives +-i w).
    assert [(c.kind, c.direction) for c in bmap.crossings] == [("hopf", "destabilizing"), ("hopf", "stabilizing")]
    for c, truth in zip(bmap.crossings, (rising, falling)):
        # bisection to 1e-13 relative on the sign of Re = -c_eff/2m; brentq on c_eff itself: 1e-8 covers
        # the rounding of c_eff near its root (the slope there is up to 1e11 N s/m per m/s).
        assert c.parameter == pytest.approx(truth, rel=1e-8)
        assert c.frequency_hz == pytest.approx(math.sqrt(K_SDOF / M_SDOF) / (2 * math.pi), rel=1e-6)
    # Unrefined: the step across the rising root jumps from overdamped-stable to overdamped-unstable,
    # so on the grid alone the pair looks like two real crossings, each inside the bracketing step.
    coarse = bifurcation_map(build, CASE_A, speeds, lambda v: v, refine=False)
    near_rise = [c for c in coarse.crossings if c.parameter < 1e-4]
    assert [c.kind for c in near_rise] == ["real", "real"]
    step = speeds[1] / speeds[0]
    assert all(rising / step < c.parameter < rising * step for c in near_rise)


def test_crossings_of_a_real_eigenvalue_and_exact_zero_samples():
    p = np.array([0.0, 1.0, 2.0, 3.0])
    lam = np.array([[-1.0 + 0j], [0.0 + 0j], [1.0 + 0j], [2.0 + 0j]])
    (c,) = real_part_crossings(p, lam)
    assert (c.parameter, c.kind, c.direction) == (1.0, "real", "destabilizing")


def test_bad_sweeps_and_laws_are_rejected_with_one_clear_message():
    build = lambda g: sdof_with_damping(g)  # noqa: E731
    with pytest.raises(InputError, match="parameter values of 'gamma': must be strictly monotonic"):
        bifurcation_map(build, CASE_A, [1.0, 3.0, 2.0], 1e-3, parameter_name="gamma")
    with pytest.raises(InputError, match=r"v_rel0: must be != 0 for the switch law"):
        linearize_sliding(sdof_system(), SwitchLaw(), 0.0)
    with pytest.raises(InputError, match="friction law LuGreLaw: is path dependent"):
        linearize_sliding(sdof_system(), LuGreLaw(), 1e-3)
    with pytest.raises(InputError, match="normal_force: must be a finite force > 0 N, got -1.0"):
        negative_damping_criterion(0.0, CASE_A, 1e-3, -1.0)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 5), seed=st.integers(0, 2 ** 32 - 1))
def test_quadratic_eigenvalues_equal_the_state_matrix_eigenvalues(n, seed):
    """Synthetic truth: for invertible M the QEP is the standard problem of A = [[0, I], [-M^-1 K, -M^-1 C]]."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    M = a @ a.T + n * np.eye(n)                      # SPD mass
    C = rng.normal(size=(n, n)) * 5.0                # any damping (non-symmetric: friction makes it so)
    b = rng.normal(size=(n, n))
    K = (b @ b.T + 0.1 * np.eye(n)) * 1e3            # SPD stiffness
    modes = quadratic_eigenvalues(M, C, K)
    minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ K, -minv @ C]])
    reference = np.linalg.eigvals(A)
    scale = np.abs(reference).max()
    # pair the two sets one-to-one (min-cost assignment); both solvers are backward stable and these
    # random problems are moderately conditioned: 1e-8 of the spectral radius.
    distance = np.abs(modes.eigenvalues[:, None] - reference[None, :])
    rows, cols = linear_sum_assignment(distance)
    assert len(rows) == 2 * n and distance[rows, cols].max() < 1e-8 * scale
    assert not modes.infinite.any() and not modes.rigid_body.any()
    for lam, x in zip(modes.eigenvalues, modes.eigenvectors.T):
        assert residual(M, C, K, lam, x) < 1e-12


def test_thesis_sdof_sliding_at_belt_speed_is_marginal():
    """Section 2.2.1: v = 1 m/s lies where the Case A law is flat (mu' underflows), so the undamped
    linearization is a pure +-i sqrt(k/m) pair: stick-slip there is not a linear instability."""
    crit = negative_damping_criterion(0.0, CASE_A, 1.0, N_SDOF)
    assert crit.marginal and not crit.unstable
    modes = sliding_eigenvalues(sdof_with_damping(0.0), CASE_A, 1.0)
    np.testing.assert_allclose(modes.eigenvalues, [-1j * math.sqrt(K_SDOF / M_SDOF), 1j * math.sqrt(K_SDOF / M_SDOF)],
                               rtol=1e-12)
