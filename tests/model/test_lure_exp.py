"""Exponential collocation for Lur'e systems (model/solve/lure_exp.py, its C kernel): the compiled eq. 5.2
against laws.py, the phi-functions against their closed forms, the linear part against the matrix
exponential, and a mass on a belt with eq. 5.2 against an independent scipy Radau solve."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from core.errors import EvaluationFailure
from model.friction import AdamsStepLaw
from model.solve import lure_exp
from model.solve.lure_exp import LureSolver, LureSystem, phi_functions

LAW = AdamsStepLaw()   # eq. 5.2 as the rig file gives it: mu_s 0.34, mu_d 0.26, v_s 0.06 mm/s, v_d 1.8 mm/s


def _c_law(law, v):
    lib = lure_exp.kernel()
    p = np.array([law.mu_s, law.mu_d, law.v_s, law.v_d])
    mu, dmu = ctypes.c_double(), ctypes.c_double()
    lib.adams_mu(p.ctypes.data, float(v), ctypes.byref(mu), ctypes.byref(dmu))
    return mu.value, dmu.value


def test_compiled_eq_5_2_is_laws_py_on_every_branch():
    # source: model/friction/laws.py (AdamsStepLaw, the numpy/casadi law every other path uses); the same
    # arithmetic in C, so only the operation order may differ: 1e-14 relative
    v_s, v_d = LAW.v_s, LAW.v_d
    v = np.concatenate([np.linspace(-3 * v_d, 3 * v_d, 2001), [0.0, v_s, -v_s, v_d, -v_d, 0.5 * v_s, 1e-12]])
    for x in v:
        mu, dmu = _c_law(LAW, x)
        assert mu == pytest.approx(float(LAW.mu(x)), rel=1e-14, abs=1e-16)
        assert dmu == pytest.approx(float(LAW.dmu_dv(x)), rel=1e-14, abs=1e-12)


def test_phi_functions_match_their_closed_forms():
    # source: phi_1 = (e^w - 1)/w, phi_2 = (e^w - 1 - w)/w^2, phi_3 = (e^w - 1 - w - w^2/2)/w^3, evaluated in
    # extended precision (numpy longdouble is not portable, so mpmath-free: the series at |w| < 1e-3 where
    # the closed forms cancel is checked against its first terms instead); 1e-13 relative
    w = np.array([-1e5, -300.0 + 4e4j, -2.0 + 3.0j, -0.9, 0.5j, 1.5, -40.0 + 0.1j])
    ph = phi_functions(w, 3)
    e = np.exp(w)
    np.testing.assert_allclose(ph[1], (e - 1) / w, rtol=1e-13)
    np.testing.assert_allclose(ph[2], (e - 1 - w) / w ** 2, rtol=1e-12)
    np.testing.assert_allclose(ph[3], (e - 1 - w - w ** 2 / 2) / w ** 3, rtol=1e-11)
    tiny = np.array([1e-6, -2e-5 + 1e-5j])
    small = phi_functions(tiny, 3)
    np.testing.assert_allclose(small[1], 1 + tiny / 2 + tiny ** 2 / 6, rtol=1e-15)
    np.testing.assert_allclose(small[3], 1 / 6 + tiny / 24 + tiny ** 2 / 120, rtol=1e-15)


def _oscillators():
    """Two coupled lightly damped oscillators (1 kg, 30 and 900 Hz, 0.5 % damping), a constant and a ramp
    force: linear, so the closed form is the matrix exponential."""
    K = np.array([[(2 * np.pi * 30) ** 2 + 1e5, -1e5], [-1e5, (2 * np.pi * 900) ** 2 + 1e5]])
    w = np.sqrt(np.diag(K))
    C = np.diag(2 * 0.005 * w)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -C]])
    b0, b1 = np.array([0, 0, 3.0, -1.0]), np.array([0, 0, 50.0, 20.0])
    return A, b0, b1


def test_linear_part_is_the_matrix_exponential():
    # synthetic truth: x(t) = e^{At} x0 + int_0^t e^{A(t-s)} (b0 + b1 s) ds, by expm of the augmented
    # matrix [[A, b1, b0], [0, 0, 1], [0, 0, 0]] on [x, t, 1] (Van Loan); the friction and slack inputs are zero (N = 0,
    # taut wire). Tolerance 1e-9 of the state's range: the modal basis's condition times round-off.
    A, b0, b1 = _oscillators()
    B = np.zeros((4, 2))
    B[3, 1] = 1.0
    C = np.array([[0.0, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 0]])
    system = LureSystem(A=A, b0=b0, b1=b1, B=B, C=C, d0=np.array([1.0, 0, 0]), d1=np.zeros(3), law=np.array(
        [LAW.mu_s, LAW.mu_d, LAW.v_s, LAW.v_d]))
    dt, n = 1e-3, 201
    x0 = np.array([1e-3, -2e-4, 0.05, 0.3])
    run = LureSolver(system, dt).run(x0, n, 1e-8, 1e-12)
    aug = np.zeros((6, 6))
    aug[:4, :4], aug[:4, 4], aug[:4, 5], aug[4, 5] = A, b1, b0, 1.0
    exact = np.array([(sla.expm(aug * k * dt) @ np.concatenate([x0, [0.0, 1.0]]))[:4] for k in range(n)])
    scale = np.abs(exact).max(axis=0)
    assert np.max(np.abs(run.X - exact) / scale) < 1e-9
    assert run.newton_failures == 0 and np.all(run.U == 0.0)


def _belt(v_belt=0.01, N=100.0, k=1e4, c=2.0, m=1.0):
    """Mass on a belt (the thesis's SDOF, sec. 2): m x'' + c x' + k x = -mu(x' - v_belt) N, eq. 5.2."""
    A = np.array([[0.0, 1.0], [-k / m, -c / m]])
    B = np.array([[0.0, 0.0], [0.0, 1.0 / m]])           # inputs: slack correction (unused), friction
    C = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])   # outputs: "raw wire" 1 N (taut), slip velocity, N
    system = LureSystem(A=A, b0=np.zeros(2), b1=np.zeros(2), B=B, C=C, d0=np.array([1.0, -v_belt, N]),
                        d1=np.zeros(3), law=np.array([LAW.mu_s, LAW.mu_d, LAW.v_s, LAW.v_d]))

    def rhs(t, y):
        return [y[1], (-k * y[0] - c * y[1] - float(LAW.mu(y[1] - v_belt)) * N) / m]

    def jac(t, y):
        return [[0.0, 1.0], [-k / m, (-c - float(LAW.dmu_dv(y[1] - v_belt)) * N) / m]]

    return system, rhs, jac


