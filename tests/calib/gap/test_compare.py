"""Residual rows, their uncertainty and floors; the numerical sensitivity the detection floor rests on."""
from __future__ import annotations

import math

import numpy as np
import pytest

from calib.data.features import FeatureSettings, extract_features
from calib.gap.compare import (DETECTION_FRACTION, FLOORS, MISSING_Z, Measured, ensemble, floor, pooled_spread,
                               rows_for)


def test_uncertainty_combines_measurement_model_spread_and_floor():
    m = {"stick_slip_frequency@F": Measured("stick_slip_frequency", "F", 3.5, 0.02, "Hz")}
    ens = ensemble([{"stick_slip_frequency@F": 3.4}, {"stick_slip_frequency@F": 3.6}])
    sig = {("c", "stick_slip_frequency@F"): 0.1}
    (r,) = rows_for("c", m, ens, sig, False, floor_fraction=1.0)
    # max(0.02, 0.1)^2 + 0.1^2 / 2 runs + (3.5 % of 3.5)^2
    expected = math.sqrt(0.1 ** 2 + 0.1 ** 2 / 2 + (0.035 * 3.5) ** 2)
    assert r.uncertainty == pytest.approx(expected, rel=1e-12)
    assert r.z == pytest.approx((3.5 - 3.5) / expected, abs=1e-12)
    (d,) = rows_for("c", m, ens, sig, False)
    assert d.floor == pytest.approx(DETECTION_FRACTION * 0.035 * 3.5)


def test_a_mode_the_model_lacks_counts_once_and_a_missing_cycle_feature_is_flagged():
    m = {"stick_mode_frequency@ERA#0": Measured("stick_mode_frequency", "ERA", 31.5, 0.001, "Hz"),
         "stick_mode_damping@ERA#0": Measured("stick_mode_damping", "ERA", 0.006, 0.0001, "dimensionless"),
         "stick_mode_mac@ERA#0": Measured("stick_mode_mac", "ERA", 1.0, 0.0, "dimensionless")}
    rows = rows_for("c", m, ensemble([{"peak_rod_force@F": 1000.0}]), {}, False)
    assert [r.key for r in rows] == ["stick_mode_frequency@ERA#0", "peak_rod_force@F"]
    assert rows[0].z == MISSING_Z and rows[1].z == -MISSING_Z


def test_spread_is_pooled_per_family_relative_for_frequencies():
    meas = {"a": {"stick_slip_frequency@F": Measured("stick_slip_frequency", "F", 3.0, 0.0, "Hz")},
            "b": {"stick_slip_frequency@F": Measured("stick_slip_frequency", "F", 6.0, 0.0, "Hz")}}
    ens = {"a": ensemble([{"stick_slip_frequency@F": 2.9}, {"stick_slip_frequency@F": 3.1}]),
           "b": ensemble([{"stick_slip_frequency@F": 5.8}, {"stick_slip_frequency@F": 6.2}])}
    s = pooled_spread(meas, ens)
    # both conditions have sd/mean = 0.1414/3 = 0.2828/6: pooled relative 4.71 %, scaled back per condition
    assert s[("a", "stick_slip_frequency@F")] == pytest.approx(np.std([2.9, 3.1], ddof=1), rel=1e-9)
    assert s[("b", "stick_slip_frequency@F")] == pytest.approx(np.std([5.8, 6.2], ddof=1), rel=1e-9)


def test_every_family_has_a_floor_with_a_reason():
    assert all(len(v) == 3 and v[1] > 0 and v[2] for v in FLOORS.values())
    assert floor("band_level_10_80hz", 12.0) == FLOORS["band_level"][1]


def test_modal_cut_off_moves_the_stick_modes_less_than_the_detection_floor_says():
    """The measurement behind DETECTION_FRACTION's docstring: 400 vs 800 Hz modal cut-off, same run."""
    from calib.data.rig_sim import trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.load import load_rig

    m = compile_rig(load_rig("thesis", "thesis-calibrated"))
    found = {}
    for cut in (400.0, 800.0):
        traj = simulate_rig(m, 4.0, rig_friction_law(m.spec, "switch"), cutoff_hz=cut)
        fe = extract_features(trajectory_dataset(traj, m.spec), FeatureSettings(transient_s=1.0))
        found[cut] = [(s.frequency_hz, s.damping_ratio) for s in fe.stick_modes]
    for f, z in found[400.0]:
        change = min(abs(f / g - 1) for g, _ in found[800.0])
        # lightly damped modes (< 2 %): < 0.015 %; the 3 %-damped 66 Hz mode: 0.17 % (docstring)
        assert change < (1.5e-4 if z < 0.02 else 2.5e-3)
