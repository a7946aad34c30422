"""Periodic stick-slip orbits: shooting, Floquet multipliers, classification and d f_ss / dp.

Known truths: the SDOF mass on belt's closed-form period (and its derivative); finite differences of
the Poincare map and of the orbit itself (the issue's acceptance: 1e-4 relative for the f_ss
derivatives). Rig cases (compliant pads with the rig file's stick springs, 400 Hz cut-off):

* STABLE: thesis-calibrated bushings, separate pads, friction.mu_d = 0.3 -- a stable period-1 orbit
  (measured 5.6427 Hz, max |multiplier| 0.885);
* the anchor (mu_d = 0.26): irregular; its period-1 orbit exists but is unstable.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from model.friction import SwitchLaw
from model.reference import sdof_system
from model.rig.compile import compile_rig
from model.rig.orbit.limit_cycle import Point, find_limit_cycle, free_indices, return_map, zero_direction
from model.rig.orbit.sensitivity import stick_slip_orbit
from model.rig.sim.reduce import reduce_on_basis
from model.rig.spec.params import get_parameter, with_values
from model.rig.sim.reduce import reduce_rig
from model.solve.switch_exact import Friction, from_reference

STABLE = {"friction.mu_d": 0.3}
PARAMETERS = ("bushing.B1.k.z", "friction.mu_s", "friction.mu_d", "contact_law.tangential_stiffness", "drive.speed")


@pytest.fixture(autouse=True)
def _one_thread():
    with threadpool_limits(1):
        yield


def sdof_period(mu_s, mu_k, m=2.0, k=1e4, N=1e4, v=1.0):
    """Closed form of tests/model/test_switch_exact.py (undamped mass on belt, Coulomb friction)."""
    D, w = (mu_s - mu_k) * N / k, math.sqrt(k / m)
    return 2 * D / v + (2 * math.pi - 2 * math.atan(D * w / v)) / w


def test_sdof_orbit_period_multipliers_and_derivative_are_the_closed_forms():
    cs, law, X0 = from_reference(sdof_system(), SwitchLaw(0.5, 0.4))
    point = Point(cs, law)                               # no wire, no cyclic coordinate: time shift only
    d_mu_s = replace(zero_direction(point), law=Friction(1.0, 0.0))
    lc = find_limit_cycle(point, transient=1.5, X0=X0, directions={"mu_s": d_mu_s})
    assert lc.status == "periodic" and lc.stable
    T = sdof_period(0.5, 0.4)
    assert lc.period_s == pytest.approx(T, rel=1e-11)
    # a rigid re-stick fixes the state (x' = v, x = the stick position), so the map forgets everything
    # in one cycle: all multipliers vanish (to the round-off of the Jacobian)
    assert np.abs(lc.multipliers).max() < 1e-9
    # d f / d mu_s from the closed form by central differences (h = 1e-6: truncation ~1e-12, round-off ~1e-10)
    h = 1e-6
    ref = (1 / sdof_period(0.5 + h, 0.4) - 1 / sdof_period(0.5 - h, 0.4)) / (2 * h)
    assert lc.frequency_gradient["mu_s"] == pytest.approx(ref, rel=1e-7)


@pytest.fixture(scope="module")
def stable_spec(spec_calibrated):
    return with_values(spec_calibrated, STABLE)


@pytest.fixture(scope="module")
def basis(stable_spec):
    return reduce_rig(compile_rig(stable_spec), 400.0).P


@pytest.fixture(scope="module")
def stable_orbit(stable_spec, basis):
    with threadpool_limits(1):
        return stick_slip_orbit(stable_spec, basis=basis)


def test_reduce_on_basis_reproduces_reduce_rig(model_calibrated):
    # the derivatives' fixed-basis projection must be the simulation's reduction at the nominal point
    ref = reduce_rig(model_calibrated, 400.0)
    got = reduce_on_basis(model_calibrated, ref.P, 400.0)
    for name in ("M", "C", "K", "f0", "w", "r", "g", "wire_g", "sensors", "anchor0", "normal_force", "k_n"):
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    assert got.elongation0 == ref.elongation0


def test_stable_orbit_of_the_separate_pads(stable_orbit):
    lc = stable_orbit
    assert lc.status == "periodic" and lc.stable and lc.k == 1, lc.reason
    assert lc.residual < 1e-10
    # measured 5.6427 Hz; the run's own section rate over its transient agrees to its spread
    assert lc.frequency_hz == pytest.approx(5.6427, rel=1e-4)
    assert abs(lc.run_frequency_hz / lc.frequency_hz - 1) < max(lc.run_period_spread, 0.01)
    assert 0.5 < np.abs(lc.multipliers).max() < 1.0
    # both pads take part: the pattern holds slips and re-sticks of both
    assert {(c, k) for _, c, k in lc.pattern} >= {(0, "slip"), (1, "slip"), (0, "stick"), (1, "stick")}
    assert 600.0 < lc.rod_force_trough < lc.rod_force_peak < 1200.0
    assert lc.stick_slip_ratio > 1.0


def test_poincare_map_jacobian_equals_finite_differences(stable_spec, basis, stable_orbit):
    # truth: central differences of the map itself, fd(h) = (P(Y + dy) - P(Y - dy)) / 2 with
    # dy = h |Y|_2 e (e a random unit vector of the free coordinates), each compared with DP dy within
    # a bound made of its own two errors (docs/notes/kernels.md):
    # * truncation: fd(h) = DP dy + a h^3 + O(h^5), so the same difference at 2h estimates it,
    #   a h^3 ~ (fd(2h) - 2 fd(h)) / 6 (measured: the estimate is within 30 % of the actual error
    #   at h = 1e-7, where truncation dominates); x2 for the O(h^5) rest and the estimate's own round-off.
    # * round-off: one evaluation of the map (closed-form transitions, event times solved to round-off)
    #   errs like one rounding of its input carried through the map, delta <= eps |DP|_2 |Y|_2
    #   (2.1e-14 here; measured 2e-16..5e-16 from steps h <= 1e-8, where it dominates); fd takes two
    #   evaluations, halved: delta. For T the same with |dT|_2, plus one rounding of T itself.
    # h = 3e-8 balances the two: truncation measured <= 4.4e7 h^2 relative to |DP dy| (4 directions,
    #   Haswell and Prescott kernels) against delta / |DP dy| <= 5e-15 / h: h* = (5e-15 / 8.8e7)^(1/3).
    # The bound is checked to resolve 1e-5 of DP dy (measured ~4e-7), so a wrong DP term still fails.
    # (The former fixed 1e-5 at dy = 1e-7 max|Y| per coordinate sat at the truncation error itself:
    # 1.0e-5 .. 1.6e-5 depending on which modal basis, i.e. which BLAS kernel, the eigen-solve returned.)
    from model.rig.orbit.sensitivity import rig_point

    rig = reduce_on_basis(compile_rig(stable_spec), basis, 400.0)
    point = rig_point(rig, SwitchLaw(stable_spec.friction.mu_s, stable_spec.friction.mu_d))
    lc = stable_orbit
    Y = lc.state
    free = free_indices(point.system)
    _, T, _, DP, dT, _ = return_map(point, Y, lc.section, 1)
    eps, size = np.finfo(float).eps, np.linalg.norm(Y[free])
    delta = eps * np.linalg.norm(DP, 2) * size
    delta_T = eps * np.linalg.norm(dT) * size + eps * T
    h = 3e-8

    def differences(dy):
        Yp, Ym = Y.copy(), Y.copy()
        Yp[free] += dy
        Ym[free] -= dy
        a, b = return_map(point, Yp, lc.section, 1), return_map(point, Ym, lc.section, 1)
        return (a[0][free] - b[0][free]) / 2, (a[1] - b[1]) / 2

    rng = np.random.default_rng(4)
    for _ in range(2):
        e = rng.normal(size=free.size)
        dy = h * size * e / np.linalg.norm(e)
        (fd, fd_T), (fd2, fd2_T) = differences(dy), differences(2 * dy)
        ref, ref_T = DP @ dy, dT @ dy
        bound = 2 * np.max(np.abs(fd2 - 2 * fd)) / 6 + 2 * delta
        bound_T = 2 * abs(fd2_T - 2 * fd_T) / 6 + 2 * delta_T
        assert bound <= 1e-5 * np.max(np.abs(ref)) and bound_T <= 1e-5 * np.linalg.norm(dT) * np.linalg.norm(dy)
        assert np.max(np.abs(fd - ref)) <= bound, (np.max(np.abs(fd - ref)), bound)
        assert abs(fd_T - ref_T) <= bound_T, (fd_T - ref_T, bound_T)


def test_frequency_derivatives_agree_with_finite_differences_of_the_orbit(stable_spec, basis, stable_orbit):
    # issue acceptance: 1e-4 relative. Truth: the orbit (Newton from the nominal orbit, same basis) at
    # p (1 +- 1e-4), central difference. Measured (bench/bench_limit_cycle.py): B1.k.z 3e-9, mu_s 8e-8,
    # mu_d 6e-8, k_t 8e-8, v 1e-8 (bushing and k_t through the compile step's central differences)
    lc = stick_slip_orbit(stable_spec, derivatives=PARAMETERS, basis=basis, start=stable_orbit)
    assert lc.periodic and set(lc.frequency_gradient) == set(PARAMETERS)
    for path in PARAMETERS:
        p0, _ = get_parameter(stable_spec, path)
        h = 1e-4 * abs(p0)
        f = [stick_slip_orbit(stable_spec, {path: p0 + s * h}, basis=basis, start=lc).frequency_hz for s in (1, -1)]
        fd = (f[0] - f[1]) / (2 * h)
        assert lc.frequency_gradient[path] == pytest.approx(fd, rel=1e-4), path


def test_the_anchor_regime_is_irregular_and_says_why(spec_calibrated):
    # the thesis-calibrated rig with the file's mu_d = 0.26 (docs/rig_simulation.md: "irregular 3.4-3.6 Hz"):
    # no stable orbit near the run, so no frequency is invented; the run's mean rate is reported with its spread
    lc = stick_slip_orbit(spec_calibrated, max_transient=6.0)
    assert lc.status == "irregular" and lc.frequency_hz is None
    assert "unstable" in lc.reason or "no periodic orbit" in lc.reason
    assert lc.run_frequency_hz is not None and lc.run_period_spread > 0.01
    assert 3.0 < lc.run_frequency_hz < 4.0          # measured 3.2-3.3 Hz (3-12 s windows; 6 s rod force: 3.41 Hz)
    if lc.multipliers.size:
        assert np.abs(lc.multipliers).max() > 1.0


def test_the_regular_looking_stiff_knuckle_run_sits_on_a_flip_unstable_orbit(spec_calibrated):
    # stiff knuckle, pads with springs: the run looks regular for several cycles (tests/model/rig/
    # test_exudyn_crosscheck.py compares 5 of them), but its period-1 orbit has a real multiplier < -1
    # (measured -1.72): a flip (period-doubling) instability, which is why "later cycles come in two variants"
    lc = stick_slip_orbit(spec_calibrated, {"flex.knuckle.stiffness_scale": 2.717}, max_transient=6.0)
    assert lc.status == "irregular" and lc.frequency_hz is None
    mu = lc.multipliers[0]
    assert abs(mu.imag) < 1e-9 and mu.real < -1.0


def test_a_run_hovering_near_an_unstable_orbit_is_followed_until_it_settles(spec_calibrated):
    # pads combined: for ~3 s the run stays near an unstable period-1 orbit (0.403 s, multiplier -1.92), then
    # settles on a stable one (0.4619 s; measured by a 20 s exact run: intervals 0.4619 +- 1e-4 s from 3.5 s on).
    # A 3 s transient alone would call it irregular; the search extends the run and finds the stable orbit.
    lc = stick_slip_orbit(spec_calibrated, pads="combined")
    assert lc.status == "periodic" and lc.stable, lc.reason
    assert lc.frequency_hz == pytest.approx(2.16489, rel=1e-5)
    assert np.abs(lc.multipliers).max() == pytest.approx(0.70, abs=0.01)
