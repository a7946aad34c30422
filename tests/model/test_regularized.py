"""Regularized (smooth-law) integration: the Octave run of Appendix B, convergence to the switch model."""
import math
from pathlib import Path

import numpy as np
import pytest

from core.errors import EvaluationFailure, InputError
from model.friction import ExponentialLaw
from model.reference import (SDOF_CASE_A_FRICTION, THESIS_3DOF_FRICTION, LinearFrictionSystem, sdof_system,
                             three_dof_system)
from model.solve import simulate_regularized
from model.solve.regularized import ERROR_BOUND, _state_space, state_difference

DATA = Path(__file__).parents[1] / "data" / "octave_3dof"


def test_three_dof_matches_octave_over_the_whole_second():
    # Reference: Octave 7.3 ode15s on the thesis's own code (tests/data/octave_3dof/README.md).
    # Tolerances: a run of ours at rtol 1e-12 shows the Octave solution's own integration error is up to
    # 6.3e-7 m (x1, x2), 5.4e-8 m (x3), 2.9e-6 m/s (v1) and 3.5e-5 m/s (v2, v3): each bound below is ~3x
    # that error, so the test fails if our solution drifts beyond what the reference itself can resolve.
    ref = np.loadtxt(DATA / "octave_ref.csv", delimiter=",", skiprows=1)
    trajectory = simulate_regularized(three_dof_system(), THESIS_3DOF_FRICTION, 1.0, t_eval=ref[:, 0])
    assert trajectory.solver == "regularized/cvodes"  # the default path, checked against a 10x tighter run
    assert trajectory.check.passed and trajectory.check.error <= ERROR_BOUND
    got = np.hstack([trajectory.x, trajectory.v])
    bound = np.array([2e-6, 2e-6, 2e-7, 1e-5, 1e-4, 1e-4])
    assert np.all(np.abs(got - ref[:, 1:]).max(axis=0) < bound)
    # what the run shows (octave_summary.txt): three slips during the ramp, then the disc runs away
    slips = [t for t, kind in trajectory.events if kind == "slip"]
    np.testing.assert_allclose(slips, [0.138521, 0.158992, 0.176322], atol=2e-4)  # 1e-4 s output grid
    late = trajectory.t > 0.3
    assert not trajectory.stick[late].any()  # no sustained stick-slip for the printed parameters
    assert trajectory.v_rel[late].min() == pytest.approx(0.783788, rel=1e-3)
    # peak friction 3435.10 N on Octave's 1e-5 s grid = mu_peak * N (0.47710 * 7200); ours is sampled on
    # the 10x coarser stored grid, which can miss the top by up to ~0.1 %
    peak = np.max(trajectory.friction_force)
    assert 3435.10 * (1 - 2e-3) < peak <= THESIS_3DOF_FRICTION.peak()[1] * 7200 + 1e-9


def closed_form_frequency(mu_s, mu_k, m=2.0, k=1e4, N=1e4, v=1.0):
    D, w = (mu_s - mu_k) * N / k, math.sqrt(k / m)
    return 1.0 / (2 * D / v + (2 * math.pi - 2 * math.atan(D * w / v)) / w)


def test_sdof_regularized_converges_to_switch_value():
    # The Case A curve shape scaled in velocity (alfa/beta fixed, eps grows): its peak stays 0.47472
    # (= the static coefficient it implies) and its large-speed value is mag = 0.4, so the like-for-like
    # switch model is Coulomb with mu_s = 0.47472, mu_k = 0.4 (closed form 5.0209 Hz), NOT the text's
    # mu 0.5 -> 0.4 (4.026 Hz). The error must fall with every narrowing and end below 1e-4 relative.
    mu_peak = ExponentialLaw(mag=0.4, fr=1.25, alfa=0.5, beta=10, epsi=1).peak()[1]
    assert mu_peak == pytest.approx(0.47472, abs=1e-5)  # Octave sdof_octave.csv mu_peak 0.474724
    target = closed_form_frequency(mu_peak, 0.4)
    errors = []
    for eps in (10, 100, 1e3, 1e4, 1e5, 1e6):
        law = ExponentialLaw(mag=0.4, fr=1.25, alfa=0.5, beta=10, epsi=eps)
        trajectory = simulate_regularized(sdof_system(), law, 1.2, method="Radau", stick_tolerance=0.5 / eps)
        sticks = np.array([t for t, kind in trajectory.events if kind == "stick"])
        frequency = 1.0 / np.mean(np.diff(sticks[1:]))
        errors.append(abs(frequency - target) / target)
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 1e-4
    assert abs(closed_form_frequency(0.5, 0.4) - target) / target > 0.19  # the wrong comparison is 20 % off


