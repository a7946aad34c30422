"""A corpus of malformed study and target files: one clear line on stderr, exit 2, no traceback, no storage."""
from __future__ import annotations

import subprocess

import pytest

from tests.calib.conftest import cli_command

GOOD_TARGETS = """[target_set]
name = "t"

[[targets]]
name = "f1"
feature = "stick_mode_1_frequency"
value = "11.5 Hz"
uncertainty = "0.06 Hz"
"""

GOOD_STUDY = """[study]
name = "bad"
seed = 1

[model]
name = "3dof"

[targets]
file = "targets.toml"

[[parameters]]
path = "k1"
bounds = ["3e5 N/m", "1.5e7 N/m"]
scale = "log"

[optimizer]
method = "least_squares"
n_trials = 10
"""


def _mutate(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


# name -> (study text, targets text, words the message must contain)
CORPUS = {
    "toml_syntax": (GOOD_STUDY.replace('seed = 1', 'seed = = 1'), GOOD_TARGETS, ["must be valid TOML", ":3"]),
    "unknown_top_key": (GOOD_STUDY + "\n[extra]\na = 1\n", GOOD_TARGETS, ["unknown key(s)", "extra"]),
    "missing_optimizer": (GOOD_STUDY.split("[optimizer]")[0], GOOD_TARGETS, ["missing required key(s)", "optimizer"]),
    "bad_study_name": (_mutate(GOOD_STUDY, 'name = "bad"', 'name = "bad name!"'), GOOD_TARGETS, ["study.name", ":2"]),
    "unknown_model": (_mutate(GOOD_STUDY, 'name = "3dof"', 'name = "rig2"'), GOOD_TARGETS, ["model 'rig2'", ":6"]),
    "unknown_path": (_mutate(GOOD_STUDY, 'path = "k1"', 'path = "k9"'), GOOD_TARGETS, ["parameter 'k9'", ":12"]),
    "bounds_no_unit": (_mutate(GOOD_STUDY, '"3e5 N/m", "1.5e7 N/m"', '3e5, 1.5e7'), GOOD_TARGETS,
                       ["needs a unit compatible with N/m", ":13"]),
    "bounds_wrong_dimension": (_mutate(GOOD_STUDY, '"3e5 N/m"', '"3e5 kg"'), GOOD_TARGETS,
                               ["unit must be compatible with N/m", ":13"]),
    "bounds_reversed": (_mutate(GOOD_STUDY, '"3e5 N/m", "1.5e7 N/m"', '"1.5e7 N/m", "3e5 N/m"'), GOOD_TARGETS,
                        ["lower < upper", ":11"]),
    "nominal_outside": (_mutate(GOOD_STUDY, '"3e5 N/m", "1.5e7 N/m"', '"3e6 N/m", "1.5e7 N/m"'), GOOD_TARGETS,
                        ["must lie within the bounds", ":13"]),
    "log_nonpositive": (_mutate(GOOD_STUDY, '"3e5 N/m", "1.5e7 N/m"', '"0 N/m", "1.5e7 N/m"'), GOOD_TARGETS,
                        ["log-scale parameter needs lower > 0"]),
    "bad_scale": (_mutate(GOOD_STUDY, 'scale = "log"', 'scale = "exp"'), GOOD_TARGETS, ["scale", ":14"]),
    "tie_unknown_leader": (GOOD_STUDY + '\n[ties]\n"k3" = "k5"\n', GOOD_TARGETS, ["the leader must be a free parameter"]),
    "unknown_method": (_mutate(GOOD_STUDY, 'method = "least_squares"', 'method = "simplex"'), GOOD_TARGETS,
                       ["optimizer.method", "simplex", ":17"]),
    "zero_budget": (_mutate(GOOD_STUDY, "n_trials = 10", "n_trials = 0"), GOOD_TARGETS, ["optimizer.n_trials", ":18"]),
    "unknown_setting": (GOOD_STUDY + "settings = { multistart = 3 }\n", GOOD_TARGETS, ["allowed keys", "multistart"]),
    "missing_targets_file": (_mutate(GOOD_STUDY, 'file = "targets.toml"', 'file = "nope.toml"'), GOOD_TARGETS,
                             ["targets.file", ":9"]),
    "bad_storage_url": (_mutate(GOOD_STUDY, "seed = 1", 'seed = 1\nstorage = "not a url"'), GOOD_TARGETS,
                        ["must be a SQLAlchemy URL"]),
    "negative_regularization": (GOOD_STUDY + "\n[regularization]\nweight = -1\n", GOOD_TARGETS,
                                ["regularization.weight", ":21"]),
    "target_feature_unknown": (GOOD_STUDY, _mutate(GOOD_TARGETS, '"stick_mode_1_frequency"', '"mode_a_frequency"'),
                               ["feature must be one the model computes", "targets.toml:4"]),
    "target_no_unit": (GOOD_STUDY, _mutate(GOOD_TARGETS, '"11.5 Hz"', '11.5'),
                       ["uncertainty must have the dimension of the value", "targets.toml:8"]),
    "target_wrong_dimension": (GOOD_STUDY, _mutate(GOOD_TARGETS, '"11.5 Hz"', '"11.5 N"').replace('"0.06 Hz"', '"0.06 N"'),
                               ["unit must be compatible with Hz", "targets.toml:4"]),
    "target_zero_uncertainty": (GOOD_STUDY, _mutate(GOOD_TARGETS, '"0.06 Hz"', '"0 Hz"'),
                                ["uncertainty must be > 0", "targets.toml:8"]),
    "target_negative_weight": (GOOD_STUDY, GOOD_TARGETS + "weight = -2\n", ["weight must be a finite number >= 0", ":9"]),
    "target_duplicate_name": (GOOD_STUDY, GOOD_TARGETS + GOOD_TARGETS.split("\n", 3)[3], ["names must be unique"]),
    "target_unknown_key": (GOOD_STUDY, GOOD_TARGETS + 'sigma = "1 Hz"\n', ["unknown key(s)", "sigma", "targets.toml:4"]),
    "target_empty": (GOOD_STUDY, 'targets = []\n[target_set]\nname = "x"\n', ["non-empty array of tables"]),
    "casadi_without_symbolic_feature": (
        _mutate(GOOD_STUDY, 'method = "least_squares"', 'method = "casadi"'),
        _mutate(GOOD_TARGETS, '"stick_mode_1_frequency"', '"peak_friction_force"').replace('"11.5 Hz"', '"3000 N"')
        .replace('"0.06 Hz"', '"10 N"'), ["every fitted target needs a symbolic feature"]),
    "pareto_one_group": (_mutate(GOOD_STUDY, 'method = "least_squares"', 'method = "optuna-nsga2"'), GOOD_TARGETS,
                         ["needs targets in at least two groups"]),
}


def test_corpus_is_large_enough():
    assert len(CORPUS) >= 15


@pytest.mark.parametrize("case", sorted(CORPUS))
def test_malformed_file_gets_one_clear_line_and_exit_2(case, tmp_path, cli, monkeypatch):
    study, targets, words = CORPUS[case]
    (tmp_path / "study.toml").write_text(study)
    (tmp_path / "targets.toml").write_text(targets)
    db = tmp_path / "db" / "studies.db"
    monkeypatch.setenv("CALIB_STORAGE", f"sqlite:///{db}")  # the storage a valid file would have used
    code, out, err = cli("study", "run", str(tmp_path / "study.toml"), "--no-progress")
    assert code == 2, (out, err)
    assert "Traceback" not in err
    assert err.startswith("calib: error: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err, (w, err)
    assert not db.exists() and not db.parent.exists()


def test_malformed_file_in_subprocess_has_no_traceback(tmp_path):
    study, targets, _ = CORPUS["bounds_no_unit"]
    (tmp_path / "study.toml").write_text(study)
    (tmp_path / "targets.toml").write_text(targets)
    db = tmp_path / "x.db"
    proc = subprocess.run(cli_command("study", "run", str(tmp_path / "study.toml"), "--storage", f"sqlite:///{db}"),
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and not db.exists()
    assert "parameter 'k1' bounds" in proc.stderr


def test_missing_study_file(cli, tmp_path):
    code, _, err = cli("study", "run", str(tmp_path / "none.toml"))
    assert code == 2 and "must exist and be a file" in err
