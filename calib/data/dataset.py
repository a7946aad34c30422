"""A rig measurement on disk: Parquet signals + a TOML sidecar, validated on load.

Layout of a dataset directory (documented in ``docs/dataset.md``)::

    DIR/dataset.toml      sidecar: sample rate, operating condition, provenance, one table per channel
    DIR/signals.parquet   column ``t`` (s) and one float64 column per channel, in the sidecar's unit

Inside the program everything is SI (m/s^2, Pa, N, m, s); units are converted on load with
:func:`core.units.to_si`. Every rule broken by a file raises one :class:`~core.errors.InputError`
naming the element, the rule, the value, the fix and ``file:line`` where there is one.
"""
from __future__ import annotations

import math
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.data.channels import CHANNEL_NAMES, DC_CHANNELS, SI_UNITS, sensor_of
from core.errors import InputError, UnitError
from core.tomlsource import SourceMap, toml_string
from core.units import parse_unit, to_si

FORMAT = "creepgroan-rig-dataset"
FORMAT_VERSION = 1
SIDECAR = "dataset.toml"
SIGNALS = "signals.parquet"
DEFAULT_SAMPLE_RATE_HZ = 12_500.0  # Appendix C: fs = 12500
_COUPLINGS = ("AC", "DC")
_DT_RTOL = 1e-6


@dataclass(frozen=True)
class ChannelInfo:
    """One channel. position : (3,) m and direction : (3,) unit vector, both in the rig frame."""

    name: str
    quantity: str
    unit: str
    coupling: str
    sensor: str
    placement: str
    position: np.ndarray
    direction: np.ndarray


@dataclass(frozen=True)
class OperatingCondition:
    """brake_pressure Pa, ramp_speed m/s (hydraulic cylinder contraction speed)."""

    brake_pressure: float
    ramp_speed: float


@dataclass(frozen=True)
class RigDataset:
    """A measured or simulated rig run.

    signals : (n_samples, n_channels) in SI units, columns in the order of ``channels``;
    sample_rate Hz; start_time s (time of the first sample).
    """

    signals: np.ndarray
    channels: tuple[ChannelInfo, ...]
    sample_rate: float
    condition: OperatingCondition
    provenance: dict = field(default_factory=dict)
    start_time: float = 0.0

    @property
    def n_samples(self) -> int:
        return self.signals.shape[0]

    @property
    def duration(self) -> float:
        return self.n_samples / self.sample_rate

    @property
    def time(self) -> np.ndarray:
        """(n_samples,) s."""
        return self.start_time + np.arange(self.n_samples) / self.sample_rate

    @property
    def channel_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    def index(self, name: str) -> int:
        try:
            return self.channel_names.index(name)
        except ValueError:
            raise InputError("channel", "must be one of the dataset's channels", name,
                             f"choose from {', '.join(self.channel_names)}") from None

    def column(self, name: str) -> np.ndarray:
        """(n_samples,) SI values of channel ``name``."""
        return self.signals[:, self.index(name)]

    def info(self, name: str) -> ChannelInfo:
        return self.channels[self.index(name)]


# ----------------------------------------------------------------------------- saving
def _sidecar_text(ds: RigDataset) -> str:
    lines = [f"format = {toml_string(FORMAT)}", f"format_version = {FORMAT_VERSION}",
             f"signals = {toml_string(SIGNALS)}", f'sample_rate = "{ds.sample_rate!r} Hz"',
             f"n_samples = {ds.n_samples}", f'start_time = "{ds.start_time!r} s"', "",
             "[condition]", f'brake_pressure = "{ds.condition.brake_pressure!r} Pa"',
             f'ramp_speed = "{ds.condition.ramp_speed!r} m/s"', "", "[provenance]"]
    lines += [f"{k} = {toml_string(v)}" for k, v in ds.provenance.items()]
    for c in ds.channels:
        pos = ", ".join(f'"{float(v)!r} m"' for v in c.position)
        direction = ", ".join(repr(float(v)) for v in c.direction)
        lines += ["", f"[channels.{c.name}]", f"quantity = {toml_string(c.quantity)}",
                  f"unit = {toml_string(SI_UNITS[c.quantity])}", f"coupling = {toml_string(c.coupling)}",
                  f"sensor = {toml_string(c.sensor)}", f"placement = {toml_string(c.placement)}",
                  f"position = [{pos}]", f"direction = [{direction}]"]
    return "\n".join(lines) + "\n"


