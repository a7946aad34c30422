"""Studies that name effects and values (issue 17 item 2): ``[[effect]]`` tables and ``[model] values``
in a study file, the rig adapter built with them, and the stick-mode derivatives of dataset features."""
from __future__ import annotations

import math

import numpy as np
import pytest

from calib.models.rig_groups import ModalGroup
from core.errors import InputError

STUDY = """
[study]
name = "fx"
[model]
name = "rig"
options = {{ dataset_features = true, duration = "3 s" }}
{values}
{effects}
[targets]
file = "targets.toml"
use = {use}
[[parameters]]
path = "{free}"
bounds = {bounds}
[optimizer]
method = "least_squares"
n_trials = 3
"""
HUB = '[[effect]]\nkind = "added_mass"\nname = "hub"\nbody = "knuckle.hub"\nmass = "0.9 kg"\n'


@pytest.fixture(scope="module")
def feature_targets(tmp_path_factory):
    """A target file of every feature of one 3 s run of the nominal rig at 8 bar, 4 mm/s, and the
    names of its stick-mode frequency targets."""
    from calib.tasks.measured_targets import dataset_feature_targets
    from tests.calib.gap.conftest import simulated_dataset

    root = tmp_path_factory.mktemp("fx")
    d = simulated_dataset(root / "d", 8e5, 4e-3, bushings="nominal", duration=3.0, preload_change=0.0)
    t = dataset_feature_targets([d], root / "targets.toml", name="fx")
    return root, [r["name"] for r in t.targets if r["feature"] == "stick_mode_frequency"]


def _study(root, *, values="", effects=HUB, free="effect.hub.mass", bounds='["0.001 kg", "20 kg"]', use=None,
           targets=None):
    import json

    f = root / "study.toml"
    f.write_text(STUDY.format(values=values, effects=effects, free=free, bounds=bounds,
                              use=json.dumps(use or targets[:2])))
    return f


def test_a_study_names_effects_and_values(feature_targets):
    from calib.study.spec import read_study_file

    root, names = feature_targets
    f = _study(root, values='values = { "bushing.B4.k.y" = "900 N/mm", "friction.mu_s" = 0.33 }', targets=names)
    spec = read_study_file(f)
    m = spec.problem.model
    assert [e.name for e in m.effects] == ["hub"] and m.effects[0].mass == pytest.approx(0.9)
    from model.rig.spec.params import get_parameter

    assert get_parameter(m.spec, "bushing.B4.k.y")[0] == pytest.approx(9e5)
    assert get_parameter(m.spec, "friction.mu_s")[0] == pytest.approx(0.33)
    p = spec.problem.space["effect.hub.mass"]
    assert (p.lower, p.upper, p.nominal, p.scale) == (0.001, 20.0, 0.9, "log")   # the effect's physical bounds
    assert not m.group(ModalGroup).track     # dataset features alone: modes A/B are not tracked


@pytest.mark.parametrize("values, effects, rule", [
    ('values = { "bushing.B9.k.y" = "900 N/mm" }', HUB, "parameter paths"),
    ('values = { "bushing.B4.k.y" = "-9 N/mm" }', HUB, "physically possible"),
    ('values = { "bushing.B4.k.y" = "9 kg" }', HUB, "unit"),
    ("", HUB + HUB, "must be unique"),
    ("", '[[effect]]\nkind = "added_mass"\nname = "hub"\nbody = "knuckle.hub"\nmass = "30 kg"\n', "mass must be"),
    ("", '[[effect]]\nkind = "teleport"\nname = "x"\n', "kind must be one of"),
])
def test_bad_effects_and_values_name_the_element(feature_targets, values, effects, rule):
    from calib.study.spec import read_study_file

    root, names = feature_targets
    with pytest.raises(InputError, match=rule):
        read_study_file(_study(root, values=values, effects=effects, targets=names))


def test_the_three_dof_model_takes_no_effects():
    from calib.models import build_model

    with pytest.raises(InputError, match="takes no"):
        build_model("3dof", None, {}, effects=("x",))


