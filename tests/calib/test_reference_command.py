"""``calib reference``: the summary, --json, plots, and one-line errors with exit code 2."""
import json

import pytest

from calib.cli import main


def test_sdof_switch_json_gives_the_closed_form_frequency(capsys):
    assert main(["reference", "sdof", "--friction", "switch", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # closed form of issue 2 for v = 1 m/s, m = 2 kg, k = 10 kN/m, N = 10 kN, mu 0.5 -> 0.4: 4.025725 Hz;
    # the analysis times cycles at its 1e-9 m/s band edges on the 1e-4 s output grid: 1e-6 relative
    assert doc["stick_slip"]["frequency_hz"] == pytest.approx(4.025725, rel=1e-6)
    assert doc["solver"].startswith("event-driven")
    assert [e["kind"] for e in doc["transitions"][:2]] == ["slip", "stick"]


def test_three_dof_says_there_is_no_stick_slip_and_plots(tmp_path, capsys):
    assert main(["reference", "3dof", "--plot", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "no stick-slip: no sustained stick-slip" in out  # Octave README: the disc runs away
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["3dof_eigenvalues.png", "3dof_friction_curve.png", "3dof_phase.png", "3dof_time_histories.png"]
    assert all(p.stat().st_size > 10_000 for p in tmp_path.iterdir())


@pytest.mark.parametrize("argv,message", [
    (["reference", "3dof", "--set", "k3=3000"], "calib: error: parameter 'k3': needs a unit (it is a quantity in N/m: a bare number is read as 3000 N/m"),
    (["reference", "3dof", "--set", "k9=3 N/m"], "calib: error: parameter 'k9': must be one of"),
    (["reference", "3dof", "--set", "k3=-3 N/m"], "calib: error: parameter 'k3': must be a finite value > 0, got -3.0"),
    (["reference", "sdof", "--duration", "2 kg"], "calib: error: --duration: unit must be compatible with s"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1 and "Traceback" not in err