def _slip_onsets(t, v, v_belt, band=2e-3):
    """Times (s) at which |v - v_belt| rises through ``band`` m/s, linearly interpolated between samples."""
    g = np.abs(v - v_belt) - band
    i = np.flatnonzero((g[:-1] <= 0) & (g[1:] > 0))
    return t[i] + (t[i + 1] - t[i]) * (-g[i]) / (g[i + 1] - g[i])


def test_mass_on_belt_matches_an_independent_radau_run():
    # synthetic truth: the same equations by scipy's Radau (implicit Runge-Kutta, its own error control,
    # the numpy law of laws.py) at rtol 1e-10 (it moves by 3e-9 of the range to rtol 1e-11). 0.75 s =
    # the sticking start and 3 slips of the 16 Hz oscillator at 10 mm/s (onsets 0.343, 0.539, 0.734 s).
    # Measured differences, as fractions of each state's range: 1.3e-8 at rtol 1e-8 / atol 1e-12 (bound
    # 1e-6: a wrong weight or a missed Newton solve is >1e-4), 3.4e-5 at the rig's defaults 1e-6 / 1e-9
    # (bound 3e-4). Slip onsets to 1e-7 s (measured ~1e-9 s; the output interval is 1e-4 s).
    system, rhs, jac = _belt()
    dt, n = 1e-4, 7501
    t = np.arange(n) * dt
    ref = solve_ivp(rhs, (0, t[-1]), [0.0, 0.0], method="Radau", jac=jac, t_eval=t, rtol=1e-10, atol=1e-12)
    assert ref.status == 0
    scale = np.abs(ref.y.T).max(axis=0)
    solver = LureSolver(system, dt)
    tight = solver.run(np.zeros(2), n, 1e-8, 1e-12)
    default = solver.run(np.zeros(2), n, 1e-6, 1e-9)
    assert np.max(np.abs(tight.X - ref.y.T) / scale) < 1e-6
    assert np.max(np.abs(default.X - ref.y.T) / scale) < 3e-4
    a, b = _slip_onsets(t, tight.X[:, 1], 0.01), _slip_onsets(t, ref.y[1], 0.01)
    assert a.size == b.size == 3
    assert np.max(np.abs(a - b)) < 1e-7
    # the kernel's own inputs are the law at its own state: friction = -mu(u) N
    np.testing.assert_allclose(tight.U[:, 1], -LAW.mu(tight.X[:, 1] - 0.01) * 100.0, rtol=1e-12, atol=1e-9)


def test_a_system_without_a_modal_basis_is_refused():
    # a free mass (double eigenvalue 0, one eigenvector): no diagonal form; the message says what to use
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.zeros((2, 2))
    system = LureSystem(A=A, b0=np.zeros(2), b1=np.zeros(2), B=B, C=np.zeros((3, 2)), d0=np.array([1.0, 0, 0]),
                        d1=np.zeros(3), law=np.array([LAW.mu_s, LAW.mu_d, LAW.v_s, LAW.v_d]))
    with pytest.raises(EvaluationFailure, match="no well-conditioned modal basis.*solver='cvodes'"):
        LureSolver(system, 1e-3)


def test_kernel_compiles_into_an_empty_cache_once(tmp_path, monkeypatch):
    # the JIT step a CI machine runs: compiled into the cache directory on first use, then only loaded
    monkeypatch.setenv("CREEPGROAN_CACHE", str(tmp_path))
    lure_exp.kernel.cache_clear()
    try:
        lure_exp.kernel()
        built = sorted(tmp_path.rglob("lure_exp_*.so"))
        assert len(built) == 1
        stamp = built[0].stat().st_mtime_ns
        lure_exp.kernel.cache_clear()
        lure_exp.kernel()
        assert sorted(tmp_path.rglob("lure_exp_*.so")) == built and built[0].stat().st_mtime_ns == stamp
    finally:
        lure_exp.kernel.cache_clear()
