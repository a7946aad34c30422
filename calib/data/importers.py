"""Importers for what a test engineer has on disk.

* :func:`import_appendix_c` -- Appendix C's inputs: ``Acceleration.txt`` (a whitespace-separated
  matrix, one row per sample, read there with ``dlmread``) and ``Coordinates for ODS.xls`` (read
  with ``xlsread``). Appendix C uses the first 24 columns (a1..a8); when the matrix has 30 columns
  they are taken as all of Table 3.1 (a1x..a9z, p, F, x). The coordinates table has a header row
  and one row per channel; as Appendix C indexes it (1-based): column 5 is the channel's direction
  code (+-1, +-2, +-3: the rig axis x, y, z it measures, with sign), columns 6-8 the sensor position
  in mm on the first row of each sensor (``val(2 + 3*(i-1), 6:8) * 1e-3``). Empty cells are 0
  (``val(isnan(val)) = 0``). A CSV export of that sheet, the ``.xls`` workbook itself (xlrd) and
  ``.xlsx`` (openpyxl) are read.
* :func:`import_csv` -- a CSV with a header naming the channels (``a1x``, ..., ``p``, ``F``,
  ``x``) with the unit in brackets (``a1x [g0]``, ``p [bar]``), and optionally a time column
  ``t [s]``.
"""
from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from calib.data.build import build_dataset, default_channels
from calib.data.channels import ACCELERATION_CHANNELS, CHANNEL_NAMES, SI_UNITS, sensor_of
from calib.data.dataset import DEFAULT_SAMPLE_RATE_HZ, OperatingCondition, RigDataset
from core.errors import InputError
from core.units import to_si

_HEADER = re.compile(r"^\s*([A-Za-z0-9_]+)\s*(?:[\[(]\s*([^\])]+?)\s*[\])])?\s*$")


def _factor(unit: str, si: str, element: str, source: str | None = None) -> float:
    """SI factor of ``unit``; errors name the unit as written."""
    try:
        return to_si(f"1 {unit}", si, element=element, source=source)
    except InputError as exc:
        raise type(exc)(element, f"unit must be a unit compatible with {si}", unit,
                        f"give it in {si} or an equivalent unit", source) from None