def save_dataset(ds: RigDataset, directory: str | Path) -> Path:
    """Write ``ds`` to ``directory`` (created if needed) in SI units; returns the sidecar path."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    columns = {"t": pa.array(ds.time)}
    for i, c in enumerate(ds.channels):
        columns[c.name] = pa.array(np.ascontiguousarray(ds.signals[:, i], dtype=float))
    pq.write_table(pa.table(columns), directory / SIGNALS)
    sidecar = directory / SIDECAR
    sidecar.write_text(_sidecar_text(ds))
    return sidecar


# ----------------------------------------------------------------------------- loading
def _quantity(text, unit, element, src: SourceMap, *keys):
    return to_si(text, unit, element=element, source=src.where(*keys))


def _require(table: dict, key: str, element: str, src: SourceMap, *keys, kind=None):
    if key not in table:
        raise InputError(element, f"required key '{key}' is missing", None,
                         f"add {key} = ... to the sidecar", src.where(*keys))
    value = table[key]
    if kind is not None and (not isinstance(value, kind) or isinstance(value, bool)):
        what = {int: "an integer", dict: "a table", str: "a string"}.get(kind, kind.__name__)
        raise InputError(f"{element}.{key}", f"must be {what}", value, f"write {key} as {what}",
                         src.where(*keys, key))
    return value


def _unit_factor(name: str, quantity: str, unit, src: SourceMap) -> float:
    where = src.where("channels", name, "unit")
    si = SI_UNITS[quantity]
    if not isinstance(unit, str) or not unit.strip():
        raise UnitError(f"channel '{name}'", "unit must be a non-empty string", unit,
                        f'write unit = "{si}"', where)
    try:
        parse_unit(unit)
    except UnitError:
        raise UnitError(f"channel '{name}'", f"unit must be a known unit of {quantity}", unit,
                        f'use e.g. "{si}" (standard gravity is "g0", not "g")', where) from None
    try:
        return to_si(f"1 {unit}", si, element=f"channel '{name}'", source=where)
    except UnitError:
        raise UnitError(f"channel '{name}'", f"unit must be a unit of {quantity} ({si})", unit,
                        f'give the {quantity} in {si} or an equivalent unit', where) from None


def _vector(value, element, unit, src, *keys, unit_required=True) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 3:
        raise InputError(element, "must be a list of 3 values (x, y, z in the rig frame)", value,
                         'write e.g. ["1450 mm", "700 mm", "600 mm"]' if unit_required else "write e.g. [1, 0, 0]",
                         src.where(*keys))
    if unit_required:
        return np.array([_quantity(v, unit, element, src, *keys) for v in value])
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise InputError(element, "must be 3 numbers", value, "write e.g. [1, 0, 0]", src.where(*keys))
    return np.asarray(value, dtype=float)


def _channel(name: str, table, src: SourceMap) -> tuple[ChannelInfo, float]:
    at = ("channels", name)
    if name not in CHANNEL_NAMES:
        raise InputError(f"channel '{name}'", "is not a channel of Table 3.1", name,
                         "use a1x..a9z, p, F or x", src.where(*at))
    if not isinstance(table, dict):
        raise InputError(f"channel '{name}'", "must be a table", table, f"write [channels.{name}]",
                         src.where(*at))
    expected = "acceleration" if name not in DC_CHANNELS else DC_CHANNELS[name][0]
    quantity = _require(table, "quantity", f"channel '{name}'", src, *at, kind=str)
    if quantity != expected:
        raise InputError(f"channel '{name}'", f"quantity must be '{expected}'", quantity,
                         f'write quantity = "{expected}"', src.where(*at, "quantity"))
    factor = _unit_factor(name, quantity, _require(table, "unit", f"channel '{name}'", src, *at), src)
    coupling = _require(table, "coupling", f"channel '{name}'", src, *at)
    if coupling not in _COUPLINGS:
        raise InputError(f"channel '{name}'", "coupling must be 'AC' or 'DC'", coupling,
                         'write coupling = "AC" (accelerometers) or "DC"', src.where(*at, "coupling"))
    position = _vector(_require(table, "position", f"channel '{name}'", src, *at),
                       f"channel '{name}' position", "m", src, *at, "position")
    direction = _vector(_require(table, "direction", f"channel '{name}'", src, *at),
                        f"channel '{name}' direction", None, src, *at, "direction", unit_required=False)
    norm = float(np.linalg.norm(direction))
    if not math.isfinite(norm) or norm < 1e-9:
        raise InputError(f"channel '{name}' direction", "must be a non-zero vector", direction.tolist(),
                         "give the sensing axis in the rig frame, e.g. [1, 0, 0]", src.where(*at, "direction"))
    info = ChannelInfo(name=name, quantity=quantity, unit=table["unit"], coupling=coupling,
                       sensor=str(table.get("sensor", sensor_of(name))),
                       placement=str(table.get("placement", "")), position=position,
                       direction=direction / norm)
    return info, factor


def _read_sidecar(path: Path):
    if path.is_dir() and not (path / SIDECAR).exists() and (path / "dataset" / SIDECAR).is_file():
        path = path / "dataset"    # the --out directory of calib simulate / calib data generate RIG
    if path.is_dir():
        path = path / SIDECAR
    if path.is_file() and path.suffix.lower() in (".csv", ".tsv", ".txt", ".dat", ".xlsx", ".xls"):
        raise InputError("dataset", "must be a dataset directory (dataset.toml + signals.parquet); this is a lab file",
                         str(path), f"import it first: calib data import {path} --out DIR (see calib data import --help)")
    if not path.is_file():
        raise InputError("dataset", "sidecar file not found", str(path),
                         f"a dataset is a directory with {SIDECAR} and {SIGNALS}; "
                         "create it with `calib data generate` or an importer")
    from core.tomlsource import read_text

    text = read_text(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"sidecar {path.name}", "must be valid TOML", str(exc),
                         "fix the syntax at the position given", str(path)) from None
    return path, SourceMap.from_text(text, path, unknown_line=1), doc


def dataset_provenance(path: str | Path) -> dict:
    """The ``[provenance]`` strings of a dataset's sidecar, without reading its signals ({} if it has none)."""
    _, _, doc = _read_sidecar(Path(path))
    prov = doc.get("provenance", {})
    return {str(k): str(v) for k, v in prov.items()} if isinstance(prov, dict) else {}


