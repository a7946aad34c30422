"""The rig adapter's limit-cycle features and its Jacobian hook (calib/models/rig_orbit.py, rig_jacobian.py).

Cases (thesis-calibrated bushings, separate pads on the rig file's stick springs, 400 Hz cut-off, the
main study's orbit search: 6 s from rest, period 1):

* STABLE, friction.mu_d = 0.3: a stable period-1 orbit, 5.642697 Hz, stick:slip (pad flags) 15, rod
  force up to 1096 N (bench/bench_limit_cycle.py and docs/rig_simulation.md, the same orbit through
  model.rig.orbit.sensitivity.stick_slip_orbit);
* the anchor, mu_d = 0.26: irregular, its period-1 orbit unstable (multiplier -1.59, same sources).
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from calib.models import build_model
from calib.models.rig_jacobian import TrackedEigen
from calib.models.rig_orbit import orbit_point, rate_uncertainty
from calib.problem.objective import parameter_directions
from core.errors import EvaluationFailure, InputError
from model.rig.orbit.limit_cycle import find_limit_cycle

OPTIONS = {"time_domain": True, "friction": "switch", "stick_slip": "limit_cycle"}
STABLE = {"friction.mu_d": 0.3}


@pytest.fixture(scope="module")
def rig():
    return build_model("rig", "thesis-calibrated", OPTIONS)


@pytest.fixture(scope="module")
def stable(rig):
    return {**rig.parameters.nominal(), **STABLE}


def test_options_are_checked():
    with pytest.raises(InputError) as err:
        build_model("rig", "nominal", {"time_domain": True, "stick_slip": "limit_cycle"})
    assert str(err.value) == ('model.options.stick_slip: the limit cycle needs time_domain = true and friction = '
                              '"switch" (the exact path is piecewise linear), got \'limit_cycle\'; add friction = '
                              '"switch", time_domain = true')
    with pytest.raises(InputError, match=r"model.options.max_duration: must be >= the duration"):
        build_model("rig", "nominal", {**OPTIONS, "duration": "6 s", "max_duration": "3 s"})
    with pytest.raises(InputError, match=r"model.options: max_duration and max_period belong to stick_slip"):
        build_model("rig", "nominal", {"max_period": 2})
    with pytest.raises(InputError, match=r"model.options.transient: counts the cycles of one run"):
        build_model("rig", "nominal", {**OPTIONS, "transient": "1 s"})


def test_stable_orbit_gives_the_orbit_frequency_with_no_uncertainty(rig, stable):
    f = rig.evaluate(stable)
    # the same compiled model and reduction as stick_slip_orbit (the adapter's cached structure is
    # bitwise the full compile, tests/calib/test_rig_study.py), Newton residual ~1e-14: the bench's
    # 5.642697 Hz (6 digits printed) to 1e-6
    assert f["stick_slip_frequency"] == pytest.approx(5.642697, rel=1e-6)
    assert f["stick_slip_frequency_uncertainty"] == 0.0 and f["stick_slip_periodic"] == 1.0
    assert f["stick_slip_ratio"] == pytest.approx(15.0, abs=0.01)          # docs table: 15 (pad flags)
    assert f["peak_rod_force"] == pytest.approx(1096.0, abs=1.0)           # docs table: 925..1096 N
    assert f["stick_fraction"] == pytest.approx(15.0 / 16.0, abs=1e-4)


def test_irregular_run_is_its_rate_with_a_standard_error_never_an_orbit_frequency(rig):
    values = rig.parameters.nominal()
    orbit = rig.orbit(values)
    lc = orbit.cycle
    assert lc.status == "irregular" and lc.frequency_hz is None
    assert np.abs(lc.multipliers).max() == pytest.approx(1.59, abs=0.01)   # the anchor's flip (docs)
    f = rig.evaluate(values)
    assert f["stick_slip_periodic"] == 0.0
    assert f["stick_slip_frequency"] == lc.run_frequency_hz                # the run's own mean rate ...
    assert f["stick_slip_frequency"] != pytest.approx(lc.k / lc.period_s, rel=0.01)   # ... not the unstable orbit's
    # standard error of the mean over the judged 2 .. 6 s: 2 x rate x spread / sqrt(n), n = 4 s x rate - 1
    rate, spread = lc.run_frequency_hz, lc.run_period_spread
    expected = 2 * rate * spread / math.sqrt(4 * rate - 1)
    assert f["stick_slip_frequency_uncertainty"] == pytest.approx(expected, rel=1e-12)
    assert f["stick_slip_frequency_uncertainty"] == rate_uncertainty(lc, rig.orbit_search)
    # an irregular run has no orbit to read a stick:slip ratio or a peak force off
    assert "stick_slip_ratio" not in f and "peak_rod_force" not in f


def test_mu_d_above_mu_s_is_a_failed_evaluation(rig):
    with pytest.raises(EvaluationFailure, match=r"invalid parameters: friction parameter 'mu_k': must be in \[0, mu_s"):
        rig.evaluate({**rig.parameters.nominal(), "friction.mu_s": 0.31, "friction.mu_d": 0.32})


def _directions(rig, values, paths):
    space = rig.parameters.subset(paths)
    return {p: d for p, d in parameter_directions(space, space.as_vector(values)).items()}


def test_fss_derivatives_are_the_orbit_s_own(rig, stable):
    # d f_ss / d t against central differences of the orbit itself on the same fixed basis (Newton
    # continued from the orbit), relative step 1e-4: the acceptance is 1e-4 relative (the
    # physics engineer measured 3e-9 .. 8e-8 for the paths of model.rig.orbit.sensitivity)
    directions = _directions(rig, stable, ["friction.mu_d", "contact_law.k", "contact_law.c_max"])
    directions["bushing.B1.k.z"] = {p: stable[p] for p in ("bushing.B1.k.z", "bushing.B2.k.z")}   # the tie
    jac = rig.feature_jacobian(stable, directions, ["stick_slip_frequency"])
    assert jac.methods["stick_slip_frequency"].startswith("exact: implicit function theorem")
    orbit = rig.orbit(stable)
    for name, direction in directions.items():
        h = 1e-4 * min(abs(stable[p] / d) for p, d in direction.items())
        f = []
        for sign in (1, -1):
            c = rig.compiled({**stable, **{p: stable[p] + sign * h * d for p, d in direction.items()}})
            point, _ = orbit_point(c, rig.law(c, "switch"), rig.orbit_search, orbit.basis)
            f.append(find_limit_cycle(point, start=orbit.cycle).frequency_hz)
        fd = (f[0] - f[1]) / (2 * h)
        assert jac.derivatives["stick_slip_frequency"][name] == pytest.approx(fd, rel=1e-4), name


def test_modal_derivatives_by_eigenvalue_perturbation(rig, stable):
    directions = _directions(rig, stable, ["bushing.B3.k.z", "bushing.B4.k.y"])
    jac = rig.feature_jacobian(stable, directions, ["mode_a_frequency", "mode_b_frequency"])
    assert jac.methods["mode_a_frequency"].startswith("exact: eigenvalue perturbation")
    for name in directions:
        # central differences of the tracked modes with a wide step (ln p +-1e-2): the eigen-solve's
        # round-off (~1e-7 relative, measured) would swamp a 1e-4 step; truncation ~h^2 = 1e-4 relative
        h = 1e-2
        side = [rig.tracked_modes({**stable, name: stable[name] * math.exp(s * h)}) for s in (1, -1)]
        for label in "AB":
            fd = (side[0][label].mode.frequency_hz - side[1][label].mode.frequency_hz) / (2 * h)
            assert jac.derivatives[f"mode_{label.lower()}_frequency"][name] == pytest.approx(fd, rel=3e-4, abs=1e-4)


def test_eigenvalue_perturbation_is_the_closed_form():
    # two uncoupled damped oscillators: |lambda| = sqrt(k/m), zeta = c / (2 sqrt(k m)) for each
    m, k, c = np.array([2.0, 1.0]), np.array([800.0, 5000.0]), np.array([0.4, 1.0])
    st = SimpleNamespace(M=np.diag(m), C=np.diag(c), K=np.diag(k), n=2)
    lam = -c / (2 * m) + 1j * np.sqrt(k / m - (c / (2 * m)) ** 2)
    found = {"A": SimpleNamespace(mode=SimpleNamespace(eigenvalue=lam[0])),
             "B": SimpleNamespace(mode=SimpleNamespace(eigenvalue=lam[1]))}
    eig = TrackedEigen(SimpleNamespace(stick=st), found)
    dK = np.diag([1.0, 0.0])                     # d / d k_1
    d = eig.derivatives(np.zeros((2, 2)), np.zeros((2, 2)), dK)
    kk, mm, cc = k[0], m[0], c[0]
    assert d["mode_a_frequency"] == pytest.approx(1 / (4 * np.pi * np.sqrt(kk * mm)), rel=1e-10)
    assert d["mode_a_damping_ratio"] == pytest.approx(-cc / (4 * kk * np.sqrt(kk * mm)), rel=1e-9)
    assert d["mode_b_frequency"] == pytest.approx(0.0, abs=1e-15)


def test_irregular_row_steers_with_the_energy_balance_trend(rig):
    values = rig.parameters.nominal()
    jac = rig.feature_jacobian(values, _directions(rig, values, ["friction.mu_d", "friction.mu_s"]),
                               ["stick_slip_frequency"])
    how = jac.methods["stick_slip_frequency"]
    assert how.startswith("model: an irregular run's rate") and "energy-balance trend" in how
    rate = rig.orbit(values).cycle.run_frequency_hz
    drop = values["friction.mu_s"] - values["friction.mu_d"]
    # friction-only directions move no system field: the row is the trend f / (mu_s - mu_d) alone
    assert jac.derivatives["stick_slip_frequency"]["friction.mu_d"] == pytest.approx(rate / drop, rel=1e-9)
    assert jac.derivatives["stick_slip_frequency"]["friction.mu_s"] == pytest.approx(-rate / drop, rel=1e-9)


def test_structural_direction_leaves_fss_to_the_caller(rig, stable):
    directions = _directions(rig, stable, ["body.disc.mass", "bushing.B3.k.z"])
    jac = rig.feature_jacobian(stable, directions, ["mode_a_frequency", "stick_slip_frequency"])
    assert "body.disc.mass" not in jac.derivatives["stick_slip_frequency"]
    assert "bushing.B3.k.z" in jac.derivatives["stick_slip_frequency"]
    assert "central differences of the feature for ['body.disc.mass']" in jac.methods["mode_a_frequency"]
