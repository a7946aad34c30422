"""Feature extraction against datasets whose truth is known: modal synthesis (calib.data.synthetic) and
the thesis rig simulated (its stick modes known by eigenanalysis of the compiled stick state)."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.features import FeatureSettings, extract_features
from calib.data.synthetic import generate_synthetic


@pytest.fixture(scope="module")
def synthetic():
    return generate_synthetic(stick_slip_frequency=3.49, period_jitter=0.03, duration=8.0, seed=11)


def test_stick_slip_frequency_of_the_synthetic_sawtooth(synthetic):
    ds, truth = synthetic
    fe = extract_features(ds)
    f = fe.by_key()["stick_slip_frequency@F"]
    counted = truth.periods_s[-fe.cycles.n_cycles:]
    # the counted cycles are the generator's last ones (after the 2 s transient); the drop is timed at
    # 50 % of the raw swing, the generator's truth at its mid level: the same point of a linear drop
    assert f.value == pytest.approx(1 / np.mean(counted), rel=2e-3)
    assert 0 < f.sigma < 0.03 * f.value


def test_stick_modes_and_frf_resonances_find_the_synthetic_modes(synthetic):
    ds, truth = synthetic
    fe = extract_features(ds)
    true = sorted(m.frequency_hz for m in truth.modes)
    stick = sorted(m.frequency_hz for m in fe.stick_modes)
    res = [r.frequency_hz for r in fe.resonances]
    for f0 in true:
        # ERA on the stick phases: free decay at the damped frequency f0 sqrt(1 - zeta^2) (zeta <= 3 %:
        # 0.05 %); 0.2 % covers the sensor chain's 10 Hz AC high-pass phase and the quasi-static ramp
        assert min(abs(s / f0 - 1) for s in stick) < 2e-3
        # FRF: F is the true input of the synthesis, so H1 peaks at the modes within its resolution
        assert min(abs(r - f0) for r in res) < 1.5 * fe.frf.resolution_hz


def test_the_thesis_rig_simulated_shows_its_stick_modes():
    """Eigenanalysis truth: modes A and B of the compiled stick state (31.50 / 48.86 Hz, docs)."""
    from calib.data.rig_sim import trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.modes import modes
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.load import load_rig

    m = compile_rig(load_rig("thesis", "thesis-calibrated"))
    r = modes(m, "stick")
    a, b = r.labelled("A").frequency_hz, r.labelled("B").frequency_hz
    traj = simulate_rig(m, 4.0, rig_friction_law(m.spec, "switch"))
    fe = extract_features(trajectory_dataset(traj, m.spec), FeatureSettings(transient_s=1.0))
    found = [s.frequency_hz for s in fe.stick_modes]
    # the free vibration of the stuck rig with its wire between slips is the stick state: its damped
    # frequencies (zeta < 1.3 %: < 1e-4 below the undamped ones) within 0.1 % (the 400 Hz modal
    # cut-off of the simulation and the pads' finite stick springs)
    assert min(abs(f / a - 1) for f in found) < 1e-3
    assert min(abs(f / b - 1) for f in found) < 1e-3
    keys = fe.by_key()
    assert {"stick_slip_frequency@F", "peak_rod_force@F", "band_level_10_80hz@a1"} <= set(keys)
    assert all(np.isfinite(f.sigma) and f.sigma >= 0 for f in fe.features)


def _stick_windows(monkeypatch, dataset) -> list:
    """The stick windows extract_features hands to ERA (and the features it found)."""
    import signals.era as era

    seen, real = [], era.free_decay_poles

    def record(y, dt, order, rows, method="gram"):
        seen.append((np.array(y), dt, order, rows))
        return real(y, dt, order, rows, method)

    monkeypatch.setattr(era, "free_decay_poles", record)
    features = extract_features(dataset)
    monkeypatch.setattr(era, "free_decay_poles", real)
    return seen, features


def test_era_poles_of_the_gram_path_match_the_full_svd_on_the_test_datasets(monkeypatch, synthetic):
    """Issue 19's acceptance: on the stick windows of the synthetic run and of a simulated thesis rig run,
    every ERA pole of the Gram path within 1e-6 relative of the full SVD (the algorithm before, kept as
    the reference in tests/signals/test_era.py); the stick-mode features then agree to rounding."""
    from calib.data.rig_sim import trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.load import load_rig
    from tests.signals.test_era import assert_same_poles

    m = compile_rig(load_rig("thesis", "thesis-calibrated"))
    rig = trajectory_dataset(simulate_rig(m, 3.0, rig_friction_law(m.spec, "switch")), m.spec, seed=4)
    for ds in (synthetic[0], rig):
        windows, new = _stick_windows(monkeypatch, ds)
        assert len(windows) >= 5
        for y, dt, order, rows in windows:
            assert_same_poles(y, dt, order, rows)
        old = extract_features(ds, FeatureSettings(era_method="svd"))
        # the same poles -> the same clusters and bootstrap: stick-mode features equal to 1e-9 relative
        a = {f.key: f.value for f in old.features if f.sensor == "ERA"}
        b = {f.key: f.value for f in new.features if f.sensor == "ERA"}
        assert a.keys() == b.keys() and a
        assert [b[k] for k in a] == pytest.approx(list(a.values()), rel=1e-9)