def _read_signals(path: Path, src: SourceMap):
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not path.is_file():
        raise InputError("signals", "file named by the sidecar not found", str(path),
                         "put the Parquet file next to the sidecar or fix 'signals ='", src.where("signals"))
    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError) as exc:
        raise InputError("signals", "must be a readable Parquet file", f"{path.name}: {exc}",
                         "re-export the signals (the file is corrupt or not Parquet)", str(path)) from None


def _column(table, name: str, path: Path) -> np.ndarray:
    import pyarrow as pa

    col = table.column(name)
    if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
        raise InputError(f"channel '{name}'", "must be a numeric column", str(col.type),
                         "store the signal as float64", str(path))
    if col.null_count:
        raise InputError(f"channel '{name}'", "must not have missing values", f"{col.null_count} nulls",
                         "fill or cut the gap before saving", str(path))
    values = col.to_numpy().astype(float)
    bad = ~np.isfinite(values)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise InputError(f"channel '{name}'", "must be finite (no NaN or inf)",
                         f"{int(bad.sum())} non-finite samples, first at row {first}",
                         "interpolate or cut the bad samples", str(path))
    return values


def load_dataset(path: str | Path, *, expected_sample_rate: float | None = None,
                 require_all_channels: bool = True) -> RigDataset:
    """Load and validate a dataset directory (or its ``dataset.toml``).

    Parameters
    ----------
    path : dataset directory or sidecar file
    expected_sample_rate : Hz; when given, a dataset at another rate is an error
    require_all_channels : every channel of Table 3.1 must be present (default)

    Raises
    ------
    InputError
        one per broken rule, see ``docs/dataset.md`` for the list.
    """
    sidecar, src, doc = _read_sidecar(Path(path))
    fmt = doc.get("format")
    if fmt != FORMAT:
        raise InputError("format", f"must be '{FORMAT}'", fmt, f'write format = "{FORMAT}"', src.where("format"))
    version = doc.get("format_version")
    if version != FORMAT_VERSION:
        raise InputError("format_version", f"must be {FORMAT_VERSION}", version,
                         f"write format_version = {FORMAT_VERSION}", src.where("format_version"))
    fs = _quantity(_require(doc, "sample_rate", "dataset", src), "Hz", "sample_rate", src, "sample_rate")
    if not (math.isfinite(fs) and fs > 0):
        raise InputError("sample_rate", "must be > 0 Hz", doc["sample_rate"], 'write e.g. "12.5 kHz"',
                         src.where("sample_rate"))
    if expected_sample_rate is not None and abs(fs - expected_sample_rate) > 1e-9 * expected_sample_rate:
        raise InputError("sample_rate", f"must be {expected_sample_rate:g} Hz for this analysis", f"{fs:g} Hz",
                         "resample the measurement or pass the rate it was recorded at", src.where("sample_rate"))
    n_declared = _require(doc, "n_samples", "dataset", src, kind=int)
    start = _quantity(doc.get("start_time", "0 s"), "s", "start_time", src, "start_time")
    cond = _require(doc, "condition", "dataset", src, kind=dict)
    condition = OperatingCondition(
        brake_pressure=_quantity(_require(cond, "brake_pressure", "condition", src, "condition"), "Pa",
                                 "condition.brake_pressure", src, "condition", "brake_pressure"),
        ramp_speed=_quantity(_require(cond, "ramp_speed", "condition", src, "condition"), "m/s",
                             "condition.ramp_speed", src, "condition", "ramp_speed"))
    provenance = doc.get("provenance", {})
    if not isinstance(provenance, dict):
        raise InputError("provenance", "must be a table", provenance, "write [provenance]", src.where("provenance"))
    channel_tables = _require(doc, "channels", "dataset", src, kind=dict)
    infos, factors = [], []
    for name, table in channel_tables.items():
        info, factor = _channel(name, table, src)
        infos.append(info)
        factors.append(factor)
    if require_all_channels:
        missing = [c for c in CHANNEL_NAMES if c not in channel_tables]
        if missing:
            raise InputError("channels", "every channel of Table 3.1 must be described", ", ".join(missing),
                             "add a [channels.NAME] table for each missing channel", str(sidecar))
    signals_path = sidecar.parent / str(doc.get("signals", SIGNALS))
    table = _read_signals(signals_path, src)
    for info in infos:
        if info.name not in table.column_names:
            raise InputError(f"channel '{info.name}'", "is described in the sidecar but has no column in the signals",
                             f"columns: {', '.join(table.column_names)}", "add the column or remove the table",
                             src.where("channels", info.name))
    described = {c.name for c in infos} | {"t"}
    extra = [c for c in table.column_names if c not in described]
    if extra:
        warnings.warn(f"{signals_path}: columns without a [channels.NAME] table are ignored: {', '.join(extra)}",
                      stacklevel=2)
    if table.num_rows != n_declared:
        raise InputError("signals", "must have n_samples rows", f"{table.num_rows} rows, n_samples = {n_declared}",
                         "fix n_samples or re-export the signals (truncated file?)", src.where("n_samples"))
    if n_declared < 2:
        raise InputError("n_samples", "must be at least 2", n_declared, "record a longer run", src.where("n_samples"))
    if "t" in table.column_names:
        t = _column(table, "t", signals_path)
        dt = np.diff(t)
        if np.max(np.abs(dt * fs - 1.0)) > _DT_RTOL:
            raise InputError("sample_rate", "must match the time column of the signals",
                             f"sidecar {fs:g} Hz, time column {1 / np.median(dt):.6g} Hz",
                             "fix sample_rate (or resample to a uniform grid)", src.where("sample_rate"))
    data = np.column_stack([_column(table, c.name, signals_path) * k for c, k in zip(infos, factors)])
    return RigDataset(signals=data, channels=tuple(infos), sample_rate=fs, condition=condition,
                      provenance={str(k): str(v) for k, v in provenance.items()}, start_time=start)
