"""The rig model as the calibration service's client: recovery, the Bushing_3 claim, bad input, caching."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from calib.models import build_model
from calib.study.runner import run_study
from calib.sensitivity import local
from calib.sensitivity.statements import THESIS_B3_CHANGE, check_claim
from calib.study.spec import read_study_file
from core.errors import EvaluationFailure, InputError
from tests.calib.conftest import ROOT, cli_command


@pytest.fixture(scope="module")
def rig():
    return build_model("rig", "nominal")


# Synthetic truth, factors on Table 5.4 (B2 tied to B1): two stiffnesses that move modes A and B,
# and a rotational damping (1e-6 N*m*s/rad, a placeholder in the tables) that moves neither.
TRUTH = {"bushing.B3.k.z": 0.7, "bushing.B1.k.z": 0.8, "bushing.B4.c.rx": 2.0}

STUDY = """[study]
name = "rig_recovery"
seed = 1

[model]
name = "rig"
parameter_set = "nominal"

[targets]
file = "targets.toml"

[[parameters]]
path = "bushing.B3.k.z"
bounds = ["450 N/mm", "4500 N/mm"]
[[parameters]]
path = "bushing.B1.k.z"
bounds = ["270 N/mm", "2700 N/mm"]
[[parameters]]
path = "bushing.B4.c.rx"
bounds = ["1e-7 N*m*s/rad", "1e-5 N*m*s/rad"]

[ties]
"bushing.B2.k.z" = "bushing.B1.k.z"

