"""Known-truth checks of the 3-DOF calibration adapter."""
import math

import casadi
import numpy as np
import pytest

from calib.models import build_model
from calib.models.three_dof import quadratic_eigenvalues, stick_closed_form
from core.errors import EvaluationFailure, InputError


@pytest.fixture(scope="module")
def model():
    return build_model("3dof")


def test_slip_brake_frequency_matches_octave_reference(model):
    # Octave reference run (shared/reference/thesis_appendix_b_octave/octave_summary.txt):
    # m3_osc_freq_window_hz = 88.1027 (m3 ringing after run-away, read from the time history);
    # sqrt(k3/m3)/2pi is the undamped value; 0.01 % covers the 4-digit period estimate.
    assert model.evaluate({})["slip_brake_frequency"] == pytest.approx(88.1027, rel=1e-4)


def test_peak_friction_force_matches_octave_reference(model):
    # octave_summary.txt: max_Ff_N = 3435.10 (max of mu(v_rel) N over the run, N = 7200 N);
    # the run passes through the curve's peak, so its max equals N * peak to the printed digits.
    assert model.evaluate({})["peak_friction_force"] == pytest.approx(3435.10, abs=0.01)


def test_stick_closed_form_equals_generalized_eigenproblem(model):
    # closed form of det(K - lam M) = 0 for the 2-DOF stick state vs scipy.linalg.eigh (round-off only)
    f = model.evaluate({"k1": 2e6, "c3": 80.0})
    p = model.base
    (f1, f2), (z1, z2) = stick_closed_form(p.m1, p.m2 + p.m3, 2e6, p.k3, p.c1, 80.0, math.sqrt)
    assert (f["stick_mode_1_frequency"], f["stick_mode_2_frequency"]) == pytest.approx((f1, f2), rel=1e-12)
    assert (f["stick_mode_1_damping_ratio"], f["stick_mode_2_damping_ratio"]) == pytest.approx((z1, z2), rel=1e-9)


def test_symbolic_features_equal_numeric(model):
    values = {"k1": 3.1e6, "m3": 12.0, "c1": 200.0}
    sym = {k: float(casadi.evalf(v)) for k, v in model.symbolic_features(values).items()}
    num = model.evaluate(values)
    for name, v in sym.items():
        assert v == pytest.approx(num[name], rel=1e-10), name


def test_quadratic_eigenvalues_single_dof_closed_form():
    # m s^2 + c s + k = 0  ->  s = -c/2m +- i sqrt(k/m - c^2/4m^2)  (eq. 4.2 of the thesis)
    m, c, k = 2.0, 3.0, 800.0
    s, _ = quadratic_eigenvalues(np.array([[m]]), np.array([[c]]), np.array([[k]]))
    expected = -c / (2 * m) + 1j * math.sqrt(k / m - c * c / (4 * m * m))
    assert s[np.argmax(s.imag)] == pytest.approx(expected, rel=1e-12)


def test_slip_brake_damping_without_friction_slope_is_viscous(model):
    # with mag = 0 the friction slope vanishes: zeta = c3 / (2 sqrt(k3 m3)) exactly (decoupled m3 mode)
    p = model.base
    z = model.evaluate({"friction.mag": 0.0})["slip_brake_damping_ratio"]
    assert z == pytest.approx(p.c3 / (2 * math.sqrt(p.k3 * p.m3)), rel=1e-9)


def test_negative_friction_slope_destabilizes(model):
    # the falling branch of the thesis law at 2 mm/s gives negative damping (eq. 2.9): zeta < 0
    assert model.evaluate({})["slip_brake_damping_ratio"] < 0


def test_unphysical_values_are_an_evaluation_failure(model):
    with pytest.raises(EvaluationFailure, match="masses and stiffnesses must be > 0"):
        model.evaluate({"k1": -1.0})


def test_damping_ratio_depends_on_reference_speed():
    # measured values in the module docstring: the feature is defined at its reference speed
    slow = build_model("3dof", options={"reference_sliding_speed": "0.1 mm/s"}).evaluate({})
    assert slow["slip_brake_damping_ratio"] > 0


def test_unknown_option_and_parameter_set():
    with pytest.raises(InputError, match="the 3dof model knows"):
        build_model("3dof", options={"speed": "1 m/s"})
    with pytest.raises(InputError, match="the 3dof model has"):
        build_model("3dof", "rig")


def test_unknown_model_is_named():
    # "rig" is registered now (calib/models/rig.py); an unregistered name lists the registry
    with pytest.raises(InputError, match=r"model 'rig2'.*must be one of \['3dof', 'rig'\]"):
        build_model("rig2")


def test_mode_shapes_agree_with_features(model):
    values = {"k1": 2.2e6, "m3": 11.0}
    f = model.evaluate(values)
    shapes = model.mode_shapes(values)
    assert shapes["stick"][0] == pytest.approx([f["stick_mode_1_frequency"], f["stick_mode_2_frequency"]], rel=1e-12)
    # slip: drivetrain (x1 against x2, x3 still) and brake (x3 alone) modes, ascending
    freqs, phi, _ = shapes["slip"]
    assert sorted(freqs) == pytest.approx(sorted([f["slip_drivetrain_frequency"], f["slip_brake_frequency"]]), rel=1e-12)
    brake = int(np.argmin(np.abs(freqs - f["slip_brake_frequency"])))
    assert phi[:, brake] == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)


def test_breakaway_time_matches_octave_reference():
    pytest.importorskip("model.solve.regularized")
    m = build_model("3dof", options={"time_domain": True})
    # octave_summary.txt: breakaway_t = 0.138521 s (first |v_rel| > 1 mm/s, ode15s at RelTol 1e-7);
    # tolerance 2 output steps of the 0.1 ms grid the event is read from
    assert m.evaluate({})["breakaway_time"] == pytest.approx(0.138521, abs=2e-4)


def test_time_domain_option_is_checked():
    with pytest.raises(InputError, match="must be true or false"):
        build_model("3dof", options={"time_domain": "yes"})