def read_matrix(path: str | Path) -> np.ndarray:
    """Whitespace-separated numeric matrix (``dlmread``): (n_rows, n_columns)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("acceleration matrix", "file not found", str(path), "give the path of Acceleration.txt")
    rows, width = [], None
    with path.open(encoding="utf-8-sig", errors="replace") as fh:   # utf-8-sig: a leading BOM is dropped
        for lineno, line in enumerate(fh, 1):
            parts = line.split()
            if not parts:
                continue
            try:
                values = [float(p) for p in parts]
            except ValueError:
                raise InputError("acceleration matrix", "must contain only numbers", line.strip()[:60],
                                 "remove header or text lines", f"{path}:{lineno}") from None
            if width is None:
                width = len(values)
            elif len(values) != width:
                raise InputError("acceleration matrix", f"every row must have {width} columns", len(values),
                                 "fix the truncated or merged row", f"{path}:{lineno}")
            rows.append(values)
    if not rows:
        raise InputError("acceleration matrix", "must not be empty", str(path), "export the measurement again")
    return np.asarray(rows)


def read_rows(path: Path) -> list[list[str]]:
    """The cells of a file's first sheet (.xlsx with openpyxl, .xls with xlrd) or of its lines (CSV, TSV,
    semicolon or whitespace separated, delimiter sniffed), as strings."""
    suffix = path.suffix.lower()
    if suffix == ".xlsx":
        import openpyxl

        sheet = openpyxl.load_workbook(path, read_only=True, data_only=True).worksheets[0]
        return [["" if v is None else str(v) for v in row] for row in sheet.iter_rows(values_only=True)]
    if suffix == ".xls":
        try:
            import xlrd
        except ImportError:
            raise InputError(f"file '{path.name}'", "an .xls workbook needs xlrd, which is not installed", path.name,
                             "pip install xlrd, or save the sheet as CSV") from None
        try:
            sheet = xlrd.open_workbook(str(path)).sheet_by_index(0)
        except xlrd.XLRDError as exc:
            raise InputError(f"file '{path.name}'", "must be a readable .xls workbook", str(exc),
                             "save it again from the spreadsheet program (or as CSV)") from None
        return [[("" if c.ctype == xlrd.XL_CELL_EMPTY else str(c.value)) for c in sheet.row(r)] for r in range(sheet.nrows)]
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if not lines:
        raise InputError(f"file '{path.name}'", "must not be empty", str(path), "export the measurement again")
    try:
        dialect = csv.Sniffer().sniff(lines[0] + "\n" + (lines[1] if len(lines) > 1 else ""), delimiters=",;\t")
        return list(csv.reader(lines, dialect))
    except csv.Error:
        return [ln.split() for ln in lines]      # whitespace separated


def read_coordinates(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Appendix C coordinates sheet: direction codes (n_channels,) and positions (n_sensors, 3) m."""
    path = Path(path)
    if not path.is_file():
        raise InputError("coordinates", "file not found", str(path), "give the CSV export of 'Coordinates for ODS.xls'")
    table = read_rows(path)
    body = table[1:]  # val(2:end, ...) -- the first row is the header
    codes, positions = [], []
    for k, row in enumerate(body):
        lineno = k + 2
        cells = [c.strip() for c in row] + [""] * max(0, 8 - len(row))
        try:
            vals = [float(c) if c else 0.0 for c in cells[4:8]]  # empty cell -> 0 as val(isnan(val)) = 0
        except ValueError:
            raise InputError("coordinates", "columns 5-8 must be numbers", cells[4:8],
                             "column 5: direction code, 6-8: position in mm", f"{path}:{lineno}") from None
        code = vals[0]
        if code not in (1, 2, 3, -1, -2, -3):
            raise InputError("coordinates", "direction code must be +-1, +-2 or +-3 (rig x, y, z)", cells[4],
                             "write the axis the channel measures, negative if reversed", f"{path}:{lineno}")
        codes.append(int(code))
        if k % 3 == 0:
            positions.append(np.array(vals[1:4]) * 1e-3)
    if len(codes) % 3 or not codes:
        raise InputError("coordinates", "must list 3 rows (channels) per accelerometer", len(codes),
                         "one row per acceleration channel", str(path))
    return np.asarray(codes), np.asarray(positions)


def _direction(code: int) -> np.ndarray:
    d = np.zeros(3)
    d[abs(code) - 1] = np.sign(code)
    return d


def import_appendix_c(accelerations: str | Path, coordinates: str | Path, *, condition: OperatingCondition,
                      sample_rate: float = DEFAULT_SAMPLE_RATE_HZ, acceleration_unit: str = "m/s^2",
                      dc_units: tuple[str, str, str] = ("Pa", "N", "m")) -> RigDataset:
    """Appendix C inputs -> dataset (24 channels a1..a8, or all 30 when the matrix has them)."""
    m = read_matrix(accelerations)
    codes, positions = read_coordinates(coordinates)
    if m.shape[1] >= 30:
        names = CHANNEL_NAMES
    elif m.shape[1] >= 24:
        names = ACCELERATION_CHANNELS[:24]
    else:
        raise InputError("acceleration matrix", "must have at least 24 columns (a1..a8)", m.shape[1],
                         "export all channels of Table 3.1", str(accelerations))
    n_acc = sum(1 for c in names if c in ACCELERATION_CHANNELS)
    if codes.size < n_acc:
        raise InputError("coordinates", f"must describe the {n_acc} acceleration channels", codes.size,
                         "add the missing rows", str(coordinates))
    sensors = sorted({sensor_of(c) for c in names if c in ACCELERATION_CHANNELS}, key=lambda s: int(s[1:]))
    pos = {s: positions[i] for i, s in enumerate(sensors)}
    dirs = {c: _direction(codes[i]) for i, c in enumerate(names[:n_acc])}
    chans = tuple(c for c in default_channels(pos, dirs) if c.name in names)
    data = m[:, :len(names)].copy()
    factor = _factor(acceleration_unit, "m/s^2", "acceleration_unit")
    data[:, :n_acc] *= factor
    if len(names) == 30:
        for j, (name, unit) in enumerate(zip(("p", "F", "x"), dc_units)):
            data[:, 27 + j] *= _factor(unit, SI_UNITS[chans[27 + j].quantity], f"{name} unit")
    prov = {"source": f"Appendix C import of {Path(accelerations).name} + {Path(coordinates).name}",
            "positions": "from the coordinates sheet"}
    return build_dataset(data, sample_rate=sample_rate, condition=condition, channels=chans, provenance=prov)