def test_stick_mode_derivatives_match_differences_of_the_simulated_feature(feature_targets):
    """The hook's d f / d ln p (the stuck rig's eigenfrequency) against forward differences of the
    simulated dataset's ERA mode at a 1 % step. Measured (3 s runs, nominal rig, 8 bar): a bushing's
    within 0.6 %, the added mass's (a recompiled rig) within 6 % on the two modes the mass moves most;
    tolerances 3 % and 10 %: ERA repeats a mode to ~3e-5, which a 1 % step turns into ~0.5 % of these
    derivatives, and the differences' truncation is second order in the step."""
    from calib.problem.objective import evaluate_point, residual_jacobian
    from calib.study.spec import read_study_file

    root, names = feature_targets
    lowest = sorted(names, key=lambda n: float(n.split("_ERA_")[1].split("hz")[0].replace("p", ".")))[:2]
    f = _study(root, effects=HUB, free="effect.hub.mass", use=lowest, targets=names)
    text = f.read_text() + '\n[[parameters]]\npath = "bushing.B4.k.y"\nbounds = ["324 N/mm", "3240 N/mm"]\n'
    f.write_text(text)
    problem = read_study_file(f).problem
    x0 = problem.space.as_vector(problem.space.nominal())
    jac = residual_jacobian(problem, x0)
    assert all(m.startswith("exact: eigenvalue of the stuck rig") for m in jac.methods.values()), jac.methods
    ev0 = evaluate_point(problem, x0)
    for j, tol in ((0, 0.10), (1, 0.03)):
        e = np.zeros(len(x0))
        e[j] = 1e-2
        fd = (np.array(evaluate_point(problem, x0 + e).residuals) - np.array(ev0.residuals)) / 1e-2
        hook = jac.matrix[:len(fd), j]
        assert np.allclose(hook, fd, rtol=tol, atol=0.02 * np.max(np.abs(fd))), (problem.space.paths[j], hook, fd)
    assert math.isfinite(float(ev0.cost))


# ----------------------------------------------------------------------------- a measured mode the model lacks
UPRIGHT = (("hub", "s_top"), ("s_top", "top"), ("hub", "s_bot"))


@pytest.fixture(scope="module")
def softer_knuckle(tmp_path_factory):
    """Targets of one 3 s run at 8 bar, 4 mm/s of the nominal rig whose knuckle upright has 0.75 of its
    section (a twin, bench/bias_suite.py's upright_strong), and the names of the two stick modes the
    nominal model has no simulated mode for. Measured: ERA finds 19.86 Hz and 103.98 Hz in that run;
    the nominal model's own runs (4 s, 6-10 bar) have ERA modes at 33.7, 52.6, 54.1, 66.3, 72.4, 140.2,
    153.5, 181.4 Hz, none within the evaluation's factor 1.3 of those two (19.86 * 1.3 = 25.8 Hz;
    103.98 / 1.3 = 80 Hz, 103.98 * 1.3 = 135 Hz), and one within it of every other mode of the run."""
    from calib.tasks.measured_targets import dataset_feature_targets
    from model.rig.effects.twins import SectionScale
    from tests.calib.gap.conftest import simulated_dataset

    root = tmp_path_factory.mktemp("soft")
    d = simulated_dataset(root / "d", 8e5, 4e-3, bushings="nominal", duration=3.0, preload_change=0.0,
                          effects=(SectionScale("upright", "knuckle", UPRIGHT, 0.75),))
    t = dataset_feature_targets([d], root / "targets.toml", name="soft")
    modes = {r["name"]: float(r["near"].split()[0]) for r in t.targets if r["feature"] == "stick_mode_frequency"}
    lacking = sorted(n for n, f in modes.items() if f < 24.0 or 80.0 < f < 135.0)
    assert len(lacking) == 2, modes    # the premise: the two modes the softer rig's run shows, measured above
    return root, d, sorted(modes), lacking


