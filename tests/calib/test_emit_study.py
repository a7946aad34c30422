"""From a diagnosis record to a recalibration study (calib.tasks.emit_study, issue 17 item 2): which effect is
added, its table in the study, the identifiability that chooses the bushings."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from calib.tasks import emit_study as E


def _entry(name, evidence, shrink, stage="confirmed", **params):
    return {"effect": name, "category": "added_mass", "evidence": evidence, "shrink_train": shrink, "stage": stage,
            "parameters": {f"effect.{name}.{k}": v for k, v in params.items()},
            "intervals_95": {f"effect.{name}.{k}": [0.9 * v, 1.1 * v] for k, v in params.items()}}


def test_the_winner_is_added():
    w = _entry("mass@knuckle.hub", 40.0, 0.9, mass=0.9)
    entry, why = E.chosen_entry({"verdict": "effect", "winner": w, "ranking": [w]})
    assert entry is w and why.startswith("the diagnosis' winner (mass@knuckle.hub, 2 ln B = 40.0)")


def test_an_ambiguous_winner_is_added_alone_and_the_others_named():
    w = _entry("mass@knuckle.hub", 40.0, 0.9, mass=0.9)
    other = _entry("stiffness@knuckle", 38.0, 0.8, scale=0.9)
    doc = {"verdict": "effect", "winner": w, "ranking": [w, other], "ambiguous_with": [w["effect"], other["effect"]],
           "category_posterior": {"added_mass": 0.55, "structural_stiffness": 0.41, "catch_all": 0.04}}
    entry, why = E.chosen_entry(doc)
    assert entry is w and "cannot separate it from stiffness@knuckle" in why and "added_mass 0.55" in why


@pytest.mark.parametrize("evidence, shrink, stage, taken", [(12.0, 0.2, "confirmed", True), (-50.0, 0.6, "confirmed", True),
                                                            (2.0, 0.3, "confirmed", False), (12.0, None, "modal", True),
                                                            (2.0, 0.6, "modal", False)])
def test_an_unexplained_verdict_takes_its_best_fit_only_if_it_explains_much(evidence, shrink, stage, taken):
    """Strong evidence (2 ln B >= 6) at any stage, or half the gap closed by a run at the optimum."""
    best = _entry("mass@knuckle.hub", evidence, shrink, stage=stage, mass=2.0)
    unreached = _entry("mass@caliper", -60.0, None, stage="not_reached", mass=0.3)
    doc = {"verdict": "unexplained", "winner": None, "ranking": [best, unreached], "log_evidence": {"catch_all": 0.0}}
    entry, why = E.chosen_entry(doc)
    assert (entry is best) == taken
    assert ("NOT accepted" in why) == taken


def test_an_unexplained_candidate_that_worsens_the_held_out_conditions_is_not_taken():
    worse = {**_entry("mass@knuckle.hub", 30.0, 0.8, mass=2.0), "holdout_worse": True}
    fine = _entry("stiffness@knuckle", 8.0, 0.3, scale=0.9)
    entry, _ = E.chosen_entry({"verdict": "unexplained", "winner": None, "ranking": [worse, fine]})
    assert entry is fine


def test_the_calibrated_values_are_where_the_diagnosis_fitted_them_with_the_candidate():
    """The diagnosis fits the calibrated parameters' shifts jointly with each candidate
    (Ranked.calibrated_shifts): the emitted study starts from those, not from the calibration's own."""
    w = {**_entry("mass@knuckle.hub", 40.0, 0.9, mass=0.9), "calibrated_shifts": {"bushing.B1.k.y": 5.0e6}}
    doc = {"baseline": {"overrides": {"bushing.B1.k.y": 4.0e6, "friction.mu_s": 0.3}}}
    assert E.calibrated_values(doc, w) == {"bushing.B1.k.y": 5.0e6, "friction.mu_s": 0.3}
    assert E.calibrated_values(doc, None) == {"bushing.B1.k.y": 4.0e6, "friction.mu_s": 0.3}


def test_no_gap_adds_nothing():
    entry, why = E.chosen_entry({"verdict": "no_significant_gap", "winner": None, "ranking": []})
    assert entry is None and "no effect to add" in why


def test_a_pair_adds_its_members():
    a, b = _entry("mass@knuckle.hub", 1, 1, mass=1.0), _entry("stiffness@knuckle", 1, 1, scale=0.9)
    assert E.members({"effect": "mass@knuckle.hub+stiffness@knuckle", "members": [a, b]}) == [a, b]
    assert E.members(a) == [a]


