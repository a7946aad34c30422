"""Shared, module-scoped compiled models (compiling takes ~0.5 s)."""
import pytest

from model.rig.compile import compile_rig
from model.rig.spec.load import load_rig


@pytest.fixture(scope="session")
def spec_nominal():
    return load_rig("thesis", "nominal")


@pytest.fixture(scope="session")
def spec_calibrated():
    return load_rig("thesis", "thesis-calibrated")


@pytest.fixture(scope="session")
def model_calibrated(spec_calibrated):
    return compile_rig(spec_calibrated)


@pytest.fixture(scope="session")
def model_nominal(spec_nominal):
    return compile_rig(spec_nominal)
