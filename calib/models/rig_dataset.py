"""Dataset features of the rig model: the model evaluated like a measurement, per operating condition.

With ``options = { dataset_features = true }`` the rig model computes the features of
:mod:`calib.data.features` for targets measured on rig datasets (``calib data targets``): for each
operating condition a target names, the compiled rig at that condition
(:func:`calib.data.rig_sim.operating_overrides`) is simulated for ``duration`` s with the chosen
friction law, passed through the virtual sensor chain and the same extraction as the measurement.
Scalar features are read by their ``feature@sensor`` key; a mode (``stick_mode_*``, ``resonance_*``)
is the simulated one nearest in frequency to the target's ``near`` (within a factor 1.3). A feature
the run does not show is an :class:`~core.errors.EvaluationFailure` with the reason.
"""
from __future__ import annotations

from calib.data.features import (CYCLE_FEATURES, RESONANCE_FEATURES, STICK_MODE_FEATURES, FeatureSettings,
                                 extract_features)
from calib.targets import parse_target_key
from core.errors import EvaluationFailure

MATCH_RATIO = 1.3


def dataset_feature_units(settings: FeatureSettings = FeatureSettings()) -> dict:
    """{feature name: SI unit} of every dataset feature (band levels of the settings' bands, in dB re
    1 m/s^2: a bare number to the units library)."""
    levels = {f"band_level_{lo:g}_{hi:g}hz": "dimensionless" for lo, hi in settings.bands}
    return {**CYCLE_FEATURES, **STICK_MODE_FEATURES, **RESONANCE_FEATURES, **levels}


def _mode_value(fe, feature: str, near: float, key: str) -> float:
    if feature.startswith("stick_mode"):
        modes = [(m.frequency_hz, m.damping_ratio) for m in fe.stick_modes]
    else:
        modes = [(r.frequency_hz, r.damping_ratio) for r in fe.resonances]
    modes = [m for m in modes if near / MATCH_RATIO <= m[0] <= near * MATCH_RATIO]
    if not modes:
        raise EvaluationFailure(f"{key}: no simulated mode within a factor {MATCH_RATIO:g} of {near:.4g} Hz")
    f, z = min(modes, key=lambda m: abs(m[0] - near))
    return f if feature.endswith("frequency") else z


def dataset_feature_values(spec, effects, requests, friction: str, duration: float,
                           settings: FeatureSettings = FeatureSettings()) -> dict:
    """{request key: value} of the rig ``spec`` (parameter values applied) with ``effects`` for the
    target keys ``requests`` (:func:`calib.targets.target_key`), one simulation per condition."""
    from calib.data.rig_sim import operating_overrides, trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig

    by_condition = {}
    for key in requests:
        feature, sensor, condition, near = parse_target_key(key)
        if condition is None:
            raise EvaluationFailure(f"{key}: a dataset feature needs the condition it was measured at")
        by_condition.setdefault(condition, []).append((key, feature, sensor, near))
    out = {}
    for (p, v), items in by_condition.items():
        model = compile_rig(spec, operating_overrides(spec, p, v), effects=effects)
        traj = simulate_rig(model, duration, rig_friction_law(model.spec, friction, model.effects))
        fe = extract_features(trajectory_dataset(traj, model.spec), settings)
        have = fe.by_key()
        for key, feature, sensor, near in items:
            if near is not None:
                out[key] = _mode_value(fe, feature, near, key)
            elif f"{feature}@{sensor}" in have:
                out[key] = have[f"{feature}@{sensor}"].value
            else:
                reason = "; ".join(fe.notes) or "not extracted"
                raise EvaluationFailure(f"{key}: the simulated run at {p / 1e5:g} bar, {v * 1e3:g} mm/s has no "
                                        f"{feature} at {sensor}: {reason}")
    return out