def stick_frequency(trajectory):
    """Hz from the mean interval between stick onsets, the first (end of the initial stick) left out."""
    sticks = np.array([t for t, kind in trajectory.events if kind == "stick"])
    return 1.0 / np.mean(np.diff(sticks[1:]))


NARROW = ExponentialLaw(mag=0.4, fr=1.25, alfa=0.5, beta=10, epsi=1e5)  # the Case A shape at beta*eps = 1e6


def test_default_path_returns_the_converged_frequency_on_a_narrow_regularization():
    # The case: SDOF, beta*eps = 1e6, where the old automatic choice kept LSODA's answer (here, a
    # 2 s run on the default grid: 5.0185 Hz, -4e-4; the issue measured +1.6 % in its run) and Radau gives
    # 5.0206 Hz (source: the measurement). Tolerance 2e-4 Hz: the 5 digits given (+-5e-5 Hz) plus
    # the estimator's grid quantization (stick onsets on the 2e-5 s grid over 6 periods, < 9e-5 Hz);
    # LSODA's old answer is 2.1e-3 Hz off.
    trajectory = simulate_regularized(sdof_system(), NARROW, 2.0, stick_tolerance=0.5 / NARROW.epsi)
    frequency = stick_frequency(trajectory)
    assert frequency == pytest.approx(5.0206, abs=2e-4)
    # and against the switch model's closed form with mu_s = the curve's peak 0.47472 (5.0209 Hz, see
    # test_sdof_regularized_converges_to_switch_value): within 2e-4 relative, the regularization's own
    # offset at this width (6e-5 measured with Radau) plus the quantization above
    target = closed_form_frequency(NARROW.peak()[1], 0.4)
    assert target == pytest.approx(5.0209, abs=1e-4)
    assert abs(frequency - target) / target < 2e-4
    check = trajectory.check
    assert check.passed and check.error <= ERROR_BOUND
    assert len(check.runs) >= 2 and check.compared[1] == len(check.runs) - 1  # the answer is the last, tighter run


def test_check_flags_an_answer_that_changes_with_the_tolerance():
    # Known wrong: LSODA at rtol 1e-7 on the narrow SDOF finishes without complaint, a 10x tighter run
    # lands a stick-slip cycle out of phase (measured difference 0.18 of the velocity range). An explicit
    # method does not escalate; the check must say it failed, with a difference far above the bound.
    trajectory = simulate_regularized(sdof_system(), NARROW, 2.0, method="LSODA", check=True,
                                      stick_tolerance=0.5 / NARROW.epsi)
    check = trajectory.check
    assert not check.passed
    assert check.error > 100 * ERROR_BOUND
    assert [(r.method, r.rtol) for r in check.runs] == [("LSODA", 1e-7), ("LSODA", 1e-8)]
    assert "FAILED" in check.summary()


def test_error_estimate_bounds_the_actual_error():
    # Truth: Radau at rtol 1e-11 (its own runs agree to ~1e-7 of the range at 1e-7/1e-8, so it is exact
    # here to far below the estimate). The estimate is the difference of the looser run of the pair,
    # so the returned, tighter run must be at least as close to the truth, state by state.
    system, law = sdof_system(), SDOF_CASE_A_FRICTION
    trajectory = simulate_regularized(system, law, 1.0)
    truth = simulate_regularized(system, law, 1.0, rtol=1e-11, atol=1e-14, method="Radau")
    actual = state_difference(np.hstack([trajectory.x, trajectory.v]), np.hstack([truth.x, truth.v]), 1e-7, 1e-10)
    assert np.all(actual <= trajectory.check.error_by_coordinate)


