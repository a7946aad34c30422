"""Closed-form LTI phases: flow, Frechet derivative and the root certificate against independent truths."""
import numpy as np
import pytest
import scipy.linalg as sla
from threadpoolctl import threadpool_limits

from core.errors import EvaluationFailure
from model.solve.lti_phase import LTIPhase


@pytest.fixture(autouse=True)
def _one_thread():
    with threadpool_limits(1):
        yield


def _oscillators(m=4, seed=1, damping=0.1):
    rng = np.random.default_rng(seed)
    K = rng.normal(size=(m, m))
    K = K @ K.T + m * np.eye(m)
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-K, -damping * np.eye(m)]])
    B = np.zeros((2 * m, 3))
    B[m:] = rng.normal(size=(m, 3))
    N = np.zeros((3, 3))
    N[2, 1] = 1.0            # u = [constant, 1, t]
    return A, B, N, rng


def test_closed_form_equals_the_matrix_exponential_of_the_augmented_system():
    # truth: scipy's expm of Z = [[A, B], [0, N]] (scaling and squaring, independent of the eigenbasis)
    A, B, N, rng = _oscillators()
    ph = LTIPhase(A, B, N)
    Z = ph.generator()
    z0 = np.r_[rng.normal(size=A.shape[0]), 0.3, 1.0, 0.7]
    for tau in (0.0, 0.01, 0.5, 3.0):
        ref = sla.expm(Z * tau) @ z0
        # 1e-13 absolute on O(1) states: eigenvector condition ~10 here times eps, times the growth in tau
        np.testing.assert_allclose(ph.states(z0, np.array([tau]))[0], ref, rtol=0, atol=1e-13)
        np.testing.assert_allclose(ph.transition(tau) @ z0, ref, rtol=0, atol=1e-13)


def test_flow_derivative_equals_van_loans_block_exponential():
    # truth: expm([[Z, dZ], [0, Z]] tau) holds the Frechet derivative of exp(Z tau) in its upper right block
    A, B, N, rng = _oscillators(seed=2)
    ph = LTIPhase(A, B, N)
    Z = ph.generator()
    m = A.shape[0] // 2
    dA = np.zeros_like(A)
    dA[m:] = rng.normal(size=(m, 2 * m))
    dB = rng.normal(size=B.shape)
    dZ = np.zeros_like(Z)
    dZ[:2 * m, :2 * m], dZ[:2 * m, 2 * m:] = dA, dB
    z0 = np.r_[rng.normal(size=2 * m), -0.2, 1.0, 0.4]
    tau = 0.7
    n = Z.shape[0]
    big = sla.expm(np.block([[Z * tau, dZ * tau], [np.zeros_like(Z), Z * tau]]))
    ref = (big[:n, n:] @ z0)[:2 * m]
    np.testing.assert_allclose(ph.flow_derivative(dA, dB, tau, z0), ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def _ring(c):
    """h(tau) = cos(w tau) + c, w = 2 pi 1 kHz: the closed form of an undamped oscillator plus a constant."""
    w = 2 * np.pi * 1000.0
    ph = LTIPhase(np.array([[0.0, -w], [w, 0.0]]), np.zeros((2, 1)), np.zeros((1, 1)))
    return ph, ph.amplitudes(ph.rows(np.array([[1.0, 0.0, c]])), np.array([1.0, 0.0, 1.0])), w


def test_a_shallow_crossing_between_samples_is_found():
    # the ring's trough dips below zero by 1e-9 for ~14 ns, between samples 70 us apart, where no sample
    # sees it. Truth: the first root arccos(-c) / w (closed form).
    c = 1.0 - 1e-9
    ph, a, w = _ring(c)
    taus = np.arange(0.0, 3e-3, 7e-5)
    assert not np.any(ph.values(a, taus)[0] <= 0)
    tau, k = ph.first_root(a, taus, np.zeros(1))
    assert k == 0
    # 1e-11 s: the root is located to 1e-14 s, the round-off floor of the closed form (1e-13 of its terms)
    # moves it by ~1e-12 s on this shallow slope (h' = 0.28 /s at the root)
    assert tau == pytest.approx(np.arccos(-c) / w, abs=1e-11)


def test_no_crossing_is_reported_when_the_trough_stays_above_zero():
    # the same ring with its minimum at +1e-9: certified root-free by bisection, not skipped as unresolved
    ph, a, _ = _ring(1.0 + 1e-9)
    assert ph.first_root(a, np.arange(0.0, 3e-3, 7e-5), np.zeros(1)) is None
    assert ph.unresolved == 0


def test_a_start_on_the_boundary_leaving_it_is_not_an_event():
    # h(0) = 0 with h'(0) > 0 (e.g. the slip velocity right after a rigid break-away): no root at tau = 0
    w = 2 * np.pi * 50.0
    ph = LTIPhase(np.array([[0.0, 1.0], [-w * w, -1.0]]), np.zeros((2, 1)), np.zeros((1, 1)))
    a0 = ph.amplitudes(ph.rows(np.array([[1.0, 0.0, 0.0]])), np.array([0.0, 1.0, 1.0]))  # h = x: 0 and rising
    tau, k = ph.first_root(a0, np.linspace(0.0, 0.02, 101), np.zeros(1))
    # closed form x = exp(-t/2) sin(w_d t) / w_d: the next zero is half a damped period later
    assert tau == pytest.approx(np.pi / np.sqrt(w * w - 0.25), rel=1e-9)


def test_a_singular_phase_is_refused():
    # a free rigid-body motion (x'' = 0): no particular solution of the ramp form, the closed form refuses it
    with pytest.raises(EvaluationFailure, match="singular"):
        LTIPhase(np.array([[0.0, 1.0], [0.0, -1.0]]), np.zeros((2, 1)), np.zeros((1, 1)))
