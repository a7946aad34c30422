"""Dataset features of the rig model: the model evaluated like a measurement, per operating condition.

With ``options = { dataset_features = true }`` the rig model computes the features of
:mod:`calib.data.features` for targets measured on rig datasets (``calib data targets``): for each
operating condition a target names, the compiled rig at that condition
(:func:`calib.data.rig_sim.operating_overrides`) is simulated for ``duration`` s with the chosen
friction law, passed through the virtual sensor chain and the same extraction as the measurement.
Scalar features are read by their ``feature@sensor`` key; a mode (``stick_mode_*``, ``resonance_*``)
is the simulated one nearest in frequency to the target's ``near`` (within a factor 1.3). A feature
the run does not show is an :class:`~core.errors.EvaluationFailure` with the reason.

A measured mode the model has no simulated mode for (e.g. a low, heavily damped mode ERA picks out
of a softer truth but not out of the model's own run) would fail every evaluation of a study;
:func:`unmatched_mode_requests` finds such targets once, at the study's start
(:func:`calib.problem.preflight.check_targets`), so the study is refused with their names instead.
"""
from __future__ import annotations

import numpy as np

from calib.common.baseline import BASELINE
from calib.data.features import (CYCLE_FEATURES, RESONANCE_FEATURES, STICK_MODE_FEATURES, FeatureSettings,
                                 extract_features)
from core.errors import EvaluationFailure, InputError

MATCH_RATIO = 1.3


def dataset_feature_units(settings: FeatureSettings = FeatureSettings()) -> dict:
    """{feature name: SI unit} of every dataset feature (band levels of the settings' bands, in dB re
    1 m/s^2: a bare number to the units library)."""
    levels = {f"band_level_{lo:g}_{hi:g}hz": "dimensionless" for lo, hi in settings.bands}
    return {**CYCLE_FEATURES, **STICK_MODE_FEATURES, **RESONANCE_FEATURES, **levels}


def _modes(fe, feature: str) -> list:
    """[(frequency Hz, damping ratio)] of the extracted features ``fe``'s stick modes (ERA) or resonances (FRF)."""
    if feature.startswith("stick_mode"):
        return [(m.frequency_hz, m.damping_ratio) for m in fe.stick_modes]
    return [(r.frequency_hz, r.damping_ratio) for r in fe.resonances]


def _nearest_mode(fe, feature: str, near: float):
    """The (frequency Hz, damping ratio) of ``fe``'s mode nearest to ``near`` within the factor
    :data:`MATCH_RATIO`, or None."""
    modes = [m for m in _modes(fe, feature) if near / MATCH_RATIO <= m[0] <= near * MATCH_RATIO]
    return min(modes, key=lambda m: abs(m[0] - near)) if modes else None


def _mode_value(fe, feature: str, near: float, key: str) -> float:
    m = _nearest_mode(fe, feature, near)
    if m is None:
        raise EvaluationFailure(f"{key}: no simulated mode within a factor {MATCH_RATIO:g} of {near:.4g} Hz")
    return m[0] if feature.endswith("frequency") else m[1]


def _by_condition(requests) -> dict:
    """{(pressure Pa, speed m/s): [(key, feature, sensor, near Hz or None)]} of the ``requests``
    (:class:`calib.problem.targets.FeatureRequest`)."""
    by_condition = {}
    for r in requests:
        key, feature, sensor, condition, near = r.key, r.feature, r.sensor, r.condition, r.near
        if condition is None:
            raise EvaluationFailure(f"{key}: a dataset feature needs the condition it was measured at")
        by_condition.setdefault(condition, []).append((key, feature, sensor, near))
    return by_condition


def _simulated_features(spec, effects, p: float, v: float, friction: str, duration: float, settings: FeatureSettings):
    """The features of the rig ``spec`` with ``effects`` simulated at ``p`` Pa, ``v`` m/s, as measured."""
    from calib.data.rig_sim import operating_overrides, trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig

    model = compile_rig(spec, operating_overrides(spec, p, v), effects=effects)
    traj = simulate_rig(model, duration, rig_friction_law(model.spec, friction, model.effects),
                        sample_rate=BASELINE.sample_rate_hz, cutoff_hz=BASELINE.cutoff_hz)
    return extract_features(trajectory_dataset(traj, model.spec), settings)


def dataset_feature_values(spec, effects, requests, friction: str, duration: float,
                           settings: FeatureSettings = FeatureSettings()) -> dict:
    """{request key: value} of the rig ``spec`` (parameter values applied) with ``effects`` for the
    ``requests`` (:class:`calib.problem.targets.FeatureRequest`), one simulation per condition."""
    out = {}
    for (p, v), items in _by_condition(requests).items():
        fe = _simulated_features(spec, effects, p, v, friction, duration, settings)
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


