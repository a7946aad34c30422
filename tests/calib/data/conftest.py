"""Small datasets shared by the data tests (built in tmp dirs, never checked in)."""
from __future__ import annotations

import pytest

from calib.data.dataset import OperatingCondition, save_dataset
from calib.data.synthetic import generate_synthetic


@pytest.fixture(scope="session")
def synthetic_run():
    """6 s synthetic run with the two thesis-like modes (25 Hz translational, 41 Hz rotational)."""
    return generate_synthetic(seed=1, duration=6.0)


@pytest.fixture()
def small_dataset_dir(tmp_path):
    """A valid 0.2 s dataset on disk (2500 samples at 12.5 kHz)."""
    ds, _ = generate_synthetic(seed=2, duration=0.2, condition=OperatingCondition(8e5, 4e-3))
    save_dataset(ds, tmp_path / "ds")
    return tmp_path / "ds"
