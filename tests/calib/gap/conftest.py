"""Small simulated rig datasets for the diagnosis tests (3 s runs of the thesis rig, switch law)."""
from __future__ import annotations

import pytest


def simulated_dataset(directory, pressure, speed, *, bushings="thesis-calibrated", effects=(), duration=3.0,
                      preload_change=3e-4, seed=5):
    from calib.data.dataset import save_dataset
    from calib.data.rig_sim import operating_overrides, trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", bushings)
    ov = {**operating_overrides(spec, pressure, speed), "wire.preload": spec.wire.preload * (1 + preload_change)}
    m = compile_rig(spec, ov, effects=effects)
    traj = simulate_rig(m, duration, rig_friction_law(m.spec, "switch", m.effects))
    save_dataset(trajectory_dataset(traj, m.spec, seed=seed), directory)
    return str(directory)


@pytest.fixture(scope="session")
def rig_datasets(tmp_path_factory):
    """{name: dataset dir}: the baseline rig at 6 and 10 bar (4 mm/s), and 8 bar at 8 mm/s."""
    root = tmp_path_factory.mktemp("gap_data")
    return {"p6": simulated_dataset(root / "p6", 6e5, 4e-3), "p10": simulated_dataset(root / "p10", 10e5, 4e-3),
            "p8v8": simulated_dataset(root / "p8v8", 8e5, 8e-3, seed=6)}
