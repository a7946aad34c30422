"""Names of the thesis's reference models, their friction choices and parameter units: importable
without the models (the command line registers its options from these, :mod:`calib.tasks.reference_run`
runs them)."""
from __future__ import annotations

MODEL_NAMES = ("sdof", "3dof")
LAWS = ("regularized", "switch", "stribeck", "adams")
# SI unit of each reference-model parameter
UNITS = {"v": "m/s", "m": "kg", "m1": "kg", "m2": "kg", "m3": "kg", "k": "N/m", "k1": "N/m", "k3": "N/m",
         "c1": "N*s/m", "c3": "N*s/m", "N": "N", "F_e": "N", "ramp_time": "s", "ramp_period": "s"}
