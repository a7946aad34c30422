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
