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
         "stick_mode_mac@ERA#0": Measured("stick_mode_mac", "ERA", 1.0, 0.0, "dimensionless"),
         "stick_slip_frequency@F": Measured("stick_slip_frequency", "F", 3.5, 0.01, "Hz")}
    rows = rows_for("c", m, ensemble([{"stick_slip_frequency@F": 3.5, "peak_rod_force@F": 1000.0}]), {}, False)
    assert [r.key for r in rows] == ["stick_mode_frequency@ERA#0", "stick_slip_frequency@F", "peak_rod_force@F"]
    assert rows[0].z == MISSING_Z and rows[2].z == -MISSING_Z


def test_stick_slip_presence_is_a_binary_row_and_replaces_the_cycle_rows_of_a_side_without_it():
    """Issue 16 item 6: presence with a probability from the replicates, not a fixed penalty z."""
    from calib.gap.compare import presence_probability, presence_row

    m = {"stick_slip_frequency@F": Measured("stick_slip_frequency", "F", 3.5, 0.01, "Hz"),
         "band_level_10_80hz@a1": Measured("band_level_10_80hz", "a1", 20.0, 0.3, "dB re 1 m/s^2")}
    none = ensemble([{"band_level_10_80hz@a1": 19.0}] * 3, presence=[False] * 3)
    rows = rows_for("c", m, none, {}, False)
    assert [r.key for r in rows] == ["band_level_10_80hz@a1"]          # no MISSING_Z row for f_ss
    assert presence_probability(none) == pytest.approx(0.5 / 4)        # Jeffreys: 0 of 3 runs
    r = presence_row("c", True, none, False)
    # measured stick-slip where 0 of 3 runs had it: p = 0.125, two-sided normal quantile 1.534 (tables)
    assert r.z == pytest.approx(1.5341, abs=1e-4) and r.measured == 1.0
    assert presence_row("c", True, ensemble([{}] * 3, presence=[True] * 3), False).z < 0.2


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


def test_a_regime_family_takes_its_own_conditions_spread_and_its_runs_as_witnesses():
    # synthetic: band levels at 3 sensors, 3 runs per condition; at "irregular" every sensor moves with
    # the regime by +-0.5 dB together, at "locked" the runs agree to 0.01 dB; stick-mode frequencies
    # (not a regime family) spread alike at both and stay pooled
    from calib.gap.compare import pooled_dof

    keys = [f"band_level_10_80hz@a{i}" for i in (1, 2, 3)]
    measured = {c: {**{k: Measured("band_level_10_80hz", k[-2:], 20.0, 0.0, "dB") for k in keys},
                    "stick_mode_frequency@ERA#0": Measured("stick_mode_frequency", "ERA", 31.5, 0.0, "Hz")}
                for c in ("irregular", "locked")}
    runs = {"irregular": [-0.5, 0.0, 0.5], "locked": [-0.01, 0.0, 0.01]}
    ens = {c: ensemble([{**{k: 20.0 + d for k in keys}, "stick_mode_frequency@ERA#0": 31.5 * (1 + 1e-3 * j)}
                        for j, d in zip((-1, 0, 1), runs[c])]) for c in runs}
    s = pooled_spread(measured, ens)
    assert s[("irregular", keys[0])] == pytest.approx(0.5, rel=1e-12)            # its own sd (0.5 dB)
    glob = math.sqrt((0.5 ** 2 + 0.01 ** 2) / 2)                                   # the pooled sd, equal dof
    assert s[("locked", keys[0])] == pytest.approx(glob, rel=1e-12)               # at least the pooled one
    assert s[("irregular", "stick_mode_frequency@ERA#0")] == pytest.approx(s[("locked", "stick_mode_frequency@ERA#0")],
                                                                              rel=1e-3)
    dof = pooled_dof(measured, ens)
    assert dof[("irregular", "band_level")] == 2          # three runs: one witness per run, not per sensor
    assert ("locked", "band_level") not in dof and dof["band_level"] == 2 * 3 * 2
    rows = rows_for("irregular", measured["irregular"], ens["irregular"], s, False, dof=dof)
    assert {r.dof for r in rows if r.feature.startswith("band_level")} == {2}