def unmatched_mode_requests(spec, effects, requests, friction: str, duration: float,
                            settings: FeatureSettings = FeatureSettings()) -> dict:
    """{request key: reason} of the mode requests (keys with a ``near``) among ``requests`` that the rig
    ``spec`` with ``effects`` cannot be compared with: its simulated run at the request's condition,
    extracted as the measurement was, has no mode of that kind within the factor :data:`MATCH_RATIO`
    of ``near`` (the rule :func:`dataset_feature_values` evaluates by). The reason names the condition
    and the modes the run has. One simulation per condition that has a mode request; {} when all match."""
    out = {}
    for (p, v), items in _by_condition(requests).items():
        modal = [(key, feature, near) for key, feature, _sensor, near in items if near is not None]
        if not modal:
            continue
        fe = _simulated_features(spec, effects, p, v, friction, duration, settings)
        for key, feature, near in modal:
            if _nearest_mode(fe, feature, near) is None:
                kind = "stick mode (ERA)" if feature.startswith("stick_mode") else "resonance (FRF)"
                have = ", ".join(f"{f:.4g}" for f, _ in sorted(_modes(fe, feature))) or "none"
                out[key] = (f"no simulated {kind} within a factor {MATCH_RATIO:g} of {near:.4g} Hz at "
                            f"{p / 1e5:g} bar, {v * 1e3:g} mm/s (the model's: {have} Hz)")
    return out


# the dataset features the rig adapter differentiates itself (feature_jacobian): a stick mode's frequency
DIFFERENTIATED = ("stick_mode_frequency",)


def stick_mode_derivatives(model, values: dict, directions: dict, requests, step_along) -> dict:
    """{request key: {direction: d f / d t}} of the ``stick_mode_frequency`` ``requests``
    (:class:`calib.problem.targets.FeatureRequest`) of the rig adapter
    ``model`` at ``values`` ({path: SI}) along ``directions`` ({name: {path: d value / d t}});
    ``step_along(values, direction) -> h`` the step (the caller's,
    :func:`calib.models.rig_jacobian.step_along`: this module is below it, no import cycle).

    ERA on the simulated stick phases measures the stuck rig's modes (31.47 / 48.83 Hz where the
    compiled stick state has 31.50 / 48.86 Hz, docs/gap_diagnosis.md), so a stick mode's derivative is
    the stick-state eigenfrequency's: at each condition the mode nearest to the target's ``near``
    (within the evaluation's factor :data:`MATCH_RATIO`, as :func:`dataset_feature_values` picks the
    simulated one), its undamped frequency differenced at +-h (``h`` moves the paths by
    :data:`calib.models.rig_jacobian.JACOBIAN_STEP` relative), the mode followed to the one nearest in
    frequency. The compiled structure of a condition is reused for bushing, contact-law and friction
    directions; any other path (an effect's, a mass) recompiles. A value at its physical bound (an
    effect's scale at 0.1, where a diagnosis may leave it) is differenced one-sided, on the side that
    exists. A request whose mode the stick state does not have is left out (the caller differences it)."""
    from calib.data.rig_sim import operating_overrides
    from model.rig import effects as E
    from model.rig.compile import compile_rig, compile_structure, finish, structure_paths
    from model.rig.modes import modes
    from model.rig.spec.params import with_values

    by_condition = {}
    for r in requests:
        key, feature, condition, near = r.key, r.feature, r.condition, r.near
        if feature in DIFFERENTIATED and condition is not None and near is not None:
            by_condition.setdefault(condition, []).append((key, near))
    out = {}

    def freqs(vals, p, v, structure=None):
        rig_values, effect_values = E.split_values({k: float(x) for k, x in vals.items()})
        spec = with_values(model.spec, rig_values)
        spec = with_values(spec, operating_overrides(spec, p, v))
        if structure is not None:
            compiled = finish(structure, spec)
        else:
            compiled = compile_rig(spec, effects=E.with_effect_values(model.effects, effect_values))
        return np.array([m.frequency_hz for m in modes(compiled, "stick").modes]), compiled

    for (p, v), items in by_condition.items():
        f0, c0 = freqs(values, p, v)
        rig_values, effect_values = E.split_values({k: float(x) for k, x in values.items()})
        spec0 = with_values(model.spec, rig_values)
        structure = compile_structure(with_values(spec0, operating_overrides(spec0, p, v)),
                                      E.with_effect_values(model.effects, effect_values))
        picked = {}
        for key, near in items:
            inside = np.flatnonzero((f0 >= near / MATCH_RATIO) & (f0 <= near * MATCH_RATIO))
            if inside.size:
                picked[key] = float(f0[inside[np.argmin(np.abs(f0[inside] - near))]])
        for name, direction in directions.items():
            h = step_along(values, direction)
            reuse = all(path.startswith(structure_paths()) for path in direction)
            sides = []
            for sign in (1.0, -1.0):
                moved = {**values, **{path: values[path] + sign * h * d for path, d in direction.items()}}
                try:
                    sides.append(freqs(moved, p, v, structure if reuse else None)[0])
                except InputError:     # a side beyond a physical bound (a value at its bound): one-sided
                    sides.append(None)
            plus, minus = sides
            if plus is None and minus is None:
                continue               # the caller differences what is left out
            for key, f in picked.items():
                fp = f if plus is None else plus[np.argmin(np.abs(plus - f))]
                fm = f if minus is None else minus[np.argmin(np.abs(minus - f))]
                out.setdefault(key, {})[name] = float(fp - fm) / ((1 if plus is None or minus is None else 2) * h)
    return out
