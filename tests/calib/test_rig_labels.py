"""Mode labels where the calibration uses them (issue 22): the rig adapter (reference = the rig without its
effects; an ambiguous label fails the evaluation with its reason), ``calib modes`` (--reference, the
ambiguity said in the table and the JSON) and the report (a mode-labels statement per parameter set)."""
from __future__ import annotations

import argparse
import json
import math

import pytest

from calib.commands import rig as rig_command
from calib.models.rig import RigCalibrationModel
from calib.report.data import model_mode_labels, model_mode_shapes
from calib.report.render import mode_label_statements
from core.errors import EvaluationFailure, InputError
from model.rig.effects import FramedMount
from tests.model.rig.added_body import issue_rig_file, with_body

B_TUNED_HZ = 48.9     # a body on the caliper tuned to mode B (48.86 Hz): B and the body's mode mix


def _run(argv):
    parser = argparse.ArgumentParser()
    rig_command.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.fixture(scope="module")
def bracket_model(spec_calibrated):
    """The adapter of the thesis rig with a 0.05 kg bracket on the caliper whose bushing puts a 0.9 kg
    bracket at 48.9 Hz: at nominal its modes sit at 48.9 * sqrt(18) = 207 Hz, out of the way."""
    # damped (0.5 % of critical): the adapter's default bounds are factors on every bushing value
    spec = with_body(spec_calibrated, "caliper", 0.05, B_TUNED_HZ * math.sqrt(0.9 / 0.05), damping_ratio=0.005)
    return RigCalibrationModel.from_spec(spec)


@pytest.fixture(scope="module")
def spec_calibrated():
    from model.rig.spec.load import load_rig

    return load_rig("thesis", "thesis-calibrated")


def test_an_ambiguous_label_fails_the_evaluation_with_its_reason(bracket_model):
    clear = bracket_model.evaluate({})
    assert clear["mode_b_frequency"] == pytest.approx(bracket_model.reference.frequencies_hz["B"])
    # 0.9 kg (its modes at 48.9 Hz): B's continuation (45.09 Hz, MAC 0.91 with the nominal B) holds 0.55 of
    # its energy in the bracket, within 0.1 of the limit: it may not take B, and the mode that does is flagged
    with pytest.raises(EvaluationFailure, match=r"mode B is ambiguous in the stick state: mode 4 \(45.09 Hz, MAC "
                                                r"0.91\) holds mode B's shape as well but has 0.55 .*'bracket' 0.55"):
        bracket_model.evaluate({"body.bracket.mass": 0.9})
    # 0.85 kg (50.3 Hz): the mode B continues into holds 0.45 of its energy in the bracket
    with pytest.raises(EvaluationFailure, match=r"mode B is ambiguous in the stick state: the mode taken has 0.45 .*"
                                                r"\('bracket' 0.45\), within 0.1 of the limit 0.5"):
        bracket_model.evaluate({"body.bracket.mass": 0.85})


def test_the_report_states_each_sets_labels_and_leaves_out_shapes_it_cannot_name(bracket_model):
    sets = {"nominal": {}, "calibrated": {"body.bracket.mass": 0.9}}
    labels = model_mode_labels(bracket_model, sets)
    assert not labels["nominal"]["labels"]["B"]["ambiguous"] and labels["calibrated"]["labels"]["B"]["ambiguous"]
    lines = mode_label_statements(labels)
    assert lines[0].startswith("nominal: A = mode 3 at ") and "AMBIGUOUS" not in lines[0]
    assert "AMBIGUOUS" in lines[1] and " Mode B is ambiguous: mode 4 (45.09 Hz, MAC 0.91) holds" in lines[1]
    assert set(model_mode_shapes(bracket_model, sets)) == {"nominal"}
    assert json.loads(json.dumps(labels)) == labels          # JSON-ready as the report's file needs
    lost = {"reference": "the nominal", "labels": {"B": {"mode": None, "note": "the best, mode 8, is below 0.7"}}}
    assert mode_label_statements({"optimum": lost}) == [
        "optimum: no labelled mode, against the nominal. No mode B: the best, mode 8, is below 0.7."]


def test_with_an_effect_that_adds_a_body_the_labels_stay_on_the_rigs_modes(spec_calibrated):
    # a 5 kg frame under the UCA's front console on 1e6 N/m: its own modes at 71 Hz; continuation of A and
    # B from the rigid mount (tests/model/rig/test_mode_labels.py, framed_mount): 29.57 Hz and 44.49 Hz
    frame = FramedMount("frame@JOINT_14", "JOINT_14", 5.0, 1e6, 1e4)
    model = RigCalibrationModel.from_spec(spec_calibrated, effects=(frame,))
    assert "frame@JOINT_14" not in model.reference.bodies and "knuckle" in model.reference.bodies
    f = model.reference.frequencies_hz
    assert f["A"] == pytest.approx(29.57, abs=0.01) and f["B"] == pytest.approx(44.49, abs=0.01)
    doc = model.mode_labels({})
    assert doc["reference"] == "the nominal of rig 'thesis'" and not doc["labels"]["B"]["ambiguous"]


def test_calib_modes_labels_the_issues_rig_against_its_base(tmp_path, capsys):
    path = str(issue_rig_file(tmp_path))
    assert _run(["modes", path, "--bushings", "thesis-calibrated", "--max-frequency", "150", "--reference", "thesis",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["labels"]["A"]["mode"], doc["labels"]["B"]["mode"]) == (3, 4)
    assert not doc["labels"]["B"]["ambiguous"] and doc["reference_rig"].endswith("thesis_rig.toml")
    rows = {r["mode"]: r for r in doc["modes"]}
    assert rows[10]["kinetic_energy"]["bracket"] > 0.99 and rows[10]["label"] == ""   # the old B
    assert doc["label_rule"] == {"local_energy_limit": 0.5, "ambiguity_margin": 0.1, "min_mac": 0.5, "min_share": 0.5}
    # without the base: the shares decide, and B's rival within 0.1 is said
    assert _run(["modes", path, "--bushings", "thesis-calibrated", "--max-frequency", "150"]) == 0
    out = capsys.readouterr().out
    assert "outside  most energy" in out and "B (rotational) AMBIGUOUS" in out
    assert "mode B is ambiguous: mode 4 (45.84 Hz, rotation share 0.54) and mode 5 (49.77 Hz" in out


def test_a_reference_rig_with_other_sensors_is_one_clear_error(tmp_path):
    from model.rig.spec.load import packaged_rig

    text = packaged_rig("thesis").read_text()
    cut = text.index("[sensor.a9]")
    other = tmp_path / "fewer_sensors.toml"
    other.write_text(text[:cut] + text[cut:].split("\n\n", 1)[1])
    with pytest.raises(InputError, match="must have the rig's sensor channels"):
        _run(["modes", "thesis", "--reference", str(other)])
