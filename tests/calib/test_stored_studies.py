"""A stored study is data that strangers sharing the database may write: a worker rebuilds it from its
texts without touching files; a study is created in one transaction; a half-created one (left by an
older version, or by a kill inside Optuna's own create_study) is named, listed and deletable; and
``calib study delete`` refuses a study in use."""
from __future__ import annotations

import os
import re
import tempfile

import optuna
import pytest
from optuna.trial import TrialState

from calib.study.runner import join_study, run_study
from calib.study.storage import count_evaluations, open_storage
from calib.study.spec import parse_study, read_study_file
from core.errors import InputError
from tests.calib.conftest import SYNTHETIC, small_study

MODES = ["stick_mode_1_frequency", "stick_mode_2_frequency", "slip_drivetrain_frequency", "slip_brake_frequency"]


@pytest.fixture(autouse=True)
def _quiet():
    optuna.logging.set_verbosity(optuna.logging.WARNING)


def _tree(*folders) -> set:
    return {str(p) for folder in folders for p in folder.rglob("*")}


def test_a_worker_writes_no_file_whatever_path_the_stored_study_names(tmp_path, monkeypatch):
    """The stored study file is edited by someone with write access to the database: its target file
    becomes an absolute path outside any folder, then a '..' path climbing out. The worker rebuilds the
    study from the stored texts (the targets it evaluates are the stored ones) and writes no file:
    not there, not in a temporary folder, not in its working folder."""
    url = f"sqlite:///{tmp_path / 'w.db'}"
    spec = read_study_file(small_study(tmp_path, name="planted", method="optuna-random", n_trials=3, use=MODES),
                           storage=url)
    study, _ = run_study(spec)
    outside, cwd = tmp_path / "outside", tmp_path / "cwd"
    outside.mkdir()
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    temp = tempfile.gettempdir()
    depth = "../" * (len((cwd / "x").resolve().parts) + 2)
    for planted in (str(outside / "planted.toml"), depth + str(outside / "climbed.toml").lstrip("/")):
        text = re.sub(r'file = ".*"', f'file = "{planted}"', study.user_attrs["spec_text"])
        study.set_user_attr("spec_text", text)
        study.set_user_attr("n_trials", count_evaluations(study) + 2)
        before, temp_before = _tree(outside, cwd, tmp_path), set(os.listdir(temp))
        _, result = join_study("planted", url)
        assert result.n_evaluations_run == 2 and result.status == "budget_exhausted"
        assert _tree(outside, cwd, tmp_path) == before and not (outside / "planted.toml").exists()
        assert {n for n in set(os.listdir(temp)) - temp_before if n.startswith("calib-worker")} == set()


def test_parse_study_reads_no_file(tmp_path):
    """The pure door: a study from its texts alone, at names that do not exist."""
    text = small_study(tmp_path, name="texts", use=MODES).read_text()
    spec = parse_study(text, SYNTHETIC.read_text(), path="nowhere/texts.toml", targets_path="nowhere/targets.toml")
    assert spec.name == "texts" and spec.targets_text == SYNTHETIC.read_text() and spec.path == "nowhere/texts.toml"
    with pytest.raises(InputError, match=r"^target 'x' \(nowhere/targets.toml:1\): missing required key"):
        parse_study(text, '[[targets]]\nname = "x"\n', path="nowhere/texts.toml", targets_path="nowhere/targets.toml")


def test_a_stored_study_without_its_texts_is_refused_in_one_line(tmp_path, cli):
    url = f"sqlite:///{tmp_path / 't.db'}"
    study, _ = run_study(read_study_file(small_study(tmp_path, name="notext", n_trials=2, use=MODES), storage=url))
    study.set_user_attr("targets_text", None)
    code, _, err = cli("study", "worker", "notext", "--storage", url, "--no-progress")
    assert code == 2 and err.count("\n") == 1, err
    assert "study 'notext': has no stored definition" in err and "calib study delete notext" in err


def _half_created(url: str, name: str) -> None:
    """What a kill inside Optuna's own create_study left: the row and its direction, no attributes."""
    optuna.create_study(storage=open_storage(url), study_name=name)


