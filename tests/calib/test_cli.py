"""The study CLI end to end on a small 3-DOF study, with --json documents in SI."""
import json
from pathlib import Path

import pytest

from tests.calib.conftest import small_study

MODES = ["stick_mode_1_frequency", "stick_mode_2_frequency", "slip_drivetrain_frequency", "slip_brake_frequency"]


@pytest.fixture
def stored(tmp_path, cli):
    url = f"sqlite:///{tmp_path / 'cli.db'}"
    path = small_study(tmp_path, name="cli_study", n_trials=60, parameters=("k1", "k3", "m3"), use=MODES)
    code, out, err = cli("study", "run", str(path), "--storage", url, "--no-progress", "--json")
    assert code == 0, err
    return url, json.loads(out), tmp_path


def test_run_json_reports_the_recovered_values(stored):
    _, doc, _ = stored
    # synthetic truth of targets/three_dof_synthetic.toml: k1 x1.5 of the thesis's 1.5006e6 N/m
    assert doc["best_values_si"]["k1"] == pytest.approx(2250900.360144057, rel=1e-6)
    assert doc["study"]["n_evaluations"] == doc["n_evaluations_total"]


def test_status_list_compare(stored, cli):
    url, _, _ = stored
    code, out, _ = cli("study", "status", "cli_study", "--storage", url, "--json")
    status = json.loads(out)["studies"][0]
    assert code == 0 and status["method"] == "least_squares" and status["budget_n_trials"] == 60
    code, out, _ = cli("study", "list", "--storage", url, "--json")
    assert [s["study"] for s in json.loads(out)["studies"]] == ["cli_study"]
    code, out, _ = cli("compare", "cli_study", "--storage", url, "--json")
    rows = {r["path"]: r for r in json.loads(out)["parameters"]}
    assert rows["k3"]["ratio"] == pytest.approx(0.7, rel=1e-6)  # truth k3 x0.7
    assert rows["m1"]["ratio"] == 1.0 and rows["m1"]["free"] is False


