"""Dataset format: round trip, and one clear message per malformed dataset (corpus of 24)."""
from __future__ import annotations

import re

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from calib import cli
from calib.data.channels import CHANNEL_NAMES
from calib.data.dataset import load_dataset, save_dataset
from core.errors import InputError


def test_round_trip_is_exact_in_si(small_dataset_dir):
    ds = load_dataset(small_dataset_dir)
    again = small_dataset_dir.parent / "again"
    save_dataset(ds, again)
    back = load_dataset(again)
    assert back.channel_names == CHANNEL_NAMES
    np.testing.assert_array_equal(back.signals, ds.signals)  # float64 through Parquet: bit exact
    assert back.sample_rate == 12500.0 and back.n_samples == 2500
    assert back.condition.brake_pressure == 8e5 and back.condition.ramp_speed == pytest.approx(4e-3, rel=1e-15)
    for a, b in zip(back.channels, ds.channels):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.direction, b.direction)
        assert (a.coupling, a.placement) == (b.coupling, b.placement)
    assert back.info("a1x").coupling == "AC" and back.info("F").coupling == "DC"


def test_units_are_converted_on_load(small_dataset_dir):
    si = load_dataset(small_dataset_dir)
    toml = small_dataset_dir / "dataset.toml"
    text = toml.read_text()
    # declare a1x in standard gravities and p in bar: the stored numbers now mean g0 and bar
    text = text.replace('[channels.a1x]\nquantity = "acceleration"\nunit = "m/s^2"',
                        '[channels.a1x]\nquantity = "acceleration"\nunit = "g0"')
    text = text.replace('[channels.p]\nquantity = "pressure"\nunit = "Pa"',
                        '[channels.p]\nquantity = "pressure"\nunit = "bar"')
    toml.write_text(text)
    ds = load_dataset(small_dataset_dir)
    # 1 g0 = 9.80665 m/s^2 (CGPM 1901), 1 bar = 1e5 Pa (definitions)
    np.testing.assert_allclose(ds.column("a1x"), 9.80665 * si.column("a1x"), rtol=1e-15)
    np.testing.assert_allclose(ds.column("p"), 1e5 * si.column("p"), rtol=1e-15)


def _edit_toml(old, new, count=1):
    def edit(d):
        path = d / "dataset.toml"
        text = path.read_text()
        assert old in text, old
        path.write_text(text.replace(old, new, count))
    return edit


def _remove_block(name):
    def edit(d):
        path = d / "dataset.toml"
        text = path.read_text()
        text = re.sub(rf"\[channels\.{name}\]\n(?:[^\[\n].*\n)*\n?", "", text)
        path.write_text(text)
    return edit


def _edit_parquet(change):
    def edit(d):
        path = d / "signals.parquet"
        path.write_bytes(b"") if change is None else pq.write_table(change(pq.read_table(path)), path)
    return edit


def _set_column(name, values_fn):
    def change(table):
        i = table.column_names.index(name)
        return table.set_column(i, name, values_fn(table.column(name).to_numpy()))
    return change


def _nan_at_10(x):
    x = x.copy()
    x[10] = np.nan
    return pa.array(x)


def _null_at_5(x):
    return pa.array([None if i == 5 else float(v) for i, v in enumerate(x)], type=pa.float64())


def _garbage(d):
    (d / "signals.parquet").write_bytes(b"PAR1 this is not a parquet file at all" * 10)


def _delete(name):
    return lambda d: (d / name).unlink()


