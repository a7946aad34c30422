"""``calib modes``: table and JSON. Built on a local parser: calib.cli's module list also names
commands of other branches."""
import argparse
import json

import pytest

from calib.commands import rig
from core.errors import InputError


def _run(argv):
    parser = argparse.ArgumentParser()
    rig.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.func(args)


def test_modes_json_has_labels_and_si_keys(capsys):
    assert _run(["modes", "thesis", "--bushings", "thesis-calibrated", "--max-frequency", "80", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    labels = {m["label"]: m["frequency_hz"] for m in doc["modes"] if m["label"]}
    assert set(labels) == {"A", "B"}
    # the thesis anchor, Table 6.1 modes 17/19 within the fitted 5 %
    assert labels["A"] == pytest.approx(31.07, rel=0.05) and labels["B"] == pytest.approx(49.36, rel=0.05)
    assert doc["bushings"] == "thesis-calibrated" and doc["n_overdamped_filtered"] > 0


def test_modes_text_and_overrides(capsys):
    assert _run(["modes", "thesis", "--set", "body.caliper.mass=5 kg", "--max-frequency", "60"]) == 0
    out = capsys.readouterr().out
    assert "A (translational)" in out and "nominal bushings" in out


def test_bad_override_is_one_clear_error():
    with pytest.raises(InputError, match="did you mean body.caliper.mass"):
        _run(["modes", "thesis", "--set", "body.calliper.mass=5"])
    with pytest.raises(InputError, match="must be PATH=VALUE"):
        _run(["modes", "thesis", "--set", "body.caliper.mass"])


def test_modes_plot_writes_a_png(tmp_path, capsys):
    out = tmp_path / "modes.png"
    assert _run(["modes", "thesis", "--bushings", "thesis-calibrated", "--plot", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["plot"] == str(out) and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