def import_csv(path: str | Path, *, condition: OperatingCondition, sample_rate: float | None = None,
               positions: dict | None = None) -> RigDataset:
    """CSV with a header ``name [unit]`` per column; ``t [s]`` optional (then it sets the rate)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("csv", "file not found", str(path), "give the path of the CSV export")
    with path.open(newline="", encoding="utf-8-sig", errors="replace") as fh:   # a leading BOM is dropped
        reader = csv.reader(fh)
        try:
            header = next(reader)
        except StopIteration:
            raise InputError("csv", "must have a header row", "empty file", "export with a header", str(path)) from None
        rows = list(reader)
    names, units = [], []
    for cell in header:
        m = _HEADER.match(cell)
        if not m:
            raise InputError("csv header", "columns must be 'name [unit]'", cell, "write e.g. 'a1x [m/s^2]'", f"{path}:1")
        names.append(m.group(1))
        units.append(m.group(2))
    known = set(CHANNEL_NAMES) | {"t"}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise InputError("csv header", "columns must be channels of Table 3.1 or t", ", ".join(unknown),
                         "rename them a1x..a9z, p, F, x", f"{path}:1")
    try:
        data = np.array([[float(v) for v in r] for r in rows if r], dtype=float)
    except ValueError as exc:
        raise InputError("csv", "cells must be numbers", str(exc), "remove text cells", str(path)) from None
    if data.ndim != 2 or data.shape[1] != len(names) or data.shape[0] < 2:
        raise InputError("csv", "needs at least 2 rows with one value per header column", data.shape,
                         "fix the ragged rows", str(path))
    cols = {}
    for j, (name, unit) in enumerate(zip(names, units)):
        si = "s" if name == "t" else SI_UNITS[default_channels()[CHANNEL_NAMES.index(name)].quantity]
        if unit is None:
            raise InputError("csv header", "every column needs its unit in brackets", name,
                             f"write '{name} [{si}]'", f"{path}:1")
        cols[name] = data[:, j] * _factor(unit, si, f"column '{name}'", f"{path}:1")
    if "t" in cols:
        dt = np.diff(cols["t"])
        rate = 1.0 / float(np.mean(dt))
        if np.any(dt <= 0) or np.ptp(dt) > 1e-6 * np.mean(dt) + 1e-12:
            raise InputError("csv column 't'", "must be uniformly increasing", "non-uniform time steps",
                             "resample onto a uniform grid", str(path))
        if sample_rate is not None and abs(rate - sample_rate) > 1e-6 * sample_rate:
            raise InputError("sample_rate", "must match the time column", f"{sample_rate:g} Hz vs {rate:g} Hz",
                             "drop --sample-rate or fix the time column", str(path))
        sample_rate = rate
    sample_rate = sample_rate or DEFAULT_SAMPLE_RATE_HZ
    present = [c for c in CHANNEL_NAMES if c in cols]
    chans = tuple(c for c in default_channels(positions) if c.name in present)
    prov = {"source": f"CSV import of {path.name}",
            "positions": "given" if positions else "illustrative layout (not measured)"}
    return build_dataset(np.column_stack([cols[c] for c in present]), sample_rate=sample_rate, condition=condition,
                         channels=chans, provenance=prov, start_time=float(cols["t"][0]) if "t" in cols else 0.0)