# (case, edit, expected message fragment); each fragment is specific to its rule
CORPUS = [
    ("missing sidecar", _delete("dataset.toml"), "dataset: sidecar file not found"),
    ("toml syntax", _edit_toml("n_samples = 2500", "n_samples = = 2500"), "must be valid TOML"),
    ("wrong format", _edit_toml('format = "creepgroan-rig-dataset"', 'format = "other"'),
     "format (FILE:1): must be 'creepgroan-rig-dataset', got 'other'"),
    ("missing sample rate", _edit_toml('sample_rate = "12500.0 Hz"\n', ""), "required key 'sample_rate' is missing"),
    ("sample rate unit", _edit_toml('sample_rate = "12500.0 Hz"', 'sample_rate = "12500 m"'),
     "sample_rate (FILE:4): unit must be compatible with Hz, got '12500 m'"),
    ("sample rate negative", _edit_toml('sample_rate = "12500.0 Hz"', 'sample_rate = "-12.5 kHz"'),
     "sample_rate (FILE:4): must be > 0 Hz"),
    ("wrong sample rate", _edit_toml('sample_rate = "12500.0 Hz"', 'sample_rate = "10 kHz"'),
     "sample_rate (FILE:4): must match the time column of the signals, got 'sidecar 10000 Hz, time column 12500 Hz'"),
    ("missing parquet", _delete("signals.parquet"), "signals (FILE:3): file named by the sidecar not found"),
    ("empty parquet", _edit_parquet(None), "signals (PARQUET): must be a readable Parquet file"),
    ("corrupt parquet", _garbage, "must be a readable Parquet file"),
    ("channel without column", _edit_parquet(lambda t: t.drop_columns(["a3y"])),
     "channel 'a3y' (FILE:"),
    ("channel not described", _remove_block("F"), "channels (FILE): every channel of Table 3.1 must be described, got 'F'"),
    ("wrong length", _edit_toml("n_samples = 2500", "n_samples = 2600"),
     "signals (FILE:5): must have n_samples rows, got '2500 rows, n_samples = 2600'"),
    ("NaN", _edit_parquet(_set_column("a5z", _nan_at_10)),
     "channel 'a5z' (PARQUET): must be finite (no NaN or inf), got '1 non-finite samples, first at row 10'"),
    ("null", _edit_parquet(_set_column("x", _null_at_5)), "channel 'x' (PARQUET): must not have missing values"),
    ("text column", _edit_parquet(_set_column("p", lambda x: pa.array([str(v) for v in x]))),
     "channel 'p' (PARQUET): must be a numeric column"),
    ("unknown unit", _edit_toml('unit = "m/s^2"', 'unit = "blarg/s^2"'),
     "channel 'a1x' (FILE:20): unit must be a known unit of acceleration, got 'blarg/s^2'"),
    ("unit of wrong quantity", _edit_toml('unit = "N"', 'unit = "bar"'),
     "channel 'F' (FILE:"),
    ("bad coupling", _edit_toml('coupling = "AC"', 'coupling = "ICP"'), "coupling must be 'AC' or 'DC', got 'ICP'"),
    ("zero direction", _edit_toml("direction = [1.0, 0.0, 0.0]", "direction = [0, 0, 0]"),
     "channel 'a1x' direction (FILE:25): must be a non-zero vector"),
    ("unknown channel", _edit_toml("[channels.a1x]", "[channels.a10x]"), "channel 'a10x' (FILE:18): is not a channel of Table 3.1"),
    ("pressure without pressure unit", _edit_toml('brake_pressure = "800000.0 Pa"', 'brake_pressure = "8 m"'),
     "condition.brake_pressure (FILE:9): unit must be compatible with Pa, got '8 m'"),
    ("wrong quantity", _edit_toml('quantity = "force"', 'quantity = "torque"'), "channel 'F' (FILE:"),
    ("n_samples not an integer", _edit_toml("n_samples = 2500", "n_samples = 2500.5"),
     "dataset.n_samples (FILE:5): must be an integer, got 2500.5"),
]


@pytest.mark.parametrize("case, edit, fragment", CORPUS, ids=[c[0] for c in CORPUS])
def test_malformed_dataset_gets_its_own_clear_message(small_dataset_dir, case, edit, fragment):
    edit(small_dataset_dir)
    fragment = fragment.replace("FILE", str(small_dataset_dir / "dataset.toml"))
    fragment = fragment.replace("PARQUET", str(small_dataset_dir / "signals.parquet"))
    with pytest.raises(InputError) as info:
        load_dataset(small_dataset_dir)
    assert fragment in str(info.value)


def test_corpus_messages_are_distinct_and_cli_exits_2(tmp_path, small_dataset_dir, capsys, monkeypatch):
    import shutil

    monkeypatch.setattr(cli, "COMMAND_MODULES", ("calib.commands.data",))
    messages = {}
    for k, (case, edit, _) in enumerate(CORPUS):
        d = tmp_path / f"case{k}"
        shutil.copytree(small_dataset_dir, d)
        edit(d)
        code = cli.main(["data", "show", str(d), "--json"])
        err = capsys.readouterr().err.strip()
        assert code == 2, case
        assert err.startswith("calib: error: ") and "Traceback" not in err and err.count("\n") == 0, case
        messages[case] = err.replace(str(d), "DIR")
    assert len(set(messages.values())) == len(CORPUS)  # every rule its own message
    assert len(CORPUS) >= 10


def test_expected_sample_rate_is_enforced(small_dataset_dir):
    with pytest.raises(InputError, match=r"sample_rate \(.*dataset.toml:4\): must be 25000 Hz for this analysis"):
        load_dataset(small_dataset_dir, expected_sample_rate=25000.0)


def test_partial_dataset_needs_the_flag(small_dataset_dir, tmp_path):
    _remove_block("a9x")(small_dataset_dir)
    with pytest.raises(InputError, match="every channel of Table 3.1 must be described, got 'a9x'"):
        load_dataset(small_dataset_dir)
    with pytest.warns(UserWarning, match="ignored: a9x"):   # its column is still in the Parquet file
        ds = load_dataset(small_dataset_dir, require_all_channels=False)
    assert "a9x" not in ds.channel_names and len(ds.channels) == 29


def test_undescribed_extra_column_is_ignored_with_a_warning(small_dataset_dir):
    path = small_dataset_dir / "signals.parquet"
    table = pq.read_table(path)
    pq.write_table(table.append_column("temperature", pa.array(np.zeros(table.num_rows))), path)
    with pytest.warns(UserWarning, match="columns without a \\[channels.NAME\\] table are ignored: temperature"):
        ds = load_dataset(small_dataset_dir)
    assert "temperature" not in ds.channel_names
