"""Importers: Appendix C matrix + coordinates sheet, CSV with units in the header."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.dataset import OperatingCondition, load_dataset, save_dataset
from calib.data.importers import import_appendix_c, import_csv, read_coordinates
from calib.data.ods import operating_deflection_shape
from core.errors import InputError

COND = OperatingCondition(8e5, 4e-3)


def _appendix_c_files(tmp_path, codes, n=2500, f=40.0):
    """24-column matrix: sensor i moves 1 m/s^2 at f Hz along rig x (through its codes)."""
    fs = 12500.0
    t = np.arange(n) / fs
    rig = np.zeros((n, 8, 3))
    rig[:, :, 0] = np.sin(2 * np.pi * f * t)[:, None]
    cols = np.zeros((n, 24))
    for j, code in enumerate(codes):
        cols[:, j] = np.sign(code) * rig[:, j // 3, min(abs(code), 3) - 1]
    (tmp_path / "Acceleration.txt").write_text("\n".join(" ".join(f"{v:.9e}" for v in row) for row in cols))
    lines = ["no,name,sensor,axis,dir,x_mm,y_mm,z_mm"]
    for j, code in enumerate(codes):
        pos = f"{1400 + 20 * (j // 3)},{600},{500 + 30 * (j // 3)}" if j % 3 == 0 else ",,"
        lines.append(f"{j + 1},a{j // 3 + 1},{j // 3 + 1},{j % 3 + 1},{code},{pos}")
    (tmp_path / "coords.csv").write_text("\n".join(lines) + "\n")
    return tmp_path / "Acceleration.txt", tmp_path / "coords.csv"


def test_appendix_c_import_maps_signed_axis_codes_to_the_rig_frame(tmp_path):
    # sensor 1 mounted with its channels along (-z, x, y), the rest plain (1, 2, 3)
    codes = [-3, 1, 2] + [1, 2, 3] * 7
    acc, coords = _appendix_c_files(tmp_path, codes)
    ds = import_appendix_c(acc, coords, condition=COND)
    assert ds.channel_names == tuple(f"a{i}{a}" for i in range(1, 9) for a in "xyz")
    np.testing.assert_array_equal(ds.info("a1x").direction, [0, 0, -1])
    np.testing.assert_allclose(ds.info("a3x").position, [1.44, 0.6, 0.56])   # mm -> m, row 2 + 3*(3-1)
    # every sensor moves along rig x: the ODS sees that for sensor 1 as well
    d = tmp_path / "imported"
    save_dataset(ds, d)
    back = load_dataset(d, require_all_channels=False)
    ods = operating_deflection_shape(back, 40.0, band=None)
    u = np.abs(ods.displacement)
    np.testing.assert_allclose(u[:, 0], u[0, 0], rtol=1e-9)
    assert np.all(u[:, 1:] < 1e-9 * u[0, 0])


def test_coordinates_sheet_errors(tmp_path):
    codes = [1, 2, 4] + [1, 2, 3] * 7
    _, coords = _appendix_c_files(tmp_path, codes)
    with pytest.raises(InputError, match=r"coords.csv:4\): direction code must be \+-1, \+-2 or \+-3"):
        read_coordinates(coords)
    (tmp_path / "c.xls").write_bytes(b"x")     # .xls is read now (xlrd); a broken one says so
    with pytest.raises(InputError, match=r"file 'c.xls': must be a readable .xls workbook"):
        read_coordinates(tmp_path / "c.xls")


def test_xlsx_coordinates_when_openpyxl_is_installed(tmp_path):
    openpyxl = pytest.importorskip("openpyxl")
    codes = [-3, 1, 2] + [1, 2, 3] * 7
    _, coords = _appendix_c_files(tmp_path, codes)
    wb = openpyxl.Workbook()
    for row in coords.read_text().splitlines():
        wb.active.append([float(c) if c.lstrip("-").replace(".", "").isdigit() else (c or None) for c in row.split(",")])
    wb.save(tmp_path / "coords.xlsx")
    np.testing.assert_array_equal(read_coordinates(tmp_path / "coords.xlsx")[0], read_coordinates(coords)[0])


def test_matrix_errors(tmp_path):
    codes = [1, 2, 3] * 8
    acc, coords = _appendix_c_files(tmp_path, codes, n=50)
    lines = acc.read_text().splitlines()
    lines[7] = " ".join(lines[7].split()[:20])
    acc.write_text("\n".join(lines))
    with pytest.raises(InputError, match=r"Acceleration.txt:8\): every row must have 24 columns, got 20"):
        import_appendix_c(acc, coords, condition=COND)


def test_csv_with_units_in_the_header(tmp_path):
    fs = 1000.0
    t = np.arange(200) / fs
    rows = ["t [ms],a1x [g0],p [bar],F [kN]"]
    rows += [f"{1e3 * ti:.6f},{0.5},{8},{1.1}" for ti in t]
    path = tmp_path / "run.csv"
    path.write_text("\n".join(rows) + "\n")
    ds = import_csv(path, condition=COND)
    assert ds.sample_rate == pytest.approx(1000.0, rel=1e-9)
    # 0.5 g0 = 4.903325 m/s^2, 8 bar = 8e5 Pa, 1.1 kN = 1100 N (unit definitions)
    assert ds.column("a1x")[0] == pytest.approx(4.903325, rel=1e-12)
    assert ds.column("p")[0] == pytest.approx(8e5, rel=1e-12)
    assert ds.column("F")[0] == pytest.approx(1100.0, rel=1e-12)
    assert ds.channel_names == ("a1x", "p", "F")
    assert "illustrative" in ds.provenance["positions"]


@pytest.mark.parametrize("header, message", [
    ("a1x,p [bar]", "every column needs its unit in brackets"),
    ("a1x [m/s^2],torque [N m]", "columns must be channels of Table 3.1 or t"),
    ("a1x [N],p [bar]", r"column 'a1x' \(.*bad.csv:1\): unit must be a unit compatible with m/s\^2, got 'N'"),
])
def test_csv_header_errors(tmp_path, header, message):
    path = tmp_path / "bad.csv"
    path.write_text(header + "\n1,2\n3,4\n")
    with pytest.raises(InputError, match=message):
        import_csv(path, condition=COND)