def test_the_effect_is_rebuilt_at_its_fitted_values_and_written_with_units():
    """The [[effect]] table reads back (calib.common.effect_specs) to the same effect; only the fitted
    parameters (an interval of some width) are freed."""
    from calib.present.display import display_units
    from calib.common.effect_specs import build_effect
    from core.tomlsource import read_toml
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", "nominal")
    entry = {"effect": "mount@JOINT_13", "parameters": {"effect.mount@JOINT_13.stiffness": 2.5e6,
                                                        "effect.mount@JOINT_13.rotational_stiffness": 3e4,
                                                        "effect.mount@JOINT_13.damping": 0.0},
             "intervals_95": {"effect.mount@JOINT_13.stiffness": [2e6, 3e6],
                              "effect.mount@JOINT_13.rotational_stiffness": [2e4, 4e4],
                              "effect.mount@JOINT_13.damping": [0.0, 0.0]}}
    e, fitted = E.effect_of(entry, spec)
    assert (e.stiffness, e.rotational_stiffness, e.damping) == (2.5e6, 3e4, 0.0)
    assert fitted == ("effect.mount@JOINT_13.stiffness", "effect.mount@JOINT_13.rotational_stiffness")
    text = "\n".join(E.effect_table(e, display_units()))
    assert 'stiffness = "2500 N/mm"' in text      # the engineer's units, beside the number
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "e.toml"
        f.write_text(text + "\n")
        data, _ = read_toml(f)
    back = build_effect(data["effect"][0], "effect #1")
    # 10 significant digits in the display unit (N*mm/deg for the rotational stiffness): read back to 1e-9
    assert (back.kind, back.name, back.joint) == (e.kind, e.name, e.joint)
    for f in e.parameter_fields:
        assert getattr(back, f) == pytest.approx(getattr(e, f), rel=1e-9, abs=1e-12)


def test_an_effect_the_library_does_not_have_is_refused():
    from core.errors import InputError
    from model.rig.spec.load import load_rig

    with pytest.raises(InputError, match="must be a candidate of the rig"):
        E.effect_of({"effect": "teleporter", "parameters": {}}, load_rig("thesis", "nominal"))


# ----------------------------------------------------------------------------- identifiability
@dataclass(frozen=True)
class _Linear:
    """f = A ln p (log parameters): a calibration model whose Jacobian is A exactly."""
    A: np.ndarray
    space: object
    name: str = "linear"

    @property
    def parameters(self):
        return self.space

    @property
    def features(self):
        return {f"f{i}": "dimensionless" for i in range(self.A.shape[0])}

    def evaluate(self, values):
        x = np.log([values[p] for p in self.space.paths])
        return {f"f{i}": float(v) for i, v in enumerate(self.A @ x)}


def test_identifiability_is_the_posterior_over_prior_sd_of_the_linear_gaussian_model():
    """Closed form: posterior covariance (J'J + P^-2)^-1 for whitened J and prior sd P; the ratio is
    sqrt(diag) / P (the SVD route must give it to round-off)."""
    from calib.problem.objective import Problem
    from calib.problem.parameters import Parameter, ParameterSpace
    from calib.problem.targets import BoundTargets

    rng = np.random.default_rng(3)
    paths = ("a", "b", "c")
    space = ParameterSpace(tuple(Parameter(p, "", 1.0, 0.1, 10.0, "log") for p in paths))
    A = rng.normal(size=(4, 3))
    A[:, 2] = 1e-3 * A[:, 0]           # c barely seen by the targets
    sigma = np.array([0.5, 1.0, 2.0, 1.0])
    targets = BoundTargets(tuple(f"t{i}" for i in range(4)), tuple(f"f{i}" for i in range(4)), ("",) * 4,
                           (0.0,) * 4, tuple(sigma), (1.0,) * 4, ("g",) * 4)
    prior = {"a": 0.3, "b": 2.0, "c": 0.2}
    got = E.identifiability(Problem(_Linear(A, space), space, targets), prior)
    J = A / sigma[:, None]
    P = np.diag([prior[p] for p in paths])
    cov = np.linalg.inv(J.T @ J + np.linalg.inv(P @ P))
    assert np.allclose(got.ratio, np.sqrt(np.diag(cov)) / np.diag(P), rtol=1e-6)
    assert got.ratio[2] > 0.99 and "c" not in got.identified()
    assert math.isclose(got.prior_sd[1], 2.0)
