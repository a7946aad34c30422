"""``calib stability``: JSON document, error line and plots (parser built from the command module alone)."""
from __future__ import annotations

import argparse
import json

import pytest

from calib.commands import stability
from core.errors import CalibError
from model.reference import SDOF_CASE_A_FRICTION


def run(argv, capsys):
    """Parse and run like calib.cli.main does (CalibError -> one line on stderr, exit 2)."""
    parser = argparse.ArgumentParser(prog="calib")
    stability.register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
    except CalibError as exc:
        print(f"calib: error: {exc}", file=__import__("sys").stderr)
        code = 2
    out = capsys.readouterr()
    return code, out.out, out.err


def test_sdof_json_has_eigenvalues_and_the_criterion_in_si(capsys):
    code, out, _ = run(["stability", "sdof", "--set", "k=20 N/mm", "--v-rel0", "1 mm/s", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    assert doc["parameters_si"]["k"] == 2.0e4  # 20 N/mm in N/m
    friction_damping = 1.0e4 * float(SDOF_CASE_A_FRICTION.dmu_dv(1e-3))  # N * mu'(1 mm/s), thesis N = 10 kN
    crit = doc["negative_damping_criterion"]
    assert crit["effective_damping_n_s_per_m"] == pytest.approx(friction_damping, rel=1e-12)
    assert crit["unstable"] is True
    # sum of the two eigenvalues = -c_eff / m (m = 2 kg): the printed numbers are the linearization's
    total = sum(row["real_part_per_s"] for row in doc["eigenvalues"])
    assert total == pytest.approx(-friction_damping / 2.0, rel=1e-9)
    assert doc["sweep"] is None and doc["study"] is None


def test_value_without_unit_is_one_clear_error(capsys):
    code, out, err = run(["stability", "sdof", "--set", "k=20"], capsys)
    assert code == 2 and out == ""
    assert err == ("calib: error: parameter 'k': needs a unit (it is a quantity in N/m: a bare number is read as "
                   "20 N/m, not N/mm), got '20'; write it as \"20 N/mm\"\n")


def test_three_dof_sweep_reports_the_crossing_and_writes_plots(tmp_path, capsys):
    code, out, _ = run(["stability", "3dof", "--sweep", "k2", "--from", "1000 N/mm", "--to", "10000 N/mm",
                        "--n", "30", "--json", "--plot", str(tmp_path)], capsys)
    assert code == 0
    doc = json.loads(out)
    (crossing,) = doc["sweep"]["crossings"]
    # Independent check with the explicit state matrix A = [[0, I], [-M^-1 K, -M^-1 C_eff]] (numpy eig):
    # one more complex pair has Re > 0 just above the reported k3 than just below it.
    k3 = crossing["parameter_value"]
    counts = [_unstable_complex(k3 * f) for f in (1 - 1e-4, 1 + 1e-4)]
    assert counts[1] == counts[0] + 2
    assert crossing["frequency_hz"] == pytest.approx(_frequency_nearest_axis(k3), rel=1e-4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["3dof_complex_plane.png", "3dof_eigenvalue_map.png",
                                                          "3dof_eigenvalues.png"]


def _state_eigenvalues(k3):
    import numpy as np

    from model.reference import THESIS_3DOF_FRICTION, ThreeDofParameters, three_dof_system, with_overrides
    system = three_dof_system(with_overrides(ThreeDofParameters(), {"k3": k3}))
    c_eff = system.C + system.normal_force * float(THESIS_3DOF_FRICTION.dmu_dv(1e-3)) * np.outer(system.w, system.w)
    minv = np.linalg.inv(system.M)
    a = np.block([[np.zeros((3, 3)), np.eye(3)], [-minv @ system.K, -minv @ c_eff]])
    return np.linalg.eigvals(a)


def _unstable_complex(k3):
    lam = _state_eigenvalues(k3)
    return int(((lam.real > 0) & (abs(lam.imag) > 1e-6)).sum())


def _frequency_nearest_axis(k3):
    import numpy as np
    lam = _state_eigenvalues(k3)
    lam = lam[abs(lam.imag) > 1e-6]
    return float(abs(lam[np.argmin(abs(lam.real))].imag) / (2 * np.pi))