def test_compare_against_parameter_set_file(stored, cli):
    url, _, tmp = stored
    f = tmp / "set.toml"
    f.write_text('[parameter_set]\nname = "stiff"\n[parameters]\nk1 = "3000 N/mm"\n')
    code, out, err = cli("compare", "cli_study", "--storage", url, "--against", str(f), "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert "stiff" in doc["sets"]
    k1 = next(r for r in doc["parameters"] if r["path"] == "k1")
    assert k1["stiff"] == 3.0e6  # 3000 N/mm in SI
    f.write_text('[parameters]\nk1 = "3000 kg"\n')
    code, _, err = cli("compare", "cli_study", "--storage", url, "--against", str(f))
    assert code == 2 and "set.toml:2" in err


def test_report_writes_self_contained_html_and_markdown(stored, cli):
    url, _, tmp = stored
    code, out, err = cli("report", "cli_study", "--storage", url, "--out", str(tmp / "rep"), "--json")
    assert code == 0, err
    doc = json.loads(out)
    html = Path(doc["html"]).read_text()
    assert html.count("data:image/png;base64,") == 4 and "<table>" in html  # convergence, residuals, heatmaps, modes
    md = Path(doc["markdown"]).read_text()
    assert "## Identifiability" in md and "All fitted targets are met" in md


def test_sensitivity_command(cli, tmp_path):
    path = small_study(tmp_path, name="sens", parameters=("k1", "k3", "m3"), use=MODES)
    code, out, _ = cli("sensitivity", str(path), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["rank"] == 3 and doc["method"] == "local"
    code, out, _ = cli("sensitivity", str(path), "--method", "morris", "--samples", "4", "--json")
    assert code == 0 and len(json.loads(out)["mu_star"]) == 4


def test_sensitivity_at_a_stored_optimum(stored, cli):
    url, _, tmp = stored
    code, out, err = cli("sensitivity", str(tmp / "cli_study.toml"), "--at", "cli_study", "--storage", url, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["at"] == "best trial of cli_study"
    assert doc["values_si"]["k3"] == pytest.approx(2.1e6, rel=1e-6)  # truth k3 x0.7 of 3e6 N/m


def test_status_of_missing_storage_is_an_error(cli, tmp_path):
    code, _, err = cli("study", "status", "--storage", f"sqlite:///{tmp_path / 'none.db'}")
    assert code == 2 and "no such database file" in err and not (tmp_path / "none.db").exists()


def test_pareto_study_with_two_workers_and_its_report(tmp_path, cli):
    url = f"sqlite:///{tmp_path / 'p.db'}"
    path = small_study(tmp_path, name="pareto", method="optuna-nsga2", n_trials=40, use=MODES,
                       settings="settings = { population_size = 8 }")
    code, out, err = cli("study", "run", str(path), "--storage", url, "--workers", "2", "--no-progress", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["study"]["n_evaluations"] == 40  # the budget is exact with parallel workers
    assert doc["pareto_front"]  # groups "stick" and "slip" of the synthetic targets
    code, out, err = cli("report", "pareto", "--storage", url, "--out", str(tmp_path / "r"), "--json")
    assert code == 0, err
    assert Path(json.loads(out)["html"]).read_text().count("data:image/png;base64,") == 5  # + Pareto front


def test_failed_evaluations_leave_no_traceback_on_stderr(tmp_path, cli):
    # failures forced by a brake damping c3 up to 1e6 N*s/m: above ~5e4 N*s/m the slip brake mode is overdamped
    # (measured: 'slip brake mode not found'), so its damping-ratio target cannot be computed; recorded,
    # counted in the budget, no traceback. (Negative stiffness bounds, used here before, are refused now.)
    path = small_study(tmp_path, name="fails", method="optuna-random", n_trials=15, parameters=("k1", "c3"),
                       use=MODES + ["slip_brake_damping_ratio"])
    path.write_text(path.read_text().replace('bounds = ["5 N*s/m", "500 N*s/m"]', 'bounds = ["5 N*s/m", "1e6 N*s/m"]'))
    code, out, err = cli("study", "run", str(path), "--storage", f"sqlite:///{tmp_path / 'f.db'}", "--no-progress",
                         "--json")
    doc = json.loads(out)
    assert code == 0 and "Traceback" not in err
    assert doc["n_failed_total"] > 0 and doc["study"]["n_evaluations"] == 15


def test_status_says_state_dates_and_met(stored, cli):
    import optuna

    url, _, _ = stored
    code, out, _ = cli("study", "status", "cli_study", "--storage", url, "--json")
    row = json.loads(out)["studies"][0]
    # least squares converges on the recovery study before its budget of 60 (synthetic truth inside the
    # bounds): complete, every target met
    assert row["state"] == "complete" and row["state_reason"].startswith("optimizer finished: converged")
    assert row["started"] <= row["last_activity"] and row["unmet"] == [] and set(row["met"]) == set(MODES)
    code, text, _ = cli("study", "list", "--storage", url)
    assert text.startswith(f"cli_study: complete, {row['n_evaluations']}/60 evaluations (0 failed)") and "met 4/4" in text
    # the objective is named for optuna-dashboard
    assert optuna.load_study(study_name="cli_study", storage=url).metric_names == ["chi_square_cost"]


def test_state_of_a_study_a_crash_left_running(tmp_path):
    """A running trial is live while its owner's heartbeat is (calib.study.trial_store.live_trials, the one
    definition, also used to retry dead trials); without a live heartbeat it is one a crash left."""
    import optuna
    import sqlalchemy as sa

    from calib.study.storage import DEFINITION_ATTRS, open_storage
    from calib.study.stored import study_row
    from calib.study.trial_store import create_study_rows, rdb_backend, trials_for

    url = f"sqlite:///{tmp_path / 'r.db'}"
    storage = open_storage(url)
    create_study_rows(storage, "crashed", ["minimize"], {**{k: "x" for k in DEFINITION_ATTRS}, "n_trials": 10})
    study = optuna.load_study(study_name="crashed", storage=storage)
    trials_for(study).claim()                     # a trial RUNNING with a fresh heartbeat
    assert study_row(study)["state"] == "running" and study_row(study)["n_live"] == 1
    with rdb_backend(study).engine.begin() as conn:   # its owner died an hour ago
        conn.execute(sa.text("UPDATE trial_heartbeats SET heartbeat = datetime('now', '-1 hour')"))
    assert study_row(study)["state"] == "interrupted" and study_row(study)["n_live"] == 0
    study.ask()                                   # RUNNING without any heartbeat: left by a process that died
    assert study_row(study)["n_live"] == 0


def test_run_text_leads_with_the_targets_and_the_parameter_changes_and_worker_says_the_same(tmp_path, cli):
    """issue 20: the terminal output led with the chi-square cost and bare values; now it leads, as the
    report does, with the targets (met?, model, target, sd distance) and nominal -> calibrated with the ratio,
    in the engineer's units; 'study worker' printed SI where 'run' printed N/mm: one presenter for both."""
    url = f"sqlite:///{tmp_path / 'text.db'}"
    path = small_study(tmp_path, name="text_study", n_trials=60, parameters=("k1", "k3", "m3"), use=MODES)
    code, out, err = cli("study", "run", str(path), "--storage", url, "--no-progress")
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("study text_study: 4 of 4 fitted targets met within 1 sd (converged, least_squares; ")
    assert lines[1].split() == ["target", "model", "target", "1", "sd", "distance", "met?"]
    rows = {line.split()[0]: line.split() for line in lines[2:6]}
    assert set(rows) == set(MODES) and all(r[-1] == "yes" and r[2] == "Hz" for r in rows.values())
    assert lines[6] == "parameters (nominal -> calibrated):"
    params = {line.split()[0]: line.split() for line in lines[8:11]}
    # synthetic truth (targets/three_dof_synthetic.toml): k1 x1.5 of 1500.6 N/mm, k3 x0.7 of 3000 N/mm, m3 x1.2
    assert params["k1"] == ["k1", "1500.6", "N/mm", "->", "2250.9", "N/mm", "x1.500"]
    assert params["k3"] == ["k3", "3000", "N/mm", "->", "2100", "N/mm", "x0.700"]
    assert params["m3"][-1] == "x1.200"
    assert lines[-1] == (f"next: calib report text_study --storage {url} ; calib study export text_study --storage {url} "
                         "--out text_study_calibrated.toml")
    code, worker, err = cli("study", "worker", "text_study", "--storage", url, "--no-progress")
    assert code == 0, err
    assert worker.splitlines()[8:11] == lines[8:11]      # the same presenter: N/mm, not SI


def test_run_json_has_the_targets_and_parameters_in_si_with_their_units(stored):
    _, doc, _ = stored
    rows = {r["name"]: r for r in doc["targets"]}
    assert set(rows) == set(MODES) and all(r["unit_si"] == "Hz" and r["met"] for r in rows.values())
    k3 = next(r for r in doc["parameters"] if r["path"] == "k3")
    assert k3["unit_si"] == "N/m" and k3["nominal_si"] == 3.0e6 and k3["ratio"] == pytest.approx(0.7, rel=1e-6)
    assert doc["units_si"]["k3"] == "N/m" and doc["n_targets_met"] == doc["n_targets_fitted"] == 4


def test_export_refuses_to_overwrite_the_studys_own_file(stored, cli):
    """The hint used to suggest '--out NAME.toml', which next to the study file is the study file itself."""
    url, _, tmp = stored
    own = tmp / "cli_study.toml"
    before = own.read_text()
    code, _, err = cli("study", "export", "cli_study", "--storage", url, "--out", str(own))
    assert code == 2 and err == (f"calib: error: --out: must not be the study's own study or target file, got '{own}'; "
                                 "write e.g. --out cli_study_calibrated.toml\n")
    assert own.read_text() == before
