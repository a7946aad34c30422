"""Lab files -> dataset (``calib data import``), ODS on the axes present, FRF resonances with their ODS
and the target set derived from them (issue 13 item 3). Known truth: the synthetic run's modes,
25 Hz translational and 41 Hz rotational, stick-slip 3.49 Hz nominal (calib.data.synthetic)."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from calib.data.dataset import OperatingCondition, load_dataset
from calib.data.lab_import import import_lab_files, parse_mapping
from core.errors import InputError

G0 = 9.80665


def write_lab_csv(ds, path, *, axes="xyz", delimiter=",", extra=True):
    """The synthetic run as a DAQ export: 'Time (s)', accelerations in g0, 'Rod force (N)', 'Pressure (bar)'."""
    cols = {"Time (s)": ds.time}
    for s in ("a1", "a2", "a3", "a4", "a5", "a6", "a7", "a8"):
        for a in axes:
            cols[f"{s}{a} [g0]"] = ds.column(f"{s}{a}") / G0
    cols["Rod force (N)"] = ds.column("F")
    cols["Pressure (bar)"] = ds.column("p") / 1e5
    if extra:
        cols["Temp (C)"] = np.full(ds.n_samples, 21.0)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, delimiter=delimiter)
        w.writerow(cols)
        for row in zip(*cols.values()):
            w.writerow([f"{v:.9g}" for v in row])
    return path


MAP = ["Rod force (N)=F", "Pressure (bar)=p", "Temp (C)=-"]
COND = OperatingCondition(8e5, 4e-3)


def test_daq_headers_are_mapped_with_their_units(synthetic_run, tmp_path):
    ds, _ = synthetic_run
    made = import_lab_files([write_lab_csv(ds, tmp_path / "run.csv")], condition=COND, mapping=MAP)
    got = made.dataset
    assert got.sample_rate == pytest.approx(ds.sample_rate, rel=1e-9) and got.n_samples == ds.n_samples
    # g0 and bar converted back to SI; 9 significant digits written
    assert got.column("a1z") == pytest.approx(ds.column("a1z"), rel=1e-7, abs=1e-9)
    assert got.column("p") == pytest.approx(ds.column("p"), rel=1e-8)
    assert [c.channel for c in made.columns if c.header == "Temp (C)"] == [None]
    assert "Rod force (N) -> F" in got.provenance["columns"]


def test_an_unmapped_header_names_the_fix(synthetic_run, tmp_path):
    ds, _ = synthetic_run
    path = write_lab_csv(ds, tmp_path / "run.csv")
    with pytest.raises(InputError) as err:
        import_lab_files([path], condition=COND, mapping=MAP[:2])
    assert str(err.value) == (f"column 'Temp (C)' (run.csv) ({path}:1): is not a channel of Table 3.1, got 'Temp (C)'; "
                              "map it: --map \"Temp (C)=F\" (a1x..a9z, p, F, x, t), or drop it: --map \"Temp (C)=-\"")


def test_semicolon_export_with_decimal_commas(synthetic_run, tmp_path):
    ds, _ = synthetic_run
    path = tmp_path / "eu.csv"
    write_lab_csv(ds, path, delimiter=";")
    path.write_text(path.read_text().replace(".", ","))
    path.write_text(path.read_text().replace("eu,csv", "eu.csv"))
    got = import_lab_files([path], condition=COND, mapping=MAP).dataset
    assert got.column("F") == pytest.approx(ds.column("F"), rel=1e-8)


def test_mapping_grammar():
    assert parse_mapping(["Rod force (N)=F", "Acc 1 X=a1x [g0]", "T=-", "Zeit=t"]) == {
        "Rod force (N)": ("F", None), "Acc 1 X": ("a1x", "g0"), "T": (None, None), "Zeit": ("t", None)}
    with pytest.raises(InputError, match="must map to a channel of Table 3.1"):
        parse_mapping(["Rod force=force"])


def test_two_axis_sensors_give_the_same_ods(synthetic_run, tmp_path):
    from calib.data.ods import operating_deflection_shape

    ds, _ = synthetic_run
    full = import_lab_files([write_lab_csv(ds, tmp_path / "xyz.csv")], condition=COND, mapping=MAP).dataset
    two = import_lab_files([write_lab_csv(ds, tmp_path / "xz.csv", axes="xz")], condition=COND, mapping=MAP).dataset
    assert "a1y" not in two.channel_names
    for f, kind in ((25.0, "translational"), (41.0, "rotational")):
        a, b = operating_deflection_shape(full, f), operating_deflection_shape(two, f)
        # the modes move in the xz plane: dropping y loses nothing the planar fit uses
        assert a.motion.kind == b.motion.kind == kind and b.motion.plane == ("x", "z")
        assert b.motion.rotation_ratio == pytest.approx(a.motion.rotation_ratio, rel=1e-6)
    assert b.summary()["observed_axes"][0] == "xz"


def test_frf_finds_the_modes_and_writes_targets(synthetic_run, tmp_path, cli):
    from calib.data.dataset import save_dataset
    from calib.problem.targets import load_targets

    ds, _ = synthetic_run
    save_dataset(ds, tmp_path / "ds")
    out = tmp_path / "measured.toml"
    code, text, err = cli("data", "frf", str(tmp_path / "ds"), "--targets", str(out), "--json")
    assert code == 0, err
    doc = json.loads(text)
    # within the FRF resolution (0.38 Hz) of the synthetic truth
    assert doc["mode_a_hz"] == pytest.approx(25.0, abs=doc["resolution_hz"])
    assert doc["mode_b_hz"] == pytest.approx(41.0, abs=doc["resolution_hz"])
    targets = {t.name: t for t in load_targets(out).targets}
    assert set(targets) == {"ods_mode_a", "ods_mode_b", "stick_slip_frequency", "static_friction"}
    assert targets["ods_mode_a"].feature == "mode_a_frequency"
    # 3.49 Hz nominal with 2 % jitter (calib.data.synthetic): within 3 %
    assert float(targets["stick_slip_frequency"].value.split()[0]) == pytest.approx(3.49, rel=0.03)


def test_show_on_a_lab_file_says_import(tmp_path, cli):
    path = tmp_path / "my.csv"
    path.write_text("t [s],F [N]\n0,1\n0.1,2\n")
    code, _, err = cli("data", "show", str(path))
    assert code == 2 and "this is a lab file" in err and f"calib data import {path} --out DIR" in err


def test_import_cli_writes_a_loadable_dataset(synthetic_run, tmp_path, cli):
    ds, _ = synthetic_run
    path = write_lab_csv(ds, tmp_path / "run.csv")
    args = ["data", "import", str(path), "--out", str(tmp_path / "out")]
    for m in MAP:
        args += ["--map", m]
    code, text, err = cli(*args)
    assert code == 0, err
    assert "'Rod force (N)' -> F [N]" in text
    got = load_dataset(tmp_path / "out", require_all_channels=False)
    assert len(got.channels) == 26


def test_headerless_matrix_needs_coordinates(tmp_path):
    path = tmp_path / "Acceleration.txt"
    path.write_text("0.1 0.2 0.3\n0.4 0.5 0.6\n")
    with pytest.raises(InputError, match="needs the coordinates sheet"):
        import_lab_files([path], condition=COND)


def test_xlsx_workbook(synthetic_run, tmp_path):
    import openpyxl

    ds, _ = synthetic_run
    wb = openpyxl.Workbook()
    sh = wb.active
    sh.append(["t [s]", "F [kN]", "a1x [m/s^2]"])
    for i in range(200):
        sh.append([float(ds.time[i]), float(ds.column("F")[i] / 1e3), float(ds.column("a1x")[i])])
    wb.save(tmp_path / "run.xlsx")
    got = import_lab_files([tmp_path / "run.xlsx"], condition=COND).dataset
    assert got.column("F") == pytest.approx(ds.column("F")[:200], rel=1e-12)


def test_broken_xls_is_one_clear_error(tmp_path):
    path = tmp_path / "Coordinates for ODS.xls"
    path.write_bytes(b"not a workbook")
    with pytest.raises(InputError, match="must be a readable .xls workbook"):
        import_lab_files([path], condition=COND)