def test_a_measured_mode_the_model_has_no_simulated_mode_for_is_refused_when_the_study_starts(softer_knuckle, cli):
    """``calib study run``: exit 2, one message naming the targets, the rule, the value and the fix,
    before any storage exists; every other mode target of the run matches (the check names only those)."""
    from calib.problem.preflight import unmatched_targets
    from calib.study.spec import read_study_file

    root, _, names, lacking = softer_knuckle
    f = _study(root, effects="", free="bushing.B4.k.y", bounds='["324 N/mm", "3240 N/mm"]', use=names)
    assert sorted(unmatched_targets(read_study_file(f).problem)) == lacking
    db = root / "refused.db"
    code, out, err = cli("study", "run", str(f), "--storage", f"sqlite:///{db}")
    assert code == 2 and "Traceback" not in err, err
    first = err.split("target '")[1].split("'")[0]
    second, = set(lacking) - {first}
    assert first in lacking and f"target '{first}' (and 1 more: ['{second}'])" in err, err
    assert "must have a model mode to compare with at the study's start" in err
    near = float(first.split("_ERA_")[1].split("hz")[0].replace("p", "."))
    assert f"within a factor 1.3 of {near:.4g} Hz" in err and "at 8 bar, 4 mm/s (the model's: " in err
    assert "remove them from [targets] use" in err and not db.exists()


def test_the_recalibration_study_leaves_out_a_mode_the_model_lacks_and_says_so(softer_knuckle, tmp_path):
    """``emit_study`` (no effect found): the low mode is not among the fitted targets, the file and
    the record name it with the reason, and what was written is a study ``calib study run`` accepts."""
    from calib.common.baseline import BASELINE
    from calib.problem.preflight import check_targets
    from calib.study.spec import read_study_file

    root, d, names, lacking = softer_knuckle
    doc = {"verdict": "no_significant_gap", "winner": None, "ranking": [],
           "baseline": {"rig": BASELINE.rig, "bushings": "nominal", "friction": BASELINE.friction, "overrides": {},
                        "parameters": None},
           "conditions": [{"dataset": d, "holdout": False}]}
    made = E_emit(doc, tmp_path / "re.toml")
    assert sorted(made.left_out) == lacking
    assert all("no simulated stick mode (ERA) within a factor 1.3" in why for why in made.left_out.values())
    assert set(made.use) == set(names) - set(lacking)
    text = (tmp_path / "re.toml").read_text()
    assert "Left out (a measured mode the model at the start has no simulated mode for): " in text
    assert all(n in text.split("Left out")[1].split("\n")[0] for n in lacking)
    assert made.to_dict()["left_out_targets"] == made.left_out
    check_targets(read_study_file(made.path).problem)     # nothing left that would be refused


def E_emit(doc, out):
    from calib.tasks.emit_study import emit_study

    return emit_study(doc, out)


def test_a_stick_mode_derivative_at_a_physical_bound_is_one_sided(feature_targets):
    """An effect parameter at its lower physical bound (a structural scale at 0.1, where the bias suite's
    upright_strong diagnosis left stiffness@lca): the central step would leave the physical range (the
    identifiability of the emitted study raised InputError); the hook differences on the side that
    exists, and that agrees with the central derivative just inside the bound (scale 0.1 vs 0.1005, a
    one-sided difference's error is first order in the step, 1e-4 relative: tolerance 2 %)."""
    from calib.models.rig_dataset import stick_mode_derivatives
    from calib.models.rig_jacobian import step_along
    from calib.study.spec import read_study_file

    root, names = feature_targets
    lca = '[[effect]]\nkind = "structural_stiffness"\nname = "lca"\nbody = "lca"\nscale = 0.1\n'
    problem = read_study_file(_study(root, effects=lca, free="effect.lca.scale", bounds="[0.1, 10]",
                                     use=names, targets=names)).problem
    model = problem.model
    d = {"s": {"effect.lca.scale": 1.0}}
    at = stick_mode_derivatives(model, {"effect.lca.scale": 0.1}, d, model.requests, step_along)
    inside = stick_mode_derivatives(model, {"effect.lca.scale": 0.1005}, d, model.requests, step_along)
    assert at and set(at) == set(inside)
    for k in at:
        assert at[k]["s"] == pytest.approx(inside[k]["s"], rel=0.02, abs=1e-3 * max(abs(v["s"]) for v in inside.values()))
