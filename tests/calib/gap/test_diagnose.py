"""calib diagnose end to end on small simulated datasets (3 s runs): the null case, the JSON contract,
and (slow) a withheld twin effect named by its category."""
from __future__ import annotations

import json

import pytest

from tests.calib.gap.conftest import simulated_dataset

RANKING_KEYS = {"effect", "category", "location", "parameters", "evidence", "shrink_train", "shrink_holdout"}
WHERE_KEYS = {"feature", "condition", "sensor", "measured", "simulated", "uncertainty", "significant"}


def test_the_baseline_itself_has_no_significant_gap_and_the_json_keeps_its_keys(cli, rig_datasets, tmp_path):
    code, out, err = cli("diagnose", rig_datasets["p6"], rig_datasets["p10"], "--holdout", rig_datasets["p8v8"],
                         "--bushings", "thesis-calibrated", "--candidates", "mass@knuckle.hub", "pressure_law",
                         "--workers", "1", "--replicates", "2", "--json", "--no-progress",
                         "--report", str(tmp_path / "report"))
    assert code == 0, err
    doc = json.loads(out)
    # synthetic truth: the datasets are the baseline rig (its preload 3e-4 off: another cycle sequence)
    assert doc["verdict"] == "no_significant_gap"
    # no gap: the diagnosis stops after the gap test (issue 16 item 8): the baseline's 2 x 3 runs and one
    # model-variant run per condition, no candidate fitted, nothing screened in the report (issue 20)
    assert doc["ranking"] == [] and doc["category_posterior"] == {} and doc["ambiguous_with"] == []
    assert doc["timing"]["simulations"] == 3 * 2 + 3
    assert doc["where"] and all(WHERE_KEYS <= set(w) for w in doc["where"])
    assert {w["condition"] for w in doc["where"]} == {"6 bar, 4 mm/s", "10 bar, 4 mm/s", "8 bar, 8 mm/s"}
    assert any(w["sensor"] == "ERA" for w in doc["where"]) and any(w["sensor"] == "a5" for w in doc["where"])
    assert (tmp_path / "report" / "gap_report.html").exists() and (tmp_path / "report" / "gap_map.png").exists()
    page = (tmp_path / "report" / "gap_report.html").read_text()
    assert "stopped after the gap test" in page and "No row is beyond the threshold" in page
    assert "Residual: the baseline agrees" in page


def test_gap_map_rows_name_the_mode_by_its_frequency_across_conditions():
    """Issue 20: gap-map labels 'ERA#0..7 not mapped to frequencies': a mode is one row labelled with its
    measured frequency, the same mode at another condition (numbered differently there) the same row."""
    from calib.gap.compare import Row
    from calib.gap.report import _row_labels

    rows = [Row("stick_mode_frequency", "a", "ERA", "stick_mode_frequency@ERA#0", "Hz", 31.47, 31.5, 0.01, -3.0),
            Row("stick_mode_damping", "a", "ERA", "stick_mode_damping@ERA#0", "", 0.006, 0.006, 1e-4, 0.0),
            Row("stick_mode_frequency", "b", "ERA", "stick_mode_frequency@ERA#2", "Hz", 31.45, 31.5, 0.01, -5.0),
            Row("peak_rod_force", "a", "F", "peak_rod_force@F", "N", 1000.0, 990.0, 5.0, 2.0)]
    labels, of = _row_labels(rows)
    assert labels[0] == "stick mode 31.5 Hz frequency" and of[("b", "stick_mode_frequency@ERA#2")] == labels[0]
    assert "stick mode 31.5 Hz damping" in labels and len(labels) == 3


@pytest.mark.slow
def test_a_withheld_bearing_is_named_an_added_mass(tmp_path):
    """Twin: a 3 kg ring (r 40 mm) on a 2e8 N/m seat at the hub node; the library candidate is a point mass."""
    from calib.gap.diagnose import DiagnosisSettings, diagnose
    from calib.inputs.rig_inputs import RigSelection
    from model.rig.effects.twins import BearingBody

    twin = (BearingBody("hub_bearing", "knuckle.hub", 3.0, 0.04, 2e8),)
    tr = [simulated_dataset(tmp_path / f"t{i}", p, v, effects=twin, seed=20 + i)
          for i, (p, v) in enumerate(((6e5, 4e-3), (10e5, 4e-3), (8e5, 8e-3)))]
    ho = [simulated_dataset(tmp_path / "h", 12e5, 6e-3, effects=twin, seed=30)]
    d = diagnose(tr, selection=RigSelection(bushings="thesis-calibrated"), holdout=ho, workers=1, progress=False,
                 candidates=["mass@knuckle.hub", "mount@JOINT_13", "stiffness@knuckle", "pad_compliance"],
                 settings=DiagnosisSettings(replicates=2))
    assert d.ranking[0].candidate.category == "added_mass"
    doc = d.to_dict()
    assert doc["ranking"] and all(RANKING_KEYS <= set(r) for r in doc["ranking"])
    assert all(isinstance(v, float) for r in doc["ranking"] for v in r["parameters"].values())
    assert abs(sum(doc["category_posterior"].values()) - 1.0) < 1e-9
    best = d.ranking[0]
    assert best.stage == "confirmed" and best.shrink_holdout > 0.5
    lo, hi = best.intervals()["effect.mass@knuckle.hub.mass"]
    assert lo < best.parameters()["effect.mass@knuckle.hub.mass"] < hi