[optimizer]
method = "least_squares"
n_trials = 80
settings = { diff_step = 1e-4, ftol = 1e-8, xtol = 1e-8, gtol = 1e-8 }
"""

# Round-off of the mode frequencies, relative: 2x the largest measured (1.1e-7: spread of the features
# under 1e-13 relative changes of the parameters, and their differences between the OpenBLAS kernels
# Prescott, Nehalem, Sandybridge and Haswell, at the nominal and at TRUTH; the eigen-solve of the
# stick state's matrix, whose entries reach 2e14 1/s^2, docs/notes/kernels.md)
MODE_ROUNDOFF = 2e-7


def _targets(values: dict) -> str:
    # sigma 0.05 Hz: a tenth of the ODS resolution (targets/rig_4mms_8bar.toml), tight enough that a
    # fit off by one sigma is visibly not a recovery
    rows = [f'[[targets]]\nname = "{k}"\nfeature = "{k}"\nvalue = "{v!r} Hz"\nuncertainty = "0.05 Hz"\n'
            for k, v in values.items()]
    return '[target_set]\nname = "synthetic_rig"\n\n' + "\n".join(rows)


def test_recovery_within_identifiable_subspace(rig, tmp_path):
    nominal = rig.parameters.nominal()
    truth = {p: f * nominal[p] for p, f in TRUTH.items()}
    truth["bushing.B2.k.z"] = truth["bushing.B1.k.z"]
    made = rig.evaluate(truth)
    (tmp_path / "targets.toml").write_text(_targets({k: made[k] for k in ("mode_a_frequency", "mode_b_frequency")}))
    (tmp_path / "study.toml").write_text(STUDY)
    spec = read_study_file(tmp_path / "study.toml", storage=f"sqlite:///{tmp_path / 'db.sqlite'}")
    _, result = run_study(spec)
    assert result.n_failed_total == 0
    # the report's identifiable subspace at the truth: rank 2, the rotational damping undetermined
    problem = spec.problem
    x_true = problem.space.as_vector(truth)
    sens = local.analyze(problem, x_true, at="truth")
    assert sens.rank == 2
    assert sens.undetermined == ("bushing.B4.c.rx",)
    # the synthetic targets are reproduced as far as the optimizer's stopping rules and the features'
    # round-off let any machine: noise-free data, so trf stops either on xtol after a Gauss-Newton
    # step dx = -J^+ r, which leaves |r| <= s_max |dx| < s_max xtol (xtol + |x|) (1.8e-5 here), or
    # where no step lowers the cost any more: the fit's and the targets' own round-off, 2 MODE_ROUNDOFF
    # f / sigma (2.6e-4 and 4.1e-4). Measured 7e-6. (A trust-region stall, as with scipy's dense
    # subproblem solver on this rank-deficient problem, stopped on xtol at |r| 0.02: it fails here.)
    f_over_sigma = np.array([made["mode_a_frequency"], made["mode_b_frequency"]]) / 0.05
    floor = 2 * MODE_ROUNDOFF * f_over_sigma
    xtol_term = sens.singular_values[0] * 1e-8 * (1e-8 + np.linalg.norm(result.best_x))
    r = np.asarray(result.best_residuals)
    assert np.all(np.abs(r) <= floor + xtol_term), (r, floor + xtol_term)
    # inside that subspace (the damping's column is exactly 0: the first two coordinates) the truth is
    # recovered to what those residuals and the round-off allow: J (x - x_true) = r - (round-off of the
    # fit's features - that of the targets), so |x - x_true| <= (|r| + |floor|) / s_min (ln units,
    # linearized: the second-order term, ~14 sigma per ln^2 times |x - x_true|^2, is below 1e-8)
    err = np.asarray(result.best_x) - x_true
    bound = (np.linalg.norm(r) + np.linalg.norm(floor)) / sens.singular_values[1]
    assert np.linalg.norm(err[:2]) <= bound, (err, bound)
    assert bound < 1e-3        # better than 0.1 % on both stiffnesses


def test_bushing_3_claim_is_computed_and_not_confirmed(rig):
    path = "bushing.B3.k.z"
    claim = rig.claims()[0]
    assert claim[0] == path
    targets = read_study_file(Path(ROOT, "studies", "rig_4mms_8bar.toml"), storage="sqlite:///:memory:").problem.targets
    res = check_claim(rig, {}, path, claim[1], claim[2], claim[3], targets)
    # independent finite difference, wider step (x/÷ 1.2): the claim's sensitivities are the local slope
    p0 = rig.parameters.nominal()[path]
    hi, lo = rig.evaluate({path: p0 * 1.2}), rig.evaluate({path: p0 / 1.2})
    for f in ("mode_a_frequency", "mode_b_frequency"):
        fd = (math.log(hi[f]) - math.log(lo[f])) / (2 * math.log(1.2))
        # 0.01 absolute: the features are smooth in ln k over +-18 % (curvature measured < 0.02 per ln^2)
        assert res.sensitivities[f] == pytest.approx(fd, abs=0.01)
    # this rig model (pad stick springs 1.14e7 N/m): B3 k.z moves mode B (S = +0.065 at nominal, as the
    # thesis says) but also mode A (S = +0.056), against the claim; with rigid pad locks mode B hardly
    # moved (S = +0.008, session 1): mode B's shape involves the pads' tangential compliance
    assert res.moves == {"mode_b_frequency": True, "mode_a_frequency": True}
    assert res.confirmed is False
    assert "stick_slip_frequency" in res.unavailable or "stick_slip_frequency" in res.moves
    # thresholds from the measurement targets: sigma/value / |ln(900/1500)| (0.63 Hz of 41 Hz, of 25 Hz)
    assert res.thresholds["mode_b_frequency"] == pytest.approx(0.63 / 41 / THESIS_B3_CHANGE)
    assert res.thresholds["mode_a_frequency"] == pytest.approx(0.63 / 25 / THESIS_B3_CHANGE)
    assert res.statement.startswith("This model does not confirm")
    # in the rig file's units (issue 20: "at bushing.B3.k.z = 1.5e+06"): Table 5.4's 1500 N/mm
    assert "at bushing.B3.k.z = 1500 N/mm: " in res.statement


def test_lost_mode_is_a_failure_with_its_reason(rig):
    # measured: a knuckle twice as heavy mixes mode B with its neighbour (best MAC 0.603 < 0.7, at
    # 50.97 Hz). (With rigid pad locks B1 k.z at 0.3 x did; with the pad stick springs mode B keeps its
    # shape down to B1 k.z 0.2 x: MAC >= 0.7, 50.0 Hz.)
    with pytest.raises(EvaluationFailure, match=r"mode B .*below the threshold 0.7"):
        rig.evaluate({"body.knuckle.mass": 2.0 * rig.parameters.nominal()["body.knuckle.mass"]})


def test_cached_structure_gives_the_full_compile(rig):
    from model.rig.compile import compile_rig
    from model.rig.spec.params import with_values

    values = {"bushing.B3.k.z": 7e5, "bushing.B5.k.ry": 900.0, "contact_law.c_max": 5e4, "friction.mu_s": 0.4}
    fast = rig.compiled({**rig.parameters.nominal(), **values})
    full = compile_rig(with_values(rig.spec, values))
    for state in ("free", "stick", "slip"):
        for m in ("M", "C", "K"):
            a, b = getattr(getattr(fast, state), m), getattr(getattr(full, state), m)
            # the same operations in the same order: bitwise equal (the stick-slip simulation reacts
            # to 1e-15 changes, so "equal to round-off" would not be equal enough)
            assert np.array_equal(a, b)


def test_time_domain_features_from_the_simulation():
    import importlib.util

    model = build_model("rig", "thesis-calibrated", {"time_domain": True, "friction": "adams"})
    if importlib.util.find_spec("model.rig.sim.simulate") is None:
        with pytest.raises(EvaluationFailure, match="model.rig.sim.simulate.simulate_rig"):
            model.evaluate({})
        return
    f = model.evaluate({})
    # Table 6.2 bushings: the run stick-slips (the thesis's ADAMS model: 3.61 Hz, stick:slip ~9:1;
    # this model, measured: ~5.0 .. 5.4 Hz depending on round-off, stick:slip ~17:1)
    assert 1.0 < f["stick_slip_frequency"] < 20.0
    assert f["stick_fraction"] == pytest.approx(f["stick_slip_ratio"] / (1 + f["stick_slip_ratio"]), rel=1e-12)
    # the rod force rises to break-away near 2 mu_s N r_e / r_d (issue 3: about 1140 N) in every cycle
    assert 500.0 < f["peak_rod_force"] < 1500.0
    with pytest.raises(InputError, match="truncate_hz"):
        build_model("rig", "nominal", {"time_domain": True, "truncate_hz": "400 Hz"})


def test_bad_path_in_a_rig_study_exits_2_without_storage(tmp_path):
    (tmp_path / "targets.toml").write_text(_targets({"mode_a_frequency": 30.0}))
    (tmp_path / "study.toml").write_text(STUDY.replace('path = "bushing.B3.k.z"', 'path = "bushing.B3.k.zz"'))
    db = tmp_path / "db.sqlite"
    proc = subprocess.run(cli_command("study", "run", str(tmp_path / "study.toml"), "--storage", f"sqlite:///{db}"),
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "parameter 'bushing.B3.k.zz'" in lines[0] and "study.toml:13" in lines[0]
    assert "did you mean bushing.B3.k.z" in lines[0]
    assert not db.exists()


def test_shipped_rig_studies_load():
    for name in ("rig_4mms_8bar", "rig_thesis_adams", "rig_4mms_8bar_stickslip"):
        spec = read_study_file(Path(ROOT, "studies", f"{name}.toml"), storage="sqlite:///:memory:")
        assert spec.model_name == "rig"


def test_table_6_2_parameter_set_units(rig):
    from calib.study.compare import load_parameter_set

    label, values = load_parameter_set(Path(ROOT, "studies", "parameter_sets", "thesis_table_6_2.toml"), rig)
    assert label == "thesis_table_6_2" and len(values) == 5 * 2 * 6
    nominal = rig.parameters.nominal()   # Table 5.4 (N*mm/rad) from the rig file
    for b in ("B1", "B2", "B3", "B4", "B5"):
        for ax in ("rx", "ry", "rz"):
            # Table 6.2 in N*mm/deg is Table 5.4 in N*mm/rad: ratio 1 to Table 5.4's 4 printed digits
            assert values[f"bushing.{b}.k.{ax}"] / nominal[f"bushing.{b}.k.{ax}"] == pytest.approx(1.0, abs=1e-3)
    # translational: Table 6.2 B3 k.z 900 N/mm against Table 5.4's 1500 N/mm (the thesis's 0.6 x)
    assert values["bushing.B3.k.z"] == pytest.approx(9e5)
    assert values["bushing.B3.k.z"] / nominal["bushing.B3.k.z"] == pytest.approx(0.6)


def test_study_nominal_moves_the_tracked_reference():
    spec = read_study_file(Path(ROOT, "studies", "rig_thesis_adams.toml"), storage="sqlite:///:memory:")
    # the study starts from the rig file's estimates: mode B there is at 71.72 Hz (rig file comment,
    # "Before the fit (the estimates) ... with the pad stick springs A 42.91 Hz, B 71.72 Hz"), not the
    # anchored 48.86 Hz
    assert spec.problem.model.reference_frequencies_hz["A"] == pytest.approx(42.91, abs=0.01)
    assert spec.problem.model.reference_frequencies_hz["B"] == pytest.approx(71.72, abs=0.01)


def test_time_domain_friction_option_is_checked():
    from calib.models.rig import RigCalibrationModel
    from calib.models.rig_time import time_law
    from core.errors import InputError
    from model.friction import SwitchLaw

    with pytest.raises(InputError, match=r"model.options.friction.*must be one of \('adams', 'switch'\)"):
        RigCalibrationModel.from_parameter_set("thesis-calibrated", {"time_domain": True, "friction": "coulomb"})
    m = RigCalibrationModel.from_parameter_set("thesis-calibrated", {"time_domain": True, "friction": "switch"})
    assert m.friction == "switch"
    compiled = m.compiled({})
    law = time_law(compiled, "switch")
    # the rig file's mu_s / mu_d (sec. 5.2.3: 0.34 / 0.26) as Coulomb
    assert isinstance(law, SwitchLaw) and (law.mu_s, law.mu_k) == (0.34, 0.26)
    assert time_law(compiled, "adams") == compiled.friction_law
    with pytest.raises(InputError, match="time-domain friction"):
        time_law(compiled, "coulomb")


@pytest.mark.slow
def test_main_study_fits_stick_slip_with_the_modes(tmp_path):
    # the README's main study with all four targets (bench/bench_rig_study.py: 17 evaluations, ~15-30 s):
    # f_ss, mode B and mu_s met, mode A at the bushings' bound (+2.0 sigma; 26.08 Hz with every helping
    # bushing at its bound, the report's corner value)
    spec = read_study_file(Path(ROOT, "studies", "rig_4mms_8bar.toml"), storage=f"sqlite:///{tmp_path / 'db.sqlite'}")
    _, result = run_study(spec)
    r = dict(zip(spec.problem.targets.names, result.best_residuals))
    assert result.n_failed_total == 0
    assert abs(r["stick_slip_frequency"]) <= 1 and abs(r["ods_mode_b"]) <= 1 and abs(r["static_friction"]) <= 1
    assert 1.7 < r["ods_mode_a"] < 2.2
    assert result.jacobian["source"].startswith("model hook") and "ods_mode_a" in result.jacobian["exact_targets"]
