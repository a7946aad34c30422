"""One baseline (issue 17 item 1): generation, calibration and diagnosis take their model setting from
calib.common.baseline.BASELINE; a diagnosis states it first and warns, one line per dataset, where a
simulated dataset's provenance names another setting."""
from __future__ import annotations

import argparse
import json

from calib.common.baseline import BASELINE, provenance_warnings, setting_differences


def _defaults(*argv):
    from calib.cli import build_parser

    return build_parser().parse_args(list(argv))


def test_every_command_that_runs_the_rig_defaults_to_the_baseline():
    gen = _defaults("data", "generate", "thesis", "--out", "x")
    sim = _defaults("simulate", "thesis")
    diag = _defaults("diagnose", "d")
    assert gen.friction == sim.friction == diag.friction == BASELINE.friction
    assert diag.rig == BASELINE.rig
    from calib.inputs.quantity_options import option_quantity

    assert option_quantity(gen.cutoff, "Hz", "--cutoff") == option_quantity(sim.cutoff, "Hz", "--cutoff") \
        == BASELINE.cutoff_hz
    assert option_quantity(gen.duration, "s", "--duration") == BASELINE.duration_s
    # the bushing set: the options default to None and every command resolves None to the baseline's set
    assert gen.bushings is None and sim.bushings is None and diag.bushings is None


def test_the_rig_model_and_the_diagnosis_jobs_default_to_the_baseline():
    from calib.gap.jobs import SimJob
    from calib.models import build_model
    from calib.models.rig import RigCalibrationModel
    from calib.models.rig_orbit import OrbitSearch

    m = build_model("rig", None, {"dataset_features": True})
    assert m.parameter_set == BASELINE.bushings and m.friction == BASELINE.friction and m.duration == BASELINE.duration_s
    assert RigCalibrationModel.__dataclass_fields__["friction"].default == BASELINE.friction
    assert SimJob.__dataclass_fields__["cutoff_hz"].default == BASELINE.cutoff_hz
    assert OrbitSearch().cutoff_hz == BASELINE.cutoff_hz


def test_settings_that_differ_are_named_both_ways():
    prov = {"source": "model.rig.sim.simulate.simulate_rig", "rig": "thesis", "bushings": "thesis-calibrated",
            "friction": "adams", "cutoff": "800.0 Hz"}
    diff = setting_differences(prov, rig="thesis", bushings="nominal", friction="switch", cutoff_hz=400.0)
    assert diff == [("bushings", "thesis-calibrated", "nominal"), ("friction", "adams", "switch"),
                    ("cutoff", "800 Hz", "400 Hz")]
    [line] = provenance_warnings({"D": prov}, rig="thesis", bushings="nominal", friction="switch", cutoff_hz=400.0)
    assert line == ("dataset D was simulated with bushings thesis-calibrated, friction adams, cutoff 800 Hz; this "
                    "diagnosis uses bushings nominal, friction switch, cutoff 400 Hz; give --bushings "
                    "thesis-calibrated --friction adams if the model should match the data's")
    # the same setting, the packaged rig named by path: nothing to say
    from model.rig.spec.load import resolve_rig

    same = {**prov, "rig": str(resolve_rig("thesis")), "bushings": "nominal", "friction": "switch", "cutoff": "400.0 Hz"}
    assert provenance_warnings({"D": same}, rig="thesis", bushings="nominal", friction="switch", cutoff_hz=400.0) == []


def test_a_measured_dataset_without_model_provenance_gets_no_warning():
    measured = {"source": "calib data import of lab_run.csv", "positions": "from lab_run_sensors.csv"}
    assert provenance_warnings({"lab": measured}, rig="thesis", bushings="nominal", friction="switch",
                               cutoff_hz=400.0) == []


def test_diagnose_states_its_baseline_first_and_warns_about_the_dataset(tmp_path, capsys):
    """The statement and the warning come before any simulation (calib.commands.diagnose.state_baseline)."""
    from calib.commands.diagnose import state_baseline
    from calib.inputs.rig_inputs import RigSelection
    from tests.calib.gap.conftest import simulated_dataset

    d = simulated_dataset(tmp_path / "tc", 8e5, 4e-3, bushings="thesis-calibrated", duration=1.0)
    args = argparse.Namespace(rig="thesis", bushings=None, parameters=None, friction="switch", storage=None, si=False,
                              datasets=[d], holdout=[], candidates=None, json=False)
    stated = state_baseline(args, RigSelection("thesis"))
    out, err = capsys.readouterr()
    assert out.startswith("baseline: rig thesis_rig.toml, bushings nominal (Table 5.4), friction switch, cut-off 400 Hz")
    assert err.count("\n") == 1 and err.startswith(f"calib: warning: dataset {d} was simulated with bushings "
                                                   "thesis-calibrated; this diagnosis uses bushings nominal")
    assert stated["warnings"] == [err.strip().removeprefix("calib: warning: ")]
    assert stated["baseline"]["bushings"] == "nominal" and stated["baseline"]["defaults"] == BASELINE.to_dict()
    assert stated["baseline"]["cutoff_hz"] == BASELINE.cutoff_hz
    # --json: nothing printed before the document, the warning still on stderr
    args.json = True
    state_baseline(args, RigSelection("thesis"))
    out, err = capsys.readouterr()
    assert out == "" and "calib: warning: dataset" in err


def test_generated_with_every_default_and_diagnosed_with_every_default_is_no_gap(cli, tmp_path):
    """Issue 17's acceptance: `calib data generate thesis` and `calib diagnose` with every default share
    one model setting, so the dataset has no significant gap (the truth is the baseline itself; the gap
    test's false-alarm rate is calib.gap.stats.ALPHA, and the data's noise seed is fixed, so this is
    one draw that passes, not a flaky one). About 15 s: the diagnosis stops after the gap test when
    there is none (the baseline's replicated runs and the model-variant run only)."""
    code, _, err = cli("data", "generate", "thesis", "--out", str(tmp_path / "g"))
    assert code == 0, err
    code, out, err = cli("diagnose", str(tmp_path / "g"), "--json", "--no-progress")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["verdict"] == "no_significant_gap", doc["gap"]["train"]
    assert doc["warnings"] == [] and "calib: warning" not in err
    assert doc["baseline"]["defaults"] == BASELINE.to_dict() and doc["baseline"]["differs_from_defaults"] == []
