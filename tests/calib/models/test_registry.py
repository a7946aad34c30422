"""The service is model-agnostic: any object with the protocol, registered by name, runs a study."""
import json
import math

import pytest

from calib import models
from calib.problem.parameters import Parameter, ParameterSpace


class SpringMass:
    """f = sqrt(k/m)/2pi: the smallest model with a known answer."""

    name = "spring_mass"
    parameters = ParameterSpace((Parameter("k", "N/m", 1e4, 1e2, 1e6, "log"), Parameter("m", "kg", 1.0, 0.1, 10, "log")))
    features = {"frequency": "Hz"}

    def evaluate(self, values):
        v = {**self.parameters.nominal(), **values}
        return {"frequency": math.sqrt(v["k"] / v["m"]) / (2 * math.pi)}


def test_a_registered_model_runs_a_study_from_toml(tmp_path, cli, monkeypatch):
    monkeypatch.setitem(models.MODELS, "spring_mass", lambda parameter_set, options: SpringMass())
    assert isinstance(SpringMass(), models.CalibrationModel)
    (tmp_path / "t.toml").write_text('[[targets]]\nname = "f"\nfeature = "frequency"\nvalue = "25 Hz"\n'
                                     'uncertainty = "0.1 Hz"\n')
    (tmp_path / "s.toml").write_text('[study]\nname = "sm"\n[model]\nname = "spring_mass"\n[targets]\nfile = "t.toml"\n'
                                     '[[parameters]]\npath = "k"\nbounds = ["1 N/mm", "1000 N/mm"]\n'
                                     '[optimizer]\nmethod = "least_squares"\nn_trials = 50\n')
    code, out, err = cli("study", "run", str(tmp_path / "s.toml"), "--storage", f"sqlite:///{tmp_path / 'd.db'}",
                         "--no-progress", "--json")
    assert code == 0, err
    # closed form: k = m (2 pi f)^2 = 1 kg * (2 pi 25 Hz)^2 = 24674.0 N/m
    assert json.loads(out)["best_values_si"]["k"] == pytest.approx((2 * math.pi * 25) ** 2, rel=1e-8)
