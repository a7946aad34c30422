"""``calib data import``: lab files as they come off the DAQ -> a rig dataset.

Formats, by content and extension:

* CSV / TSV / text with a header row (delimiter sniffed: comma, semicolon, tab): one column per
  channel, the unit in brackets or parentheses (``a1x [g0]``, ``Rod force (N)``, ``Time (s)``);
* ``.xlsx`` (openpyxl) and ``.xls`` (xlrd) workbooks: the first sheet, laid out as the CSV;
* Appendix C's whitespace matrix (``Acceleration.txt``, no header: every line numbers): 24 columns
  a1x..a8z or all 30 of Table 3.1, with the coordinates sheet (``--coordinates``).

Column names: a channel of Table 3.1 (``a1x``..``a9z``, ``p``, ``F``, ``x``) or a time column
(``t``, ``time``) is taken as is; any other header needs ``--map "HEADER=CHANNEL"`` (``"Rod force
(N)=F"``; ``"Temp (C)=-"`` drops a column; ``"Acc 1 X=a1x [g0]"`` also gives the unit). Several
files are joined column-wise (same number of rows). Accelerometers may have 1, 2 or 3 axes.

Coordinates (``--coordinates``): the Appendix C sheet (CSV, .xlsx or .xls: column 5 the signed
axis code, columns 6-8 the position in mm on each sensor's first row, three rows per sensor), or a
table with a header ``sensor, x [mm], y [mm], z [mm]`` (one row per accelerometer, axes along the rig
frame). Without coordinates the illustrative layout is used and the provenance says so.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.data.build import build_dataset, default_channels
from calib.data.importers import _direction, import_appendix_c, read_coordinates, read_rows
from calib.data.channels import ACCELERATION_CHANNELS, CHANNEL_NAMES, DC_CHANNELS, SI_UNITS, sensor_of
from calib.data.dataset import DEFAULT_SAMPLE_RATE_HZ, OperatingCondition, RigDataset
from core.errors import InputError
from core.units import to_si

_UNIT = re.compile(r"^\s*(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]\s*$")
_TIME = {"t", "time", "zeit", "tid"}
_SPREADSHEETS = (".xlsx", ".xls")
LAB_SUFFIXES = (".csv", ".tsv", ".txt", ".dat", ".xlsx", ".xls")


@dataclass(frozen=True)
class ImportedColumn:
    """One column of a lab file: ``header`` as written, ``channel`` it became ("t", a channel name,
    or None when dropped), ``unit`` as written, ``file``."""

    header: str
    channel: str | None
    unit: str | None
    file: str


@dataclass(frozen=True)
class LabImport:
    """The dataset made of lab ``files`` and how every column was read (``columns``)."""

    dataset: RigDataset
    files: tuple
    columns: tuple
    coordinates: str | None

    def to_dict(self) -> dict:
        return {"files": list(self.files), "coordinates": self.coordinates,
                "columns": [{"header": c.header, "channel": c.channel, "unit": c.unit, "file": c.file}
                            for c in self.columns],
                "channels": list(self.dataset.channel_names), "n_samples": self.dataset.n_samples,
                "sample_rate_hz": self.dataset.sample_rate, "provenance": self.dataset.provenance}


def parse_mapping(items) -> dict[str, tuple[str | None, str | None]]:
    """``["Rod force (N)=F", "Acc 1 X=a1x [g0]", "Temp (C)=-"]`` -> {header: (channel or None, unit or None)}."""
    out = {}
    for item in items or ():
        header, sep, target = str(item).rpartition("=")
        if not sep or not header.strip() or not target.strip():
            raise InputError("--map", "must be HEADER=CHANNEL", item, 'write e.g. --map "Rod force (N)=F"')
        target = target.strip()
        if target == "-":
            out[header.strip()] = (None, None)
            continue
        m = _UNIT.match(target)
        channel, unit = (m.group(1), m.group(2)) if m else (target, None)
        if channel not in CHANNEL_NAMES and channel.lower() not in _TIME:
            raise InputError("--map", "must map to a channel of Table 3.1, t, or - (drop)", target,
                             "use a1x..a9z, p, F, x or t")
        out[header.strip()] = ("t" if channel.lower() in _TIME else channel, unit)
    return out


def _number(cell) -> float:
    """A cell as a float; a decimal comma (``1,25``, semicolon-separated exports) is accepted."""
    text = str(cell).strip()
    try:
        return float(text)
    except ValueError:
        return float(text.replace(",", "."))


def _is_number(cell: str) -> bool:
    try:
        float(cell)
        return True
    except ValueError:
        return False


def _read_table(path: Path, mapping: dict, used: set) -> tuple[list[ImportedColumn], dict]:
    rows = read_rows(path)
    header = [c.strip() for c in rows[0]]
    if all(_is_number(c) for c in header if c):
        raise InputError(f"file '{path.name}'", "needs a header row naming its columns (a headerless matrix is read "
                         "as Appendix C's and needs --coordinates)", header[:4],
                         "add a header row (e.g. 't [s], a1x [g0], F [N]') or pass --coordinates for Appendix C")
    columns, data = [], {}
    body = [r for r in rows[1:] if any(str(c).strip() for c in r)]
    for j, cell in enumerate(header):
        if not cell:
            continue
        if cell in mapping:
            used.add(cell)
            channel, unit = mapping[cell]
            m = _UNIT.match(cell)
            unit = unit or (m.group(2) if m else None)
        else:
            m = _UNIT.match(cell)
            name, unit = (m.group(1), m.group(2)) if m else (cell, None)
            channel = "t" if name.lower() in _TIME else name if name in CHANNEL_NAMES else ""
            if not channel:
                raise InputError(f"column '{cell}' ({path.name})", "is not a channel of Table 3.1", cell,
                                 f'map it: --map "{cell}=F" (a1x..a9z, p, F, x, t), or drop it: --map "{cell}=-"',
                                 f"{path}:1")
        columns.append(ImportedColumn(cell, channel, unit, str(path)))
        if channel is None:
            continue
        if channel in data:
            raise InputError(f"column '{cell}' ({path.name})", f"maps to channel {channel}, which another column has",
                             channel, "map each channel once")
        try:
            values = np.array([_number(r[j]) for r in body])
        except (ValueError, IndexError):
            raise InputError(f"column '{cell}' ({path.name})", "must hold one number per row", "a text or empty cell",
                             "remove text cells and ragged rows", str(path)) from None
        si = "s" if channel == "t" else SI_UNITS[_quantity(channel)]
        if unit is None:
            raise InputError(f"column '{cell}' ({path.name})", "needs its unit in brackets", cell,
                             f'write the header as "{cell} [{si}]" or give it: --map "{cell}={channel} [{si}]"', f"{path}:1")
        try:
            factor = to_si(f"1 {unit}", si, element=f"column '{cell}'", source=f"{path}:1")
        except InputError:
            raise InputError(f"column '{cell}' ({path.name})", f"unit must be a unit of {_quantity(channel) if channel != 't' else 'time'} ({si})",
                             unit, f"give it in {si} or an equivalent unit ({'g0 for standard gravity' if si == 'm/s^2' else si})",
                             f"{path}:1") from None
        data[channel] = values * factor
    return columns, data


def _quantity(channel: str) -> str:
    return "acceleration" if channel in ACCELERATION_CHANNELS else DC_CHANNELS[channel][0]


def read_sensor_table(path: Path) -> dict:
    """``sensor, x [mm], y [mm], z [mm]`` -> {sensor: (3,) m}."""
    rows = read_rows(path)
    header = [c.strip() for c in rows[0]]
    if len(header) < 4 or header[0].lower() != "sensor":
        raise InputError("coordinates", "a sensor table needs the header 'sensor, x [mm], y [mm], z [mm]'", header[:4],
                         "use that header, or the Appendix C coordinates sheet", f"{path}:1")
    factors = []
    for cell in header[1:4]:
        m = _UNIT.match(cell)
        if not m:
            raise InputError("coordinates", "position columns need their unit", cell, "write e.g. 'x [mm]'", f"{path}:1")
        factors.append(to_si(f"1 {m.group(2)}", "m", element=f"coordinates column '{cell}'", source=f"{path}:1"))
    out = {}
    for k, r in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in r):
            continue
        name = r[0].strip()
        if name not in {sensor_of(c) for c in ACCELERATION_CHANNELS}:
            raise InputError("coordinates", "sensor must be a1..a9", name, "name the accelerometer as Table 3.1",
                             f"{path}:{k}")
        try:
            out[name] = np.array([float(v) * f for v, f in zip(r[1:4], factors)])
        except ValueError:
            raise InputError("coordinates", "positions must be numbers", r[1:4], "write the position in the header's unit",
                             f"{path}:{k}") from None
    return out


def _coordinates(path: Path, present: list[str]) -> tuple[dict, dict]:
    """(positions {sensor: m}, directions {channel: (3,)}) of the channels present."""
    rows = read_rows(path)
    if rows and rows[0] and rows[0][0].strip().lower() == "sensor":
        return read_sensor_table(path), {}
    codes, positions = read_coordinates(path)
    acc = [c for c in ACCELERATION_CHANNELS][:codes.size]
    sensors = list(dict.fromkeys(sensor_of(c) for c in acc))
    pos = {s: positions[i] for i, s in enumerate(sensors) if i < len(positions)}
    dirs = {c: _direction(codes[i]) for i, c in enumerate(acc) if c in present}
    return pos, dirs


def _check_every_sensor_placed(present: list[str], positions: dict, coordinates: Path) -> None:
    """Refuse a coordinates file that leaves accelerometers of the files without a position.

    The illustrative default layout would otherwise fill them in, silently, under provenance that
    says "from <file>"; the ODS (its rotation ratio and pivot, hence the mode A/B label of a
    resonance and the targets written from it) depends on every position."""
    sensors = list(dict.fromkeys(sensor_of(c) for c in present if c in ACCELERATION_CHANNELS))
    missing = [s for s in sensors if s not in positions]
    if missing:
        channels = [c for c in present if c in ACCELERATION_CHANNELS and sensor_of(c) in missing]
        raise InputError("--coordinates", f"must place every accelerometer the files have ({', '.join(sensors)})",
                         f"no position for {', '.join(missing)}",
                         f"add a row per missing sensor to {coordinates.name}, or drop its columns "
                         f"({', '.join(channels[:3])}{', ...' if len(channels) > 3 else ''}) with --map \"HEADER=-\"",
                         str(coordinates))


def import_lab_files(files, *, condition: OperatingCondition, mapping=None, coordinates=None,
                     sample_rate: float | None = None) -> LabImport:
    """Read lab ``files`` (see the module docstring) into a dataset.

    Parameters
    ----------
    files : paths of CSV/TSV/text, .xlsx, .xls files, or one Appendix C matrix
    condition : brake pressure and ramp speed of the run
    mapping : ``--map`` items (``"HEADER=CHANNEL"``), see :func:`parse_mapping`
    coordinates : sensor positions (Appendix C sheet or sensor table), or None (illustrative layout)
    sample_rate : Hz; needed without a time column (default Appendix C's 12.5 kHz), checked with one
    """
    paths = [Path(f) for f in files]
    for p in paths:
        if not p.is_file():
            raise InputError("calib data import", "file not found", str(p), "give the path of the lab file")
    if coordinates is not None and not Path(coordinates).is_file():
        raise InputError("--coordinates", "must name an existing file", str(coordinates),
                         "give the sensor table ('sensor, x [mm], y [mm], z [mm]') or the Appendix C coordinates sheet")
    if len(paths) == 1 and paths[0].suffix.lower() not in _SPREADSHEETS and _headerless(paths[0]):
        if coordinates is None:
            raise InputError(f"file '{paths[0].name}'", "is a headerless matrix (Appendix C); it needs the coordinates sheet",
                             paths[0].name, "add --coordinates 'Coordinates for ODS.csv' (or .xls/.xlsx)")
        ds = import_appendix_c(paths[0], coordinates, condition=condition,
                               sample_rate=sample_rate or DEFAULT_SAMPLE_RATE_HZ)
        cols = tuple(ImportedColumn(f"column {j + 1}", c, "m/s^2" if c in ACCELERATION_CHANNELS else SI_UNITS[_quantity(c)],
                                    str(paths[0])) for j, c in enumerate(ds.channel_names))
        return LabImport(ds, (str(paths[0]),), cols, str(coordinates))
    mapping = parse_mapping(mapping)
    used, columns, data = set(), [], {}
    n_rows = None
    for p in paths:
        cols, values = _read_table(p, mapping, used)
        for name, v in values.items():
            if n_rows is not None and len(v) != n_rows:
                raise InputError(f"file '{p.name}'", f"must have as many rows as the first file ({n_rows})", len(v),
                                 "export the files over the same time span")
            n_rows = len(v)
            if name == "t" and "t" in data:
                if not np.allclose(v, data["t"], rtol=0, atol=1e-9 + 1e-6 * np.ptp(v) / max(len(v), 1)):
                    raise InputError(f"file '{p.name}'", "time column must agree with the first file's", "different times",
                                     "export the files from the same run")
                continue
            if name in data:
                raise InputError(f"channel '{name}'", "appears in two files", p.name, "map each channel once")
            data[name] = v
        columns += cols
    unused = sorted(set(mapping) - used)
    if unused:
        raise InputError("--map", "names a header no file has", unused, "copy the header exactly as the file writes it")
    present = [c for c in CHANNEL_NAMES if c in data]
    if not present:
        raise InputError("calib data import", "found no channel", [c.header for c in columns], "map columns with --map")
    if n_rows is None or n_rows < 2:
        raise InputError("calib data import", "needs at least 2 rows", n_rows, "export a longer record")
    start = 0.0
    if "t" in data:
        dt = np.diff(data["t"])
        if np.any(dt <= 0) or np.ptp(dt) > 1e-3 * np.mean(dt):
            raise InputError("time column", "must increase uniformly", "non-uniform time steps",
                             "resample onto a uniform grid before importing")
        rate = 1.0 / float(np.mean(dt))
        if sample_rate is not None and abs(rate - sample_rate) > 1e-3 * sample_rate:
            raise InputError("--sample-rate", "must match the time column", f"{sample_rate:g} Hz vs {rate:g} Hz",
                             "drop --sample-rate or fix the time column")
        sample_rate, start = rate, float(data["t"][0])
    elif sample_rate is None:
        raise InputError("calib data import", "needs a time column or --sample-rate", [c.header for c in columns],
                         'add a time column ("t [s]") or --sample-rate "12.5 kHz"')
    positions, directions = ({}, {}) if coordinates is None else _coordinates(Path(coordinates), present)
    if coordinates is not None:
        _check_every_sensor_placed(present, positions, Path(coordinates))
    chans = tuple(c for c in default_channels(positions, directions) if c.name in present)
    names = ", ".join(p.name for p in paths)
    prov = {"source": f"calib data import of {names}",
            "positions": f"from {Path(coordinates).name}" if coordinates else "illustrative layout (not measured)",
            "columns": "; ".join(f"{c.header} -> {c.channel or 'dropped'}" for c in columns)}
    ds = build_dataset(np.column_stack([data[c] for c in present]), sample_rate=sample_rate, condition=condition,
                       channels=chans, provenance=prov, start_time=start)
    return LabImport(ds, tuple(str(p) for p in paths), tuple(columns), None if coordinates is None else str(coordinates))


def _headerless(path: Path) -> bool:
    with path.open(encoding="utf-8-sig", errors="replace") as fh:
        for line in fh:
            if line.strip():
                return all(_is_number(c) for c in line.replace(",", " ").split())
    return False
