"""Bad input to calib diagnose: one line naming element, rule, value and fix; exit code 2; nothing written."""
from __future__ import annotations

import pytest

from calib.data.synthetic import write_synthetic_dataset


@pytest.fixture(scope="module")
def other_rig(tmp_path_factory):
    """A dataset of another rig: the synthetic layout (sensors inside Appendix C's plot box)."""
    d = tmp_path_factory.mktemp("other") / "ds"
    write_synthetic_dataset(d, duration=1.0)
    return str(d)


def test_dataset_of_another_rig(cli, other_rig, tmp_path):
    code, out, err = cli("diagnose", other_rig, "--report", str(tmp_path / "r"))
    assert code == 2 and out == ""
    assert err.startswith(f"calib: error: dataset {other_rig}: must be a measurement of rig 'thesis' (")
    assert "diagnose it against the rig it was measured on (--rig)" in err
    assert err.count("\n") == 1 and not (tmp_path / "r").exists()


def test_a_held_out_condition_must_not_be_a_training_one(cli, rig_datasets):
    code, _, err = cli("diagnose", rig_datasets["p6"], "--holdout", rig_datasets["p6"])
    assert code == 2
    assert "must be given once" in err or "a held-out condition must not be a training one" in err


def test_repeated_condition(cli, rig_datasets, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(rig_datasets["p6"], copy)
    code, _, err = cli("diagnose", rig_datasets["p6"], str(copy))
    assert code == 2
    assert f"calib: error: dataset {copy}: every dataset must be its own operating condition, got '6 bar, 4 mm/s " in err


def test_unknown_candidate(cli, rig_datasets):
    code, _, err = cli("diagnose", rig_datasets["p6"], "--candidates", "mass@moon")
    assert code == 2
    assert err.startswith("calib: error: --candidates: must name candidates of rig 'thesis', got ['mass@moon']; "
                          "choose from [")


def test_contradictory_options(cli, rig_datasets):
    code, _, err = cli("diagnose", rig_datasets["p6"], "--targets", "targets/rig_4mms_8bar.toml")
    assert code == 2
    assert err.startswith("calib: error: --targets: excludes DATASET, --holdout and --report (published numbers, no "
                          "data), got [")
    code, _, err = cli("diagnose", rig_datasets["p6"], "--use", "ods_mode_a")
    assert code == 2 and err.startswith("calib: error: --use: selects targets of --targets")


def test_missing_dataset_and_bad_replicates(cli, rig_datasets, tmp_path):
    code, _, err = cli("diagnose", str(tmp_path / "nothing"))
    assert code == 2 and "dataset" in err and err.count("\n") == 1
    code, _, err = cli("diagnose", rig_datasets["p6"], "--replicates", "1")
    assert code == 2
    assert err == "calib: error: --replicates: must be >= 2 (the model's spread needs two runs), got 1; use 3\n"


def test_unknown_bushing_set(cli, rig_datasets):
    code, _, err = cli("diagnose", rig_datasets["p6"], "--bushings", "soft")
    assert code == 2 and "bushings: must be one of ['nominal', 'thesis-calibrated'], got 'soft'" in err


def test_set_moves_the_baseline_and_counts_as_calibrated():
    """--set on a diagnosis: applied over the bushing set with its unit, echoed in the source, and a
    bushing stiffness moved by more than 1 % is regularized toward its value like a parameter set's."""
    from calib.gap.inputs import load_baseline
    from calib.inputs.rig_inputs import RigSelection
    from model.rig.spec.params import get_parameter

    b = load_baseline(RigSelection("thesis", "thesis-calibrated", overrides={"bushing.B4.k.y": "700 N/mm"}), "switch")
    assert get_parameter(b.spec, "bushing.B4.k.y")[0] == pytest.approx(7e5)   # 700 N/mm in SI, exact
    assert b.calibrated == ("bushing.B4.k.y",) and "--set bushing.B4.k.y" in b.source


def test_set_refuses_a_bare_number_and_the_operating_condition(cli, rig_datasets):
    code, _, err = cli("diagnose", rig_datasets["p6"], "--set", "bushing.B4.k.y=700")
    assert code == 2 and err.startswith("calib: error: --set bushing.B4.k.y: needs a unit")
    code, _, err = cli("diagnose", rig_datasets["p6"], "--set", "drive.speed=2 mm/s")
    assert code == 2 and err == ("calib: error: --set/--parameters: must not set the operating condition (it comes "
                                 "from each dataset), got ['drive.speed']; drop those paths; the datasets' pressure "
                                 "and speed are used\n")
