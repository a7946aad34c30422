"""Regularized (smooth-law) integration: the Octave run of Appendix B, convergence to the switch model."""
import math
from pathlib import Path

import numpy as np
import pytest

from core.errors import InputError
from model.friction import ExponentialLaw
from model.reference import THESIS_3DOF_FRICTION, sdof_system, three_dof_system
from model.solve import simulate_regularized
from model.solve.regularized import _state_space

DATA = Path(__file__).parents[1] / "data" / "octave_3dof"


def test_three_dof_matches_octave_over_the_whole_second():
    # Reference: Octave 7.3 ode15s on the thesis's own code (tests/data/octave_3dof/README.md).
    # Tolerances: a run of ours at rtol 1e-12 shows the Octave solution's own integration error is up to
    # 6.3e-7 m (x1, x2), 5.4e-8 m (x3), 2.9e-6 m/s (v1) and 3.5e-5 m/s (v2, v3): each bound below is ~3x
    # that error, so the test fails if our solution drifts beyond what the reference itself can resolve.
    ref = np.loadtxt(DATA / "octave_ref.csv", delimiter=",", skiprows=1)
    trajectory = simulate_regularized(three_dof_system(), THESIS_3DOF_FRICTION, 1.0, t_eval=ref[:, 0])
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