def test_explicit_cvodes_reports_its_check_and_scipy_methods_skip_it():
    trajectory = simulate_regularized(three_dof_system(), THESIS_3DOF_FRICTION, 0.2, method="cvodes")
    assert [(r.method, r.rtol) for r in trajectory.check.runs] == [("cvodes", 1e-7), ("cvodes", 1e-8)]
    assert trajectory.n_rhs == sum(r.n_rhs for r in trajectory.check.runs) > 0
    assert simulate_regularized(three_dof_system(), THESIS_3DOF_FRICTION, 0.2, method="LSODA").check is None


def _plain_drive_sdof():
    """The SDOF with a drive written for floats only (float() of a casadi symbol fails)."""
    s = sdof_system()
    return LinearFrictionSystem(M=s.M, C=s.C, K=s.K, w=s.w, normal_force=s.normal_force,
                                force=lambda t: np.array([0.0 * float(t)]),
                                surface_velocity=lambda t: 1.0 + 0.0 * float(t),
                                surface_acceleration=s.surface_acceleration, x0=s.x0, v0=s.v0, dof_names=s.dof_names)


def test_a_drive_casadi_cannot_express_falls_back_to_scipy():
    system = _plain_drive_sdof()
    # float() of a casadi symbol is nan without an error: the expression gets built, and is wrong
    with pytest.raises(InputError, match=r"^integrator 'cvodes': needs a law and a drive that accept casadi symbols, "
                                         r"got 'at t = 0 s the casadi right-hand side is \[1\.0, nan\], the numpy one "
                                         r"\[1\.0, 0\.0\]'; use method='auto' or a scipy method$"):
        simulate_regularized(system, SDOF_CASE_A_FRICTION, 0.3, method="cvodes")
    trajectory = simulate_regularized(system, SDOF_CASE_A_FRICTION, 0.3)
    assert trajectory.check.runs[0].method == "LSODA" and trajectory.check.passed


def test_auto_that_cannot_validate_names_every_run():
    # a bound no pair of runs can meet (below round-off) must end in EvaluationFailure, not an answer
    with pytest.raises(EvaluationFailure, match=r"^no two runs agreed within 1e-15 of the range \(closest pair "
                                               r".*cvodes rtol 1e-07 finished; cvodes rtol 1e-08 finished; "
                                               r"cvodes rtol 1e-09 finished; Radau rtol 1e-07 finished; "
                                               r"Radau rtol 1e-08 finished$"):
        simulate_regularized(sdof_system(), SDOF_CASE_A_FRICTION, 0.1, error_bound=1e-15)


def test_output_grid_outside_the_run_is_named():
    with pytest.raises(InputError, match=r"^t_eval: must increase strictly within \[0, 1\] s, got '0 \.\. 2 s'; "
                                         r"give increasing output times inside the run$"):
        simulate_regularized(sdof_system(), SDOF_CASE_A_FRICTION, 1.0, t_eval=np.linspace(0, 2, 11))


def test_jacobian_is_exact():
    system, law = three_dof_system(), THESIS_3DOF_FRICTION
    rhs, jac, _ = _state_space(system, law)
    y = np.array([1e-4, 2e-4, 1e-5, 0.01, 0.012, 0.002])
    J = jac(0.3, y)
    h = 1e-9
    fd = np.column_stack([(rhs(0.3, y + h * e) - rhs(0.3, y - h * e)) / (2 * h) for e in np.eye(6)])
    np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-3 * np.abs(fd).max())


def test_unknown_method_is_named():
    with pytest.raises(InputError, match="integrator: must be one of"):
        simulate_regularized(sdof_system(), THESIS_3DOF_FRICTION, 1.0, method="Euler")
