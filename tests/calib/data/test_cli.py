"""`calib data ...`, `calib ods`, `calib wire-id` through calib.cli.main (JSON and exit codes)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from calib import cli


@pytest.fixture(autouse=True)
def only_data_commands(monkeypatch):
    # the other command modules are built on other branches; test this one through the real main()
    monkeypatch.setattr(cli, "COMMAND_MODULES", ("calib.commands.data",))


def _run(capsys, *argv):
    code = cli.main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_generate_show_spectrum_ods_json(tmp_path, capsys):
    out = tmp_path / "syn"
    code, text, _ = _run(capsys, "data", "generate", "--synthetic", "--duration", "3 s", "--seed", "4",
                         "--pressure", "8bar", "--speed", "4mm/s", "--out", str(out), "--json")
    assert code == 0
    gen = json.loads(text)
    assert gen["sample_rate_hz"] == 12500.0 and gen["n_samples"] == 37500
    code, text, _ = _run(capsys, "data", "show", str(out), "--json", "--plot", str(tmp_path / "png"))
    show = json.loads(text)
    assert code == 0 and len(show["channels"]) == 30
    assert show["condition"] == {"brake_pressure_pa": 8e5, "ramp_speed_m_per_s": pytest.approx(4e-3)}
    # stick-slip of the generated rod force: within the 3 s record's resolution (0.33 Hz)
    assert abs(show["stick_slip"]["frequency_hz"] - gen["true_stick_slip_frequency_hz"]) <= 1 / 3.0
    assert (tmp_path / "png" / "quick_look.png").stat().st_size > 10_000
    # generator: 1100 N peaks at 8 bar -> eq. (4.10) 1100*0.18/(2 pi 0.03^2 8e5 0.137) = 0.3195
    assert show["static_friction_eq_4_10"]["mu_s_mean_peak"] == pytest.approx(0.3195, rel=3e-3)
    code, text, _ = _run(capsys, "data", "spectrum", str(out), "--channel", "a1x", "--json",
                         "--plot", str(tmp_path / "png"))
    spec = json.loads(text)
    assert code == 0 and spec["resolution_hz"] == pytest.approx(1 / 3.0)
    # the two generator modes (25, 41 Hz) from the FRF, within its resolution (2^14-sample
    # segments of the 3 s record: 0.76 Hz)
    res = spec["resonances_from_rod_force_frf"]
    for f in (25.0, 41.0):
        assert min(abs(np.asarray(res["frequencies_hz"]) - f)) <= res["resolution_hz"]
    assert len(spec["plots"]) == 2 and all((tmp_path / "png" / p).exists() for p in
                                           ("spectrum_a1x.png", "spectrogram_a1x.png"))
    code, text, _ = _run(capsys, "ods", str(out), "--freq", "41", "--json", "--plot", str(tmp_path / "png"),
                         "--animate")
    ods = json.loads(text)
    assert code == 0 and ods["kind"] == "rotational" and ods["frequency_hz"] == pytest.approx(41.0, abs=1 / 3.0)
    assert np.asarray(ods["animation_frames_m"]).shape == (24, 8, 3)
    assert any(p.endswith(".png") for p in ods["plots"]) and any(p.endswith(".gif") for p in ods["plots"])


def test_ods_text_labels_the_axes_and_speaks_mm(tmp_path, capsys):
    """issue 20: '|u| = 9.118e-05, 4.119e-09, 9.075e-07 m' (SI, unlabelled); now a table per sensor with the
    axes named, in the engineer's mm, the same numbers as the JSON's metres (x 1000)."""
    out = tmp_path / "syn"
    assert _run(capsys, "data", "generate", "--synthetic", "--duration", "3 s", "--out", str(out))[0] == 0
    code, text, _ = _run(capsys, "ods", str(out), "--freq", "41")
    assert code == 0
    lines = text.splitlines()
    assert lines[1].startswith("pivot (x, z) = (") and lines[1].endswith(" mm)")
    assert lines[2] == "displacement amplitude |u| per sensor, mm:"
    assert lines[3].split() == ["sensor", "x", "y", "z"]
    doc = json.loads(_run(capsys, "ods", str(out), "--freq", "41", "--json")[1])
    a1 = lines[4].split()
    assert a1[0] == "a1" and [float(v) for v in a1[1:]] == pytest.approx(
        [1e3 * u for u in doc["displacement_amplitude_m"][0]], rel=5e-3)    # 3 significant digits shown


def test_wire_id_json_carries_printed_and_corrected_values(capsys):
    code, text, _ = _run(capsys, "wire-id", "--json")
    doc = json.loads(text)
    assert code == 0
    assert doc["axial_stiffness_n"] == pytest.approx(2.0224e5, rel=1e-4)       # eq. (4.5)
    assert doc["printed_gamma_coefficient_without_mass"] == pytest.approx(25.08, rel=2e-3)  # eq. (4.9) as printed
    assert doc["gamma_coefficient_ns_per_m_sqrt_m"] == pytest.approx(79.41, abs=0.01)      # corrected
    assert doc["k_n_per_m"] == pytest.approx(3.548e5, rel=1e-3)                 # at 0.57 m
    assert doc["mu_s_eq_4_10"] == pytest.approx(0.3277, abs=1e-4)


@pytest.mark.parametrize("argv, message", [
    (["data", "generate", "RIG", "--pressure", "8bar", "--speed", "4mm/s", "--out", "X"],
     "rig: must be a .toml path or a packaged rig name, got 'RIG'"),
    (["data", "generate", "--out", "X"], "needs a RIG file or --synthetic"),
    (["data", "generate", "--synthetic", "--pressure", "8 m", "--out", "X"], "--pressure: unit must be compatible with Pa"),
    (["data", "show", "/nonexistent/ds"], "dataset: sidecar file not found"),
    (["wire-id", "--f1", "41", "--f2", "40.7"], "half-power points: must satisfy f1 < f0 < f2"),
])
def test_errors_exit_2_with_one_line(capsys, argv, message):
    code, _, err = _run(capsys, *argv)
    assert code == 2
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_ods_frequency_errors(tmp_path, capsys):
    out = tmp_path / "syn"
    _run(capsys, "data", "generate", "--synthetic", "--duration", "1 s", "--out", str(out))
    code, _, err = _run(capsys, "ods", str(out), "--freq", "9000")
    assert code == 2 and "frequency: must be below Nyquist (6250 Hz)" in err
    code, _, err = _run(capsys, "data", "spectrum", str(out), "--channel", "a10z")
    assert code == 2 and "channel: must be one of the dataset's channels" in err


def test_json_has_no_nan_even_without_stick_slip(tmp_path, capsys):
    out = tmp_path / "short"
    # 0.2 s: shorter than one stick-slip cycle, the truth frequency is undefined
    code, text, _ = _run(capsys, "data", "generate", "--synthetic", "--duration", "0.2 s", "--out", str(out), "--json")
    assert code == 0 and "NaN" not in text and json.loads(text)["true_stick_slip_frequency_hz"] is None
    code, text, _ = _run(capsys, "data", "show", str(out), "--json")
    doc = json.loads(text)
    assert doc["stick_slip"]["has_stick_slip"] is False and doc["stick_slip"]["frequency_hz"] is None
    assert "NaN" not in text and "Infinity" not in text


def test_generate_rig_with_an_effect_at_the_rig_files_pressure(tmp_path, capsys):
    out = tmp_path / "gen"
    code, text, _ = _run(capsys, "data", "generate", "thesis", "--friction", "switch", "--duration", "1 s",
                         "--speed", "4mm/s", "--effect", "kind=added_mass, name=m, body=disc, mass=0.5 kg",
                         "--out", str(out), "--json")
    doc = json.loads(text)
    assert code == 0 and doc["brake_pressure_pa"] == pytest.approx(8e5)       # the rig file's chamber pressure
    from calib.data.dataset import load_dataset

    ds = load_dataset(out / "dataset")
    # the p channel reads the set pressure (plus the chain's 100 Pa noise)
    assert ds.column("p").mean() == pytest.approx(8e5, abs=20)
    summary = json.loads((out / "summary.json").read_text())
    assert [e["effect"] for e in summary["effects"]] == ["m"]                 # apart from the dataset directory
    assert "effect" not in (out / "dataset" / "dataset.toml").read_text()


def test_generate_refuses_setting_the_operating_condition_twice(capsys):
    code, _, err = _run(capsys, "data", "generate", "thesis", "--set", "drive.speed=2 mm/s", "--out", "X")
    assert code == 2
    assert err == ("calib: error: --set: must not set the operating condition (it comes from --pressure and --speed), "
                   "got ['drive.speed']; drop the --set and give --pressure / --speed\n")


def test_a_generate_output_directory_reads_as_its_dataset(tmp_path):
    """calib data generate RIG --out DIR writes DIR/dataset and DIR/summary.json: DIR itself is accepted
    wherever a dataset is read (the engineer passes on what they gave to --out)."""
    from calib.data.dataset import load_dataset
    from calib.data.synthetic import write_synthetic_dataset

    made = write_synthetic_dataset(tmp_path / "run" / "dataset", duration=1.0, seed=1)
    assert load_dataset(tmp_path / "run").n_samples == made.dataset.n_samples