def test_creating_a_study_is_one_transaction(tmp_path, monkeypatch):
    """An attribute that fails to serialize mid-way leaves no study at all (Optuna's create_study commits
    the row first and then one transaction per attribute)."""
    import json

    from calib.study.storage import create_study

    url = f"sqlite:///{tmp_path / 'a.db'}"
    spec = read_study_file(small_study(tmp_path, name="atomic", n_trials=2, use=MODES), storage=url)
    storage = open_storage(url)
    real = json.dumps
    monkeypatch.setattr(json, "dumps", lambda v, *a, **k: (_ for _ in ()).throw(OSError("killed"))
                        if v == spec.seed else real(v, *a, **k))
    with pytest.raises(OSError):
        create_study(storage, spec, spec.problem, False)
    monkeypatch.setattr(json, "dumps", real)
    assert optuna.get_all_study_summaries(storage, include_best_trial=False) == []
    study = create_study(storage, spec, spec.problem, False)
    assert study.user_attrs["seed"] == spec.seed and study.user_attrs["spec_text"] == spec.text


def test_a_half_created_study_is_named_listed_and_deletable(tmp_path, cli):
    url = f"sqlite:///{tmp_path / 'h.db'}"
    path = small_study(tmp_path, name="half", n_trials=3, use=MODES)
    _half_created(url, "half")
    for argv in (["study", "resume", "half"], ["study", "worker", "half"], ["study", "export", "half", "--out",
                 str(tmp_path / "x.toml")], ["report", "half", "--out", str(tmp_path / "r")], ["compare", "half"]):
        code, _, err = cli(*argv, "--storage", url)
        assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, (argv, err)
        assert "study 'half': has no stored definition" in err and f"calib study delete half --storage {url}" in err
    code, out, err = cli("study", "list", "--storage", url)
    assert code == 0 and out.startswith("half: half-created,"), (out, err)
    code, out, _ = cli("study", "status", "half", "--storage", url)
    assert code == 0 and "calib study delete half" in out
    code, _, err = cli("study", "run", str(path), "--storage", url, "--no-progress")
    assert code == 2 and "already exists" in err and "calib study delete half" in err
    code, out, _ = cli("study", "delete", "half", "--storage", url)
    assert code == 0 and out.strip() == (f"deleted study 'half' from {url}: a half-created study (no definition), "
                                         "0 trials (0 complete), 0 driver records")
    code, _, err = cli("study", "run", str(path), "--storage", url, "--no-progress")
    assert code == 0, err
    assert count_evaluations(optuna.load_study(study_name="half", storage=open_storage(url))) == 3


def test_delete_refuses_a_study_in_use_unless_forced(tmp_path, cli):
    from calib.study.leases import driver_lease
    from calib.study.trial_store import trials_for

    url = f"sqlite:///{tmp_path / 'd.db'}"
    study, _ = run_study(read_study_file(small_study(tmp_path, name="busy", n_trials=3, use=MODES), storage=url))
    with driver_lease(study, "least_squares"):   # a sequential driver runs
        code, _, err = cli("study", "delete", "busy", "--storage", url)
        assert code == 2 and err.count("\n") == 1
        assert "study 'busy' (" not in err and "is in use (a sequential driver holds its lease)" in err
        assert "--force deletes it anyway" in err
    study.set_user_attr("n_trials", 5)
    trials_for(study).claim()                      # a trial running with a live heartbeat
    code, _, err = cli("study", "delete", "busy", "--storage", url, "--json")
    assert code == 2 and "is in use (1 trial(s) running with live heartbeats)" in err
    code, out, _ = cli("study", "delete", "busy", "--storage", url, "--json", "--force")
    import json

    doc = json.loads(out)
    assert code == 0 and (doc["n_trials"], doc["n_complete"], doc["n_live"], doc["forced"]) == (4, 3, 1, True)
    assert doc["n_drivers"] == 1 and doc["half_created"] is False
    assert optuna.get_all_study_summaries(open_storage(url), include_best_trial=False) == []
    code, _, err = cli("study", "delete", "busy", "--storage", url)
    assert code == 2 and "study 'busy': must exist in the storage" in err


def test_a_driver_whose_study_is_deleted_stops_in_one_line(tmp_path):
    """Deleted under a running driver (delete --force): the driver's next claim says so, it does not go
    on writing trials of a study that no longer exists."""
    from calib.study.storage_faults import StorageFault
    from calib.study.trial_store import trials_for

    url = f"sqlite:///{tmp_path / 'g.db'}"
    study, _ = run_study(read_study_file(small_study(tmp_path, name="gone", method="optuna-random", n_trials=2,
                                                     use=MODES), storage=url))
    trials = trials_for(study)
    optuna.delete_study(study_name="gone", storage=open_storage(url))
    with pytest.raises(StorageFault, match=r"the database file or the study was deleted .*study 'gone' was deleted"):
        trials.claim()
    assert not any(t.state == TrialState.RUNNING for s in optuna.get_all_study_summaries(open_storage(url), False)
                   for t in optuna.load_study(study_name=s.study_name, storage=open_storage(url)).trials)
