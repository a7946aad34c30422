"""Feature groups of the rig adapter: each a set of features with its evaluation (and, where it stands
alone, its derivatives), composed in the adapter instead of mode flags.

The adapter (:class:`calib.models.rig.RigCalibrationModel`) asks each group, in order, through the
same hooks -- never by its type, as :func:`model.rig.compile.compile_rig` asks its effects:

- :meth:`FeatureGroup.features` ``() -> {feature: SI unit}``: what the group computes;
- :meth:`FeatureGroup.uncertainties` ``() -> {feature: the feature holding its own uncertainty}``;
- :meth:`FeatureGroup.evaluate` ``(model, values, compiled) -> {feature: value}`` at ``values``
  ({path: SI}), ``compiled`` the rig compiled there (an :class:`~core.errors.EvaluationFailure`
  says why a feature does not exist there);
- :meth:`FeatureGroup.jacobian` ``(model, values, directions, wanted) -> (derivs, methods)``: the
  derivatives it obtains on its own ({} leaves them to the caller's differences).

The groups (study options, :mod:`calib.models.rig`):

- :class:`ModalGroup` (always): modes A/B of the stick state and the friction law's peak;
- :class:`DatasetGroup` (``dataset_features = true``): dataset features per operating condition
  (:mod:`calib.models.rig_dataset`), for the :class:`~calib.problem.targets.FeatureRequest` records of
  the targets measured at a condition;
- :class:`TimeDomainGroup` (``time_domain = true``): stick-slip features of one driven run
  (:mod:`calib.models.rig_time`);
- :class:`LimitCycleGroup` (``time_domain = true, stick_slip = "limit_cycle"``): the same features
  from the stable orbit of the exact switch-law path (:mod:`calib.models.rig_orbit`).

The modal and limit-cycle derivatives share the two compiles per direction (the modes by eigenvalue
perturbation, f_ss by the implicit function theorem on the same compiled pair), so they stay together in
:func:`calib.models.rig_jacobian.rig_feature_jacobian`, which asks :attr:`FeatureGroup.shared_jacobian`
which of them to compute; the dataset group's stick modes are its own hook.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from calib.models.rig_orbit import OrbitSearch, orbit_features
from core.threads import blas_single
from model.rig import effects as E
from model.rig.spec.params import with_values

MODAL_FEATURES = {"mode_a_frequency": "Hz", "mode_b_frequency": "Hz", "mode_a_damping_ratio": "dimensionless",
                  "mode_b_damping_ratio": "dimensionless", "static_friction_coefficient": "dimensionless"}
TIME_DOMAIN_FEATURES = {"stick_slip_frequency": "Hz", "stick_slip_ratio": "dimensionless",
                        "stick_fraction": "dimensionless", "peak_rod_force": "N"}
# limit-cycle features only: how sure f_ss is (0 on a stable orbit) and which regime gave it
ORBIT_FEATURES = {"stick_slip_frequency_uncertainty": "Hz", "stick_slip_periodic": "dimensionless"}


class FeatureGroup:
    """Base of every feature group: hooks that add nothing (module docstring). Subclasses are frozen
    dataclasses; ``shared_jacobian`` names the derivatives the adapter's shared compiled pair gives
    ("modal", "limit_cycle"), none by default."""

    name: ClassVar[str] = ""
    shared_jacobian: ClassVar[str] = ""

    def features(self) -> dict[str, str]:
        return {}

    def uncertainties(self) -> dict[str, str]:
        return {}

    def evaluate(self, model, values: dict, compiled) -> dict:
        return {}

    def jacobian(self, model, values: dict, directions: dict, wanted) -> tuple[dict, dict]:
        return {}, {}


@dataclass(frozen=True)
class ModalGroup(FeatureGroup):
    """Modes A/B of the stick state, tracked by MAC against the nominal ones, and the friction law's
    peak. ``track`` False: a study of dataset features alone, which fits no mode A/B, does not track
    them (the peak is still computed)."""

    track: bool = True

    name = "modal"
    shared_jacobian = "modal"

    def features(self) -> dict[str, str]:
        return dict(MODAL_FEATURES)

    def evaluate(self, model, values: dict, compiled) -> dict:
        out = {}
        if self.track:
            found = model.tracked_modes(values, compiled)
            out = {"mode_a_frequency": found["A"].mode.frequency_hz, "mode_b_frequency": found["B"].mode.frequency_hz,
                   "mode_a_damping_ratio": found["A"].mode.damping_ratio,
                   "mode_b_damping_ratio": found["B"].mode.damping_ratio}
        out["static_friction_coefficient"] = float(model.law(compiled).peak()[1])
        return out


@dataclass(frozen=True)
class DatasetGroup(FeatureGroup):
    """The features of a simulated rig dataset for ``requests`` (:class:`~calib.problem.targets.FeatureRequest`
    records of the targets measured at a condition; none until the adapter is bound to targets), one
    simulated run of the model's ``duration`` and ``friction`` per condition."""

    requests: tuple = ()

    name = "dataset"

    def features(self) -> dict[str, str]:
        from calib.models.rig_dataset import dataset_feature_units

        return dataset_feature_units()

    def evaluate(self, model, values: dict, compiled) -> dict:
        if not self.requests:
            return {}
        from calib.models.rig_dataset import dataset_feature_values

        rig_values, effect_values = E.split_values({k: float(v) for k, v in values.items()})
        with blas_single():
            return dataset_feature_values(with_values(model.spec, rig_values),
                                          E.with_effect_values(model.effects, effect_values), self.requests,
                                          model.friction, model.duration)

    def jacobian(self, model, values: dict, directions: dict, wanted) -> tuple[dict, dict]:
        """The stick modes of the simulated datasets (:func:`calib.models.rig_dataset.stick_mode_derivatives`)."""
        dataset = [r for r in self.requests if r.key in wanted]
        if not dataset:
            return {}, {}
        from calib.models.rig_dataset import stick_mode_derivatives
        from calib.models.rig_jacobian import JACOBIAN_STEP, step_along

        got = stick_mode_derivatives(model, values, directions, dataset, step_along)
        step = f"relative step {JACOBIAN_STEP:g}"
        return got, {k: f"exact: eigenvalue of the stuck rig at the target's condition, central differences "
                        f"({step}); ERA measures these modes" for k in got}


