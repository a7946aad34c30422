"""Parameter sets as files, display units and rig overrides with units (issue 13 items 1-2)."""
from __future__ import annotations

import json
import re

import pytest

from calib.present.display import display_units
from core.errors import InputError


def test_display_units_follow_the_rig_file_convention():
    d = display_units("")
    # 5000 N/mm = 5e6 N/m (Table 5.4 B1 k.x); 1 N*m/rad = 1000 N*mm/rad = 1000*pi/180 N*mm/deg = 17.4533
    assert d.text(5e6, "N/m") == "5000 N/mm"
    assert d.value(1.0, "N*m/rad") == pytest.approx(17.453292519943297, rel=1e-12)
    assert d.text(1e11, "N/m^2") == "1e+05 N/mm^2"      # eq. (5.1): k = 1e5 N/mm^2
    assert d.text(0.34, "dimensionless") == "0.34"
    assert d.text(3.49, "Hz") == "3.49 Hz"             # not in the table: SI
    assert display_units("si").text(5e6, "N/m") == "5e+06 N/m"
    assert display_units("N*m/rad=N*mm/rad").unit("N*m/rad") == "N*mm/rad"


def test_display_units_override_is_checked():
    with pytest.raises(InputError, match="'N/m' must convert to 'kg'"):
        display_units("N/m=kg")
    with pytest.raises(InputError, match="comma-separated SI=DISPLAY"):
        display_units("N/mm")


def _stored_rig_study(tmp_path):
    """A two-evaluation rig study (modal features, ~0.3 s per evaluation) in its own storage."""
    from calib.study.runner import run_study
    from calib.study.spec import read_study_file
    from tests.calib.conftest import ROOT

    text = (ROOT / "studies" / "rig_4mms_8bar.toml").read_text()
    text = text.replace('file = "../targets/', f'file = "{(ROOT / "targets").as_posix()}/')
    text = text.replace('name = "rig_4mms_8bar"', 'name = "rig_small"')
    study_file = tmp_path / "rig_small.toml"
    # the shipped study's budget, whatever it is now, cut to two evaluations (a silent no-op replace
    # once ran the full 60-evaluation budget here)
    text, n = re.subn(r"(?m)^n_trials = \d+", "n_trials = 2", text)
    assert n == 1, "studies/rig_4mms_8bar.toml has no 'n_trials = N' line"
    study_file.write_text(text)
    url = f"sqlite:///{tmp_path / 's.db'}"
    run_study(read_study_file(study_file, storage=url))
    return url


@pytest.fixture(scope="module")
def rig_storage(tmp_path_factory):
    return _stored_rig_study(tmp_path_factory.mktemp("rigstudy"))


def test_export_round_trip_and_use(rig_storage, tmp_path, cli):
    from calib.study.compare import load_parameter_set
    from calib.models.rig import RigCalibrationModel
    from calib.study.stored import study_parameter_set

    out = tmp_path / "calibrated.toml"
    code, text, err = cli("study", "export", "rig_small", "--storage", rig_storage, "--out", str(out))
    assert code == 0, err
    body = out.read_text()
    assert 'bushings = "nominal"' in body and '"bushing.B1.k.x"' in body and "N/mm" in body
    assert "tied" in body and "bushing.B2.k.x" in body
    stored = study_parameter_set("rig_small", rig_storage)
    _, values = load_parameter_set(out, RigCalibrationModel.from_parameter_set("nominal", {}))
    assert values.keys() == stored.values.keys()
    for path, v in stored.values.items():   # 10 significant digits in display units
        assert values[path] == pytest.approx(v, rel=1e-9), path

    # the exported file and the study name give the same modes
    code, by_file, err = cli("modes", "thesis", "--parameters", str(out), "--max-frequency", "60", "--json")
    assert code == 0, err
    code, by_name, err = cli("modes", "thesis", "--parameters", "rig_small", "--storage", rig_storage,
                             "--max-frequency", "60", "--json")
    assert code == 0, err
    a, b = json.loads(by_file), json.loads(by_name)
    assert a["bushings"] == "nominal" and a["parameter_set"] == "rig_small"
    fa = [m["frequency_hz"] for m in a["modes"]]
    fb = [m["frequency_hz"] for m in b["modes"]]
    # the file keeps 10 digits (1e-10 relative); the modes of the two runs differed by 5e-8 relative
    # (measured), the statics' convergence noise, so 1e-6
    assert fa == pytest.approx(fb, rel=1e-6)
    assert {r["path"] for r in a["applied"]} == set(values)


def test_compare_takes_a_study_and_marks_placeholders(rig_storage, cli, tmp_path):
    from tests.calib.conftest import ROOT

    table = ROOT / "studies" / "parameter_sets" / "thesis_table_6_2.toml"
    code, text, err = cli("compare", "rig_small", "--storage", rig_storage, "--parameters", str(table))
    assert code == 0, err
    head = text.splitlines()[0]
    assert "calib/nominal" in head and "thesis_table_6_2/nominal" in head and head.count("ratio") == 0
    assert "placeholder" in text and "5629" not in text      # 0.001 N*mm*s/deg vs /rad: not a change
    assert "met?" in text and "NO (" in text and " Hz " in text
    line = next(r for r in text.splitlines() if r.startswith("bushing.B1.k.x"))
    assert " free " in line and "N/mm" in line
    code, doc, _ = cli("compare", "rig_small", "--storage", rig_storage, "--parameters", "rig_small", "--json")
    doc = json.loads(doc)
    assert doc["sets"] == ["nominal", "calibrated", "rig_small"]
    assert all("met_calibrated" in r for r in doc["targets"])


def test_set_needs_a_unit_for_a_dimensional_path(cli):
    code, _, err = cli("modes", "thesis", "--set", "bushing.B4.k.y=600")
    assert code == 2
    assert err.strip() == ("calib: error: --set bushing.B4.k.y: needs a unit (it is a quantity in N/m: a bare number "
                           "is read as 600 N/m, not N/mm), got 600.0; write --set bushing.B4.k.y=\"600 N/mm\", or add "
                           "--si if 600 is in N/m")


def test_set_is_echoed_and_si_accepts_bare_numbers(cli):
    code, text, err = cli("modes", "thesis", "--set", "bushing.B4.k.y=600 N/mm", "--max-frequency", "45")
    assert code == 0, err
    assert "applied --set:\n  bushing.B4.k.y = 600 N/mm (rig file 1080 N/mm)" in text
    code, si, err = cli("modes", "thesis", "--set", "bushing.B4.k.y=6e5", "--si", "--max-frequency", "45", "--json")
    assert code == 0, err
    code, unit, err = cli("modes", "thesis", "--set", "bushing.B4.k.y=600 N/mm", "--max-frequency", "45", "--json")
    assert json.loads(si)["modes"] == json.loads(unit)["modes"]
    assert json.loads(si)["applied"][0]["value_si"] == 6e5


def test_dimensionless_set_takes_a_bare_number(cli):
    code, text, err = cli("modes", "thesis", "--set", "friction.mu_s=0.4", "--max-frequency", "45")
    assert code == 0, err
    assert "friction.mu_s = 0.4 (rig file 0.34)" in text


def test_parameter_set_with_a_wrong_unit_points_to_its_line(tmp_path, cli):
    bad = tmp_path / "bad.toml"
    bad.write_text('[parameter_set]\nname = "bad"\n[parameters]\n"bushing.B1.k.x" = "4000 N"\n')
    code, _, err = cli("modes", "thesis", "--parameters", str(bad))
    assert code == 2 and f"{bad}:4" in err and "compatible with N/m" in err
