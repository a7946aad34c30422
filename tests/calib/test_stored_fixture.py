"""A study database stored by older code (tests/fixtures/stored_study, made before issue 18's moves)
still resumes, lists, reports its status and exports: stored studies outlive the code's layout."""
from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import pytest

FIXTURE = Path(__file__).resolve().parents[1] / "fixtures" / "stored_study" / "studies_3dof.db"
# (study, stored evaluations, resume total, best cost after the resume): the costs are what commit
# 3d97a69's code printed for the same resume (README.md beside the fixture); both are deterministic
# (one driver, samplers seeded by trial number). rel 1e-6: the cost is a sum of squared residuals of
# eigen-analyses, so it carries ~1e-12 of BLAS-kernel noise; 1e-6 still catches any changed trial.
CASES = [("three_dof_pareto", 10, 14, 728.30998108582),
         ("three_dof_recovery", 12, 18, 95.85381531365394)]


@pytest.fixture
def stored(tmp_path):
    """A copy of the fixture whose study files stand where the copy says they are: resume needs the
    study file unchanged at its recorded path, and the recorded paths are those of the machine that
    made the fixture. Each stored text is written back as the user's file (in tmp_path/studies and
    tmp_path/targets, as the study files' ``../targets/`` expects) and its path recorded anew."""
    db = tmp_path / "old.db"
    shutil.copyfile(FIXTURE, db)
    with sqlite3.connect(db) as conn:
        rows = conn.execute("SELECT study_id, key, value_json FROM study_user_attributes "
                            "WHERE key IN ('spec_path', 'spec_text', 'targets_path', 'targets_text')").fetchall()
        attrs: dict[int, dict] = {}
        for study_id, key, value in rows:
            attrs.setdefault(study_id, {})[key] = json.loads(value)
        for study_id, a in attrs.items():
            for kind, folder in (("spec", "studies"), ("targets", "targets")):
                path = tmp_path / folder / Path(a[f"{kind}_path"]).name
                path.parent.mkdir(exist_ok=True)
                path.write_text(a[f"{kind}_text"], encoding="utf-8")
                conn.execute("UPDATE study_user_attributes SET value_json = ? WHERE study_id = ? AND key = ?",
                             (json.dumps(str(path)), study_id, f"{kind}_path"))
    return f"sqlite:///{db}"


def _json(cli, *argv):
    code, out, err = cli(*argv, "--json")
    assert code == 0, err
    return json.loads(out)


@pytest.mark.parametrize("name, stored_n, total, best", CASES)
def test_resume_of_a_study_stored_before_the_change(cli, stored, name, stored_n, total, best):
    before = {s["study"]: s for s in _json(cli, "study", "status", "--storage", stored)["studies"]}
    assert before[name]["n_evaluations"] == stored_n
    done = _json(cli, "study", "resume", name, "--n-trials", str(total), "--no-progress", "--storage", stored)
    assert done["n_evaluations_total"] == total
    assert done["n_evaluations_run"] == total - stored_n
    assert done["best_cost"] == pytest.approx(best, rel=1e-6)
    after = _json(cli, "study", "status", name, "--storage", stored)["studies"][0]
    assert after["n_evaluations"] == total and after["n_failed_evaluations"] == 0
    assert after["best_cost"] == pytest.approx(min(best, before[name]["best_cost"]), rel=1e-6)


def test_list_and_export_of_the_stored_fixture(cli, stored, tmp_path):
    listed = _json(cli, "study", "list", "--storage", stored)
    names = {s.get("study", s.get("name")) for s in listed["studies"]}
    assert names == {"three_dof_pareto", "three_dof_recovery"}
    out = tmp_path / "best.toml"
    code, _, err = cli("study", "export", "three_dof_recovery", "--storage", stored, "--out", str(out))
    assert code == 0, err
    import tomllib
    exported = tomllib.loads(out.read_text())
    assert exported["parameter_set"]["study"] == "three_dof_recovery"
    assert exported["parameter_set"]["best_cost"] == "317.992"   # the stored best (12 evaluations), 6 digits
    assert set(exported["parameters"]) == {"k1", "k3", "c1", "c3", "m3", "friction.mag"}


@pytest.fixture
def builds(monkeypatch):
    """Counts model builds (the compile of a study's model, :func:`calib.models.build_model` as the
    study reader calls it)."""
    import calib.study.spec as spec

    calls = []
    real = spec.build_model

    def counting(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(spec, "build_model", counting)
    return calls


@pytest.mark.parametrize("argv, n", [
    (("study", "resume", "three_dof_recovery", "--n-trials", "13", "--no-progress"), 1),
    (("study", "status", "three_dof_recovery"), 0),
    (("study", "list"), 0),
    (("study", "export", "three_dof_recovery", "--out", "{tmp}/best.toml"), 1),
    (("compare", "three_dof_recovery"), 1),   # compare evaluates the model: built once, for both points
])
def test_a_command_builds_the_model_at_most_once(cli, stored, builds, tmp_path, argv, n):
    code, _, err = cli(*(a.format(tmp=tmp_path) for a in argv), "--storage", stored)
    assert code == 0, err
    assert len(builds) == n, f"{' '.join(argv[:2])} built the model {len(builds)} times: {builds}"


def test_settings_and_workers_are_checked_once(cli, stored, monkeypatch):
    # the settings when the study is read, the worker count before the storage is touched; the driver
    # does not check them again (calib.study.calibrate.drive)
    import calib.optimize as optimize
    import calib.study.calibrate as calibrate_mod
    import calib.study.runner as runner

    calls = {"settings": 0, "workers": 0}

    def counted(kind, real):
        def wrapper(*args, **kwargs):
            calls[kind] += 1
            return real(*args, **kwargs)
        return wrapper

    settings = counted("settings", optimize.check_settings)
    workers = counted("workers", optimize.check_workers)
    for module in (optimize, calibrate_mod):
        monkeypatch.setattr(module, "check_settings", settings)
        monkeypatch.setattr(module, "check_workers", workers)
    monkeypatch.setattr(runner, "check_workers", workers)
    code, _, err = cli("study", "resume", "three_dof_pareto", "--n-trials", "11", "--no-progress", "--storage", stored)
    assert code == 0, err
    assert calls == {"settings": 1, "workers": 1}