@dataclass(frozen=True)
class TimeDomainGroup(FeatureGroup):
    """Stick-slip features of one driven run of the model's ``duration``, cycles counted after its
    ``transient``, with its ``friction`` law and ``pads`` (:func:`calib.models.rig_time.time_domain_features`)."""

    name = "time_domain"

    def features(self) -> dict[str, str]:
        return dict(TIME_DOMAIN_FEATURES)

    def evaluate(self, model, values: dict, compiled) -> dict:
        from calib.models.rig_time import time_domain_features

        with blas_single():
            return time_domain_features(compiled, model.duration, model.transient, model.friction, model.pads)


@dataclass(frozen=True)
class LimitCycleGroup(FeatureGroup):
    """Stick-slip features of the stable orbit of the exact switch-law path (``search``:
    :class:`calib.models.rig_orbit.OrbitSearch`), or of an irregular run its rate with its uncertainty."""

    search: OrbitSearch = field(default_factory=OrbitSearch)

    name = "limit_cycle"
    shared_jacobian = "limit_cycle"

    def features(self) -> dict[str, str]:
        return {**TIME_DOMAIN_FEATURES, **ORBIT_FEATURES}

    def uncertainties(self) -> dict[str, str]:
        return {"stick_slip_frequency": "stick_slip_frequency_uncertainty"}

    def evaluate(self, model, values: dict, compiled) -> dict:
        return orbit_features(model.orbit(values, compiled), self.search)
