"""The shipped target files: they load, say what the thesis says, and the synthetic one is reproducible."""
import math
from pathlib import Path

import pytest

from calib.models import build_model
from calib.problem.targets import load_targets
from core.units import to_si

ROOT = Path(__file__).resolve().parents[2]


def _by_name(path):
    return {t.name: t for t in load_targets(ROOT / path).targets}


def test_rig_targets_are_the_thesis_numbers():
    t = _by_name("targets/rig_4mms_8bar.toml")
    # section 6.1 (3.49 Hz), Table 4.1 (25 Hz translational, 41 Hz rotational), eq. (4.10) 0.34,
    # section 4.3.2 / Fig. 4.1 (1100 N): exact transcriptions
    assert to_si(t["stick_slip_frequency"].value, "Hz") == 3.49
    assert to_si(t["ods_mode_a"].value, "Hz") == 25.0 and to_si(t["ods_mode_b"].value, "Hz") == 41.0
    assert to_si(t["static_friction"].value, "dimensionless") == 0.34
    assert to_si(t["peak_rod_force"].value, "N") == 1100.0
    # the ODS uncertainty includes the 1.8 s window's resolution 1/1.8 s (Appendix C: t = 4 .. 5.8 s)
    assert to_si(t["ods_mode_a"].uncertainty, "Hz") >= 1 / 1.8


def test_eq_4_10_recomputed_differs_from_printed_value():
    # eq. (4.10) with the printed inputs: 0.5 * F r_d / (pi r_p^2 p r_e) = 0.328 (the thesis prints 0.34);
    # the target file's uncertainty (0.02) must cover that gap
    mu = 0.5 * 1100 * 0.18 / (math.pi * 0.03 ** 2 * 7.8e5 * 0.137)
    assert mu == pytest.approx(0.328, abs=5e-4)
    sigma = to_si(_by_name("targets/rig_4mms_8bar.toml")["static_friction"].uncertainty, "dimensionless")
    assert abs(0.34 - mu) < sigma


def test_adams_targets_are_table_6_1():
    t = _by_name("targets/thesis_adams.toml")
    # Table 6.1 modes 17 and 19 (undamped natural frequency), section 6.1 (3.61 Hz, stick:slip 9:1)
    assert to_si(t["adams_mode_17"].value, "Hz") == 31.066
    assert to_si(t["adams_mode_19"].value, "Hz") == 49.364
    assert to_si(t["stick_slip_frequency"].value, "Hz") == 3.61
    assert to_si(t["stick_fraction"].value, "dimensionless") == 0.9
    # two sigma stays below the 2.45 Hz gap between modes 18 (46.913 Hz) and 19
    assert 2 * to_si(t["adams_mode_19"].uncertainty, "Hz") < 49.364 - 46.913


def test_synthetic_targets_reproduce_the_model_at_the_stated_truth():
    ts = load_targets(ROOT / "targets/three_dof_synthetic.toml")
    model = build_model("3dof")
    units = model.parameters.units()
    truth = {k: to_si(v, units[k]) for k, v in ts.provenance["truth"].items()}
    features = model.evaluate(truth)
    for t in ts.targets:
        # written with repr() from the same evaluation: agreement to round-off (1e-9 relative)
        assert to_si(t.value, model.features[t.feature]) == pytest.approx(features[t.feature], rel=1e-9), t.name


def test_adams_modes_are_far_from_the_rig_modes():
    # the thesis calls its model's modes equivalent (section 6.2), yet Table 6.1's modes 17/19
    # (31.066, 49.364 Hz) sit 10 and 13 rig sigmas above ODS modes A/B (25, 41 Hz, sigma 0.63 Hz):
    # a model fitted to thesis_adams.toml cannot meet rig_4mms_8bar.toml's mode targets
    rig = _by_name("targets/rig_4mms_8bar.toml")
    adams = _by_name("targets/thesis_adams.toml")
    sigma = to_si(rig["ods_mode_a"].uncertainty, "Hz")
    gap_a = to_si(adams["adams_mode_17"].value, "Hz") - to_si(rig["ods_mode_a"].value, "Hz")
    gap_b = to_si(adams["adams_mode_19"].value, "Hz") - to_si(rig["ods_mode_b"].value, "Hz")
    assert gap_a / sigma > 9 and gap_b / sigma > 13


def test_a_measured_targets_request_has_the_stored_key_and_parses_back():
    """The key a target measured at a condition binds to is the text stored studies hold (written
    out here as the format says, feature@sensor|<p> Pa|<v> m/s|~<f> Hz); FeatureRequest.parse gives
    the same request, floats exact (repr round-trips)."""
    from calib.problem.targets import FeatureRequest, parse_targets

    text = """[target_set]
name = "k"
[[targets]]
name = "f1"
feature = "stick_mode_frequency"
value = "31.5 Hz"
uncertainty = "0.2 Hz"
condition = { brake_pressure = "8 bar", ramp_speed = "4 mm/s" }
sensor = "ERA"
near = "31.47 Hz"
[[targets]]
name = "ss"
feature = "stick_slip_frequency"
value = "3.5 Hz"
uncertainty = "0.1 Hz"
condition = { brake_pressure = "6 bar", ramp_speed = "8 mm/s" }
sensor = "F"
[[targets]]
name = "plain"
feature = "mode_a_frequency"
value = "25 Hz"
uncertainty = "1 Hz"
"""
    ts = parse_targets(text, "k.toml")
    keys = [t.key for t in ts.targets]
    assert keys == ["stick_mode_frequency@ERA|800000.0 Pa|0.004 m/s|~31.47 Hz",
                    "stick_slip_frequency@F|600000.0 Pa|0.008 m/s|", "mode_a_frequency"]
    for t, key in zip(ts.targets, keys):
        r = FeatureRequest.parse(key)
        assert r == t.request and r.key == key
    r = FeatureRequest.parse(keys[0])
    assert (r.feature, r.sensor, r.condition, r.near, r.measured_key) == (
        "stick_mode_frequency", "ERA", (8e5, 4e-3), 31.47, "stick_mode_frequency@ERA")
    assert [x.at_condition for x in map(FeatureRequest.parse, keys)] == [True, True, False]
    assert FeatureRequest.parse("resonance_frequency@FRF||~48.8 Hz") == FeatureRequest("resonance_frequency", "FRF",
                                                                                      near=48.8)
