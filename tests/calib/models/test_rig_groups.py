"""The rig adapter's features come from feature groups composed by the study options (calib.models.rig_groups)."""
from __future__ import annotations

import dataclasses

import pytest

from calib.models.rig import RigCalibrationModel, feature_groups
from calib.models.rig_groups import (MODAL_FEATURES, ORBIT_FEATURES, TIME_DOMAIN_FEATURES, DatasetGroup, FeatureGroup,
                                     LimitCycleGroup, ModalGroup, TimeDomainGroup)
from calib.models.rig_orbit import OrbitSearch
from model.rig.spec.load import load_rig


@pytest.fixture(scope="module")
def rig():
    return RigCalibrationModel.from_spec(load_rig("thesis", "thesis-calibrated"))


def test_the_options_name_the_groups_in_evaluation_order():
    assert feature_groups() == (ModalGroup(),)
    assert feature_groups(time_domain=True) == (ModalGroup(), TimeDomainGroup())
    search = OrbitSearch(max_period=2)
    assert feature_groups(True, "limit_cycle", True, search) == (ModalGroup(), DatasetGroup(), LimitCycleGroup(search))
    assert feature_groups(dataset_features=True) == (ModalGroup(), DatasetGroup())


def test_features_and_uncertainties_are_the_union_of_the_groups(rig):
    assert rig.features == MODAL_FEATURES and rig.feature_uncertainties == {} and rig.requests == ()
    cycle = dataclasses.replace(rig, groups=feature_groups(True, "limit_cycle"))
    assert cycle.features == {**MODAL_FEATURES, **TIME_DOMAIN_FEATURES, **ORBIT_FEATURES}
    assert cycle.feature_uncertainties == {"stick_slip_frequency": "stick_slip_frequency_uncertainty"}
    assert cycle.orbit_search == OrbitSearch() and cycle.group(TimeDomainGroup) is None


def test_a_group_composes_through_the_hooks_alone(rig):
    """A group the adapter does not know: its feature, its value at every evaluation, its derivative
    in the Jacobian, beside the modal group's (which stays as it was)."""

    @dataclasses.dataclass(frozen=True)
    class Coordinates(FeatureGroup):
        name = "coordinates"

        def features(self):
            return {"stick_coordinates": "dimensionless"}

        def evaluate(self, model, values, compiled):
            return {"stick_coordinates": float(compiled.stick.n)}

        def jacobian(self, model, values, directions, wanted):
            return {"stick_coordinates": {d: 0.0 for d in directions}}, {"stick_coordinates": "constant"}

    both = dataclasses.replace(rig, groups=rig.groups + (Coordinates(),))
    x = rig.parameters.nominal()
    assert set(both.features) == set(MODAL_FEATURES) | {"stick_coordinates"}
    got, alone = both.evaluate(x), rig.evaluate(x)
    assert got["stick_coordinates"] == rig.compiled(x).stick.n > 0
    assert {k: v for k, v in got.items() if k != "stick_coordinates"} == alone
    direction = {"k": {"bushing.B3.k.z": x["bushing.B3.k.z"]}}
    jac = both.feature_jacobian(x, direction, ["mode_b_frequency", "stick_coordinates"])
    assert jac.derivatives["stick_coordinates"] == {"k": 0.0} and jac.methods["stick_coordinates"] == "constant"
    assert jac.derivatives["mode_b_frequency"]["k"] == rig.feature_jacobian(x, direction, ["mode_b_frequency"]).derivatives[
        "mode_b_frequency"]["k"] != 0.0
