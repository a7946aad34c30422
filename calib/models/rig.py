"""The compiled rig model (issue 3) as a calibration model: bushings, contact and estimated quantities.

Parameters are paths into the rig description (:mod:`model.rig.spec.params`), SI:

- ``bushing.B<i>.k.<x|y|z>`` N/m, ``bushing.B<i>.k.<rx|ry|rz>`` N*m/rad, ``bushing.B<i>.c.<...>``
  N*s/m, N*m*s/rad, for the five bushings of Table 5.2 (the active set: ``parameter_set`` =
  ``"nominal"`` (Table 5.4) or ``"thesis-calibrated"`` (Table 6.2)). Default bounds 0.3 .. 3 x the
  set's value, log scale.
- contact: ``friction.mu_s``, ``friction.mu_d`` (eq. 5.2, lin, 0.1 .. 0.8 and 0.05 .. 0.8),
  ``friction.v_s``, ``friction.v_d`` m/s (log, /10 .. x10), ``contact_law.k`` N/m^e and
  ``contact_law.c_max`` N*s/m (eq. 5.1, log, /10 .. x10).
- estimated quantities (the thesis gives none of them; the rig file estimates them and fits some to
  the ADAMS modes): ``body.<b>.mass`` kg of every body, ``body.disc.inertia.yy`` kg*m^2,
  ``flex.<b>.stiffness_scale`` - of every flexible body. Default bounds 0.5 .. 2 x, log.

Features (all of the stick state, pads locked to the disc, as ADAMS's Table 6.1):

- ``mode_a_frequency``, ``mode_b_frequency`` Hz and ``mode_a_damping_ratio``,
  ``mode_b_damping_ratio`` -: undamped natural frequency |lambda|/(2 pi) and damping ratio of the
  modes labelled A and B by MAC against mode A / mode B *at nominal* (:mod:`model.rig.mode_labels`:
  the labels of the rig at the parameter set's values, corner and arm sensors). With effects the
  nominal labels themselves follow the rig's modes: they are given against the rig without its
  effects, and no label goes to a mode whose kinetic energy sits mostly in a body an effect added.
  A mode whose best MAC is below ``mac_threshold`` (default 0.7), an ambiguous label (two candidates
  within :data:`model.rig.mode_labels.AMBIGUITY_MARGIN`, or the best match local to an added body) or
  A and B landing on the same mode is an :class:`~core.errors.EvaluationFailure` with the reason: a
  calibration never silently follows another mode.
- ``static_friction_coefficient`` -: the peak of the friction law, ``law.peak()`` (eq. 5.2: mu_s).
- with ``options = { dataset_features = true }``: the features of a rig dataset (:mod:`calib.data.features`)
  for targets measured at an operating condition, one simulated dataset per condition
  (:mod:`calib.models.rig_dataset`, ``duration`` default the baseline's 6 s, its ``friction`` and cut-off);
- with ``options = { time_domain = true }`` (and ``friction = "adams"|"switch"``, the driven run's
  law, default the baseline's ``switch``, :mod:`calib.common.baseline`; see :func:`calib.models.rig_time.time_law`): ``stick_slip_frequency`` Hz, ``stick_slip_ratio`` -
  (stick duration / slip duration), ``stick_fraction`` -, ``peak_rod_force`` N from the driven
  simulation :func:`model.rig.sim.simulate.simulate_rig` (see :mod:`calib.models.rig_time`);
  with ``stick_slip = "limit_cycle"`` (switch law only) the same features from the stable periodic
  orbit of the exact switch-law path; an irregular run gives only ``stick_slip_frequency``, its own
  mean rate, with ``stick_slip_frequency_uncertainty`` Hz (its standard error; 0 on a stable orbit) and
  ``stick_slip_periodic`` (1 stable orbit, 0 irregular run) (:mod:`calib.models.rig_orbit`; options
  ``pads``, ``duration`` (the orbit search's run), ``max_duration``, ``max_period``).

The options choose feature groups (:mod:`calib.models.rig_groups`: modal always, dataset features,
time domain or limit cycle; :func:`feature_groups`), composed in the adapter: its ``features``,
``evaluate``, ``feature_uncertainties`` and Jacobian ask each group in order through the same hooks.

Derivatives (optional hook :meth:`RigCalibrationModel.feature_jacobian`, used by the least-squares
runner and the local sensitivity; :mod:`calib.models.rig_jacobian`): the modal features by eigenvalue
perturbation, ``stick_slip_frequency`` of a stable orbit by the implicit function theorem on its
shooting equations, ``static_friction_coefficient`` by a central difference; the other stick-slip
features not (the caller differences them).

Evaluations run with BLAS limited to one thread (:func:`core.threads.blas_single`): the matrices are ~160 x 160,
where OpenBLAS's threads cost more than they give (measured on 2 loaded cores: compile 1.9 s ->
0.05 s, complex modes 1.5 s -> 0.04 s). Compiled structure is reused between evaluations that only
change bushing, contact-law and friction values (:mod:`model.rig.compile` ``compile_structure`` /
``finish``); any other path recompiles from the spec.
"""
from __future__ import annotations

import dataclasses
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from calib.common.baseline import BASELINE
from calib.problem.model import FeatureJacobian
from calib.models.rig_groups import (MODAL_FEATURES, DatasetGroup, FeatureGroup, LimitCycleGroup, ModalGroup,
                                     TimeDomainGroup)
from calib.models.rig_orbit import PADS, Orbit, OrbitSearch, find_orbit
from calib.models.rig_time import TIME_LAWS, time_law
from calib.problem.parameters import Parameter, ParameterSpace, Physical
from core.errors import EvaluationFailure, InputError
from core.threads import blas_single
from model.rig import effects as E
from model.rig.compile import Structure, compile_rig, compile_structure, finish, structure_paths
from model.rig.mode_labels import ModeReference, reference_from
from model.rig.modes import TrackResult, mac, modes
from model.rig.spec import types as S
from model.rig.spec.load import load_rig
from model.rig.spec.params import get_parameter, physical_range, with_values

PARAMETER_SETS = ("nominal", "thesis-calibrated")
STICK_SLIP_SOURCES = ("run", "limit_cycle")
# option -> SI unit (None: not a quantity)
OPTIONS = {"rig": None, "time_domain": bool, "mac_threshold": None, "truncate_hz": "Hz", "duration": "s",
           "transient": "s", "friction": TIME_LAWS, "stick_slip": STICK_SLIP_SOURCES, "pads": PADS,
           "max_duration": "s", "max_period": None, "dataset_features": bool}
DEFAULT_MAC_THRESHOLD = 0.7
MEMO_SIZE = 4       # orbits kept for the Jacobian of the point just evaluated (least squares: f, then J)


def _unit_label(unit: str) -> str:
    return "dimensionless" if unit in ("", "-") else unit


def default_space(spec: S.RigSpec, effects=()) -> ParameterSpace:
    """Every calibratable path of ``spec`` and of its ``effects`` with its default bounds (module
    docstring; an effect's parameters keep their physical bounds and scale)."""
    params = []

    def add(path, lo_factor, hi_factor, scale="log", lo=None, hi=None):
        v, unit = get_parameter(spec, path)
        physical = Physical(*physical_range(spec, path))
        lo = v * lo_factor if lo is None else lo
        hi = min(v * hi_factor if hi is None else hi, physical.high)   # e.g. an inertia's triangle inequality
        params.append(Parameter(path, _unit_label(unit), v, lo, hi, scale, physical))

    for b in spec.bushings:
        for kc in ("k", "c"):
            for ax in S.BUSHING_AXES:
                add(f"bushing.{b}.{kc}.{ax}", 0.3, 3.0)
    add("friction.mu_s", 0, 0, "lin", 0.1, 0.8)
    add("friction.mu_d", 0, 0, "lin", 0.05, 0.8)
    for p in ("friction.v_s", "friction.v_d", "contact_law.k", "contact_law.c_max"):
        add(p, 0.1, 10.0)
    if spec.contact_law.compliant_stick:      # the pads' stick springs (estimates)
        add("contact_law.tangential_stiffness", 0.1, 10.0)
        if spec.contact_law.tangential_damping > 0:
            add("contact_law.tangential_damping", 0.1, 10.0)
    for name in list(spec.rigid) + list(spec.flex):
        add(f"body.{name}.mass", 0.5, 2.0)
    add("body.disc.inertia.yy", 0.5, 2.0)
    for name in spec.flex:
        add(f"flex.{name}.stiffness_scale", 0.5, 2.0)
    for path, p in E.effect_parameters(effects).items():   # an effect's bounds are its physical range
        params.append(Parameter(path, _unit_label(p.unit), p.value, p.lower, p.upper, p.scale,
                                Physical(p.lower, p.upper, False, "within the effect's physical bounds")))
    return ParameterSpace(tuple(params))


@dataclass(frozen=True, eq=False)
class RigCalibrationModel:
    """Adapter of :func:`model.rig.compile.compile_rig` + :func:`model.rig.modes.modes` to
    :class:`calib.models.CalibrationModel` (see the module docstring).

    reference : the stick-state modes A and B at nominal (:class:`~model.rig.mode_labels.ModeReference`:
    their sensor shapes and frequencies, and the bodies of the rig without its effects);
    structure : the compiled structure at nominal (reused while only bushing, contact-law and friction
    values change); space : every parameter path (:func:`default_space`); effects : the unmodelled
    effects added to the rig (:mod:`model.rig.effects`), their parameters ``effect.<name>.<param>``;
    groups : the feature groups it computes, in order (:mod:`calib.models.rig_groups`: modal, dataset
    features, time domain or limit cycle), built from the study options by :meth:`from_spec`;
    duration, transient, friction, pads : the driven runs' settings (time domain, dataset features,
    :meth:`spectra`).
    """

    spec: S.RigSpec
    parameter_set: str
    reference: ModeReference
    structure: Structure
    space: ParameterSpace
    effects: tuple = ()
    mac_threshold: float = DEFAULT_MAC_THRESHOLD
    truncate_hz: float | None = None
    duration: float = 3.0
    transient: float = 1.0
    friction: str = BASELINE.friction
    pads: str = "separate"
    name: str = "rig"
    groups: tuple = (ModalGroup(),)
    # orbits of the last few points evaluated, keyed by their values: a pure memo (an orbit is a
    # function of the values), so feature_jacobian does not repeat the search evaluate just did
    _memo: OrderedDict = field(default_factory=OrderedDict, init=False, repr=False, compare=False)
    _memo_lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False, compare=False)

    @classmethod
    def from_parameter_set(cls, parameter_set: str | None, options: dict, effects: tuple = (),
                           values: dict | None = None) -> "RigCalibrationModel":
        """The adapter of a study's ``[model]``: the rig file ``options["rig"]`` with its bushing set
        ``parameter_set`` (None: the baseline's), ``values`` {path: SI} set on it (a study's
        ``[model] values``: where every path not freed stays, and where a freed one starts unless the
        study gives its ``nominal``) and ``effects`` added (a study's ``[[effect]]`` tables)."""
        parameter_set = BASELINE.bushings if parameter_set is None else parameter_set
        if parameter_set not in PARAMETER_SETS:
            raise InputError("model.parameter_set", f"the rig model has the bushing sets {PARAMETER_SETS}", parameter_set,
                             'use parameter_set = "nominal" or "thesis-calibrated"')
        from calib.problem.model import parse_options

        kw = parse_options("rig", options, OPTIONS)
        for k in ("truncate_hz", "duration", "transient", "max_duration"):
            if k in kw and not kw[k] > 0:
                raise InputError(f"model.options.{k}", "must be > 0", options[k], "give a positive quantity")
        if "transient" in kw and kw["transient"] >= kw.get("duration", 3.0):
            raise InputError("model.options.transient", "must be shorter than the duration", options["transient"],
                             "shorten the transient or lengthen the duration")
        if kw.get("stick_slip") == "limit_cycle":
            kw.update(_orbit_options(kw, options))
            kw.pop("max_duration", None)
        elif "max_duration" in kw or "max_period" in options or "pads" in kw and not kw.get("time_domain"):
            given = sorted(k for k in ("max_duration", "max_period", "pads") if k in options)
            raise InputError("model.options", 'max_duration and max_period belong to stick_slip = "limit_cycle", pads '
                             'to time_domain = true', given, 'add stick_slip = "limit_cycle" (and time_domain = true) '
                             'or remove them')
        if "mac_threshold" in options:
            t = options["mac_threshold"]
            if isinstance(t, bool) or not isinstance(t, (int, float)) or not 0 < t < 1:
                raise InputError("model.options.mac_threshold", "must be a number in (0, 1)", t, "use e.g. 0.7")
            kw["mac_threshold"] = float(t)
        if kw.get("dataset_features") and "truncate_hz" in kw:
            raise InputError("model.options.truncate_hz", "cannot be combined with dataset_features (each condition is "
                             "simulated on the untruncated model)", options["truncate_hz"], "remove truncate_hz")
        if kw.get("dataset_features"):
            kw.setdefault("duration", BASELINE.duration_s)   # the generator's and the diagnosis' record length
        if kw.get("time_domain") and "truncate_hz" in kw:
            raise InputError("model.options.truncate_hz", "cannot be combined with time_domain (the simulation "
                             "reduces the untruncated model itself)", options["truncate_hz"], "remove truncate_hz")
        rig = options.get("rig", BASELINE.rig)
        if not isinstance(rig, str):
            raise InputError("model.options.rig", "must be a rig file path or a packaged rig name", rig, 'write rig = "thesis"')
        spec = load_rig(rig, bushings=parameter_set)
        if values:
            for path in values:
                if path.startswith("effect."):
                    raise InputError(f"model.values '{path}'", "must be a rig path (an effect's values are its "
                                     "[[effect]] table's fields)", path, "move the value into the [[effect]] table")
                get_parameter(spec, path)     # an unknown path: InputError naming it
            spec = with_values(spec, values)
        return cls.from_spec(spec, effects=tuple(effects), **kw)

    @classmethod
    def from_spec(cls, spec: S.RigSpec, effects=(), *, time_domain: bool = False, stick_slip: str = "run",
                  dataset_features: bool = False, orbit_search: OrbitSearch | None = None,
                  **kw) -> "RigCalibrationModel":
        """The adapter for a loaded spec (and ``effects``) with the feature groups the options name
        (:func:`feature_groups`); modes A/B at its own (nominal) values (:func:`_nominal_reference`). A
        study of dataset features alone (``dataset_features`` option) does not need them: where the
        labels are lost or ambiguous there, the adapter has no reference (``reference`` None) and a study
        that fits modes A/B is refused by :meth:`for_targets`."""
        kw["groups"] = feature_groups(time_domain, stick_slip, dataset_features, orbit_search)
        truncate = kw.get("truncate_hz")
        with blas_single():
            structure = compile_structure(spec, effects)
            compiled = finish(structure, spec, truncate_hz=truncate)
            try:
                reference = _nominal_reference(spec, structure.effects, compiled, truncate, f"rig '{spec.name}'",
                                               spec.path)
            except InputError:
                if not dataset_features:
                    raise
                reference = None   # only a study that fits modes A/B needs them (for_targets says so)
        return cls(spec, spec.bushing_set, reference, structure, default_space(spec, structure.effects),
                   structure.effects, **kw)

    @property
    def reference_shapes(self) -> dict:
        """{"A"|"B": (n_channels,) complex} the nominal stick-state sensor shapes ({} without a reference)."""
        return {} if self.reference is None else dict(self.reference.shapes)

    @property
    def reference_frequencies_hz(self) -> dict:
        return {} if self.reference is None else dict(self.reference.frequencies_hz)

    def at_nominal(self, values: dict) -> "RigCalibrationModel":
        """The same model tracking modes A/B at ``values`` ({path: SI}) instead of the spec's own: the
        modes there that carry the spec's own labels (by MAC against them, at least ``mac_threshold``;
        the estimates of the anchor study hold B's shape at 0.64 and 0.49 in two modes whose rotation
        shares, 0.64 and 0.56, would not tell them apart).

        A study whose nominal differs from the rig file (e.g. the anchor study starting from the
        estimates) follows the modes it starts from.
        """
        changed = {k: v for k, v in values.items() if v != self.parameters.nominal()[k]}
        if not changed or self.reference is None:   # a dataset-feature study without modes A/B tracks none
            return self
        with blas_single():
            compiled = self.compiled(changed)
            r = modes(compiled, "stick", reference=self.reference, min_mac=self.mac_threshold)
        _certain(r, f"rig study nominal {changed}", None)
        reference = dataclasses.replace(reference_from(r, compiled, f"the study nominal of rig '{self.spec.name}'"),
                                        bodies=self.reference.bodies)
        return dataclasses.replace(self, reference=reference)

    # -- protocol --------------------------------------------------------------------------------
    @property
    def parameters(self) -> ParameterSpace:
        return self.space

    @property
    def features(self) -> dict[str, str]:
        out = {}
        for g in self.groups:
            out.update(g.features())
        return out

    def group(self, kind: type) -> FeatureGroup | None:
        """The adapter's group of type ``kind`` (:mod:`calib.models.rig_groups`), or None."""
        return next((g for g in self.groups if isinstance(g, kind)), None)

    @property
    def requests(self) -> tuple:
        """The :class:`~calib.problem.targets.FeatureRequest` records the dataset group evaluates (() without one)."""
        g = self.group(DatasetGroup)
        return () if g is None else g.requests

    @property
    def orbit_search(self) -> OrbitSearch:
        """How the orbit is searched: the limit-cycle group's, else the default (the Jacobian's and tests' orbit)."""
        g = self.group(LimitCycleGroup)
        return OrbitSearch() if g is None else g.search

    def for_targets(self, targets) -> "RigCalibrationModel":
        """The model that also computes the targets measured at a condition (dataset features)."""
        requests = targets.at_condition()
        if requests and self.group(DatasetGroup) is None:
            raise InputError("targets", "measured at an operating condition need the rig model's dataset features",
                             [r.key for r in requests[:3]], "add dataset_features = true to [model] options")
        modal = any(f in MODAL_FEATURES and f != "static_friction_coefficient" for f in targets.features)
        lost = [k for k in ("A", "B") if k not in self.reference_shapes]
        if modal and lost:
            raise InputError(f"rig '{self.spec.name}'", f"needs modes A and B at its nominal values to track for the "
                             f"modal targets", f"no mode {lost[0]} found in the stick state", "fit dataset features "
                             "only, or start from values where the stick state has both modes", self.spec.path)
        track = modal or not requests     # a study of dataset features alone does not track A/B
        groups = tuple(ModalGroup(track) if isinstance(g, ModalGroup) else DatasetGroup(requests)
                       if isinstance(g, DatasetGroup) else g for g in self.groups)
        return dataclasses.replace(self, groups=groups)

    def unmatched_targets(self, values: dict) -> dict:
        """{target key: reason} of the measured mode targets the model at ``values`` ({path: SI}) has no
        simulated mode for (:func:`calib.models.rig_dataset.unmatched_mode_requests`); {} without any."""
        if not self.requests:
            return {}
        from calib.models.rig_dataset import unmatched_mode_requests

        rig_values, effect_values = E.split_values({k: float(v) for k, v in values.items()})
        with blas_single():
            return unmatched_mode_requests(with_values(self.spec, rig_values),
                                           E.with_effect_values(self.effects, effect_values), self.requests,
                                           self.friction, self.duration)

    @property
    def feature_uncertainties(self) -> dict[str, str]:
        """{feature: the feature holding its own uncertainty} (same unit; the objective combines it with
        the target's, :func:`calib.problem.objective.target_residuals`)."""
        out = {}
        for g in self.groups:
            out.update(g.uncertainties())
        return out

    def compiled(self, values: dict):
        """The compiled :class:`~model.rig.compile.RigModel` at ``values`` ({path: SI}).

        Reuses the compiled structure when every changed path is a bushing, contact-law or friction
        value (``model.rig.compile.structure_paths``); a changed effect parameter or any other path
        recompiles. Out-of-range values are an EvaluationFailure.
        """
        unknown = sorted(set(values) - set(self.parameters.paths))
        if unknown:
            raise InputError("rig parameters", "must be paths of the rig calibration model", unknown,
                             "see calib.models.rig.default_space for the paths")
        if not all(math.isfinite(float(v)) for v in values.values()):
            raise EvaluationFailure(f"non-finite parameter values: { {k: v for k, v in values.items() if not math.isfinite(float(v))} }")
        nominal = self.parameters.nominal()
        changed = {k: float(v) for k, v in values.items() if float(v) != nominal[k]}
        rig_values, effect_values = E.split_values(changed)
        try:
            spec = with_values(self.spec, rig_values)
            effects = E.with_effect_values(self.effects, effect_values)
        except InputError as exc:   # an optimizer stepped outside the physical range
            raise EvaluationFailure(f"invalid parameters: {exc}") from None
        structural = [p for p in changed if not p.startswith(structure_paths())]
        if structural:
            return compile_rig(spec, effects=effects, truncate_hz=self.truncate_hz)
        return finish(self.structure, spec, truncate_hz=self.truncate_hz)

    def tracked_modes(self, values: dict, compiled=None) -> dict:
        """{"A"|"B": TrackResult} of the stick state at ``values`` (or of ``compiled``, the compiled
        model at those values): the modes labelled A and B against the nominal ones
        (:mod:`model.rig.mode_labels`, MAC at least ``mac_threshold``). A lost or ambiguous label is an
        EvaluationFailure with the reason (recorded; the study goes on)."""
        if self.reference is None:
            raise EvaluationFailure("modes A/B: the stick state had no certain mode A and B at nominal to track")
        with blas_single():
            result = modes(self.compiled(values) if compiled is None else compiled, "stick", reference=self.reference,
                           min_mac=self.mac_threshold)
        found = {}
        for label in ("A", "B"):
            mode = result.unambiguous(label)   # the reason names the reference and the candidates
            d = result.labels[label]
            found[label] = TrackResult(mode, d.index, d.score, d.rival_score if d.rival is not None else 0.0)
        return found

    def evaluate(self, values: dict[str, float]) -> dict[str, float]:
        with blas_single():
            compiled = self.compiled(values)
        out = {}
        for g in self.groups:   # in order: modal, dataset features, time domain or limit cycle
            out.update(g.evaluate(self, values, compiled))
        return out

    def law(self, compiled, name: str | None = None):
        """The friction law ``name`` (default the model's) of the compiled rig; parameters an optimizer
        made invalid (e.g. mu_d > mu_s for the switch law) are an EvaluationFailure."""
        try:
            return time_law(compiled, name or self.friction)
        except InputError as exc:
            raise EvaluationFailure(f"invalid parameters: {exc}") from None

    # -- the limit cycle and the Jacobian hook ----------------------------------------------------
    def orbit(self, values: dict, compiled=None) -> Orbit:
        """The orbit search (:func:`calib.models.rig_orbit.find_orbit`) at ``values`` ({path: SI}),
        remembered for the few points evaluated last."""
        key = tuple(sorted((k, float(v)) for k, v in values.items()))
        with self._memo_lock:
            if key in self._memo:
                self._memo.move_to_end(key)
                return self._memo[key]
        with blas_single():
            compiled = self.compiled(values) if compiled is None else compiled
            found = find_orbit(compiled, self.law(compiled, "switch"), self.orbit_search)
        with self._memo_lock:
            self._memo[key] = found
            while len(self._memo) > MEMO_SIZE:
                self._memo.popitem(last=False)
        return found

    def feature_jacobian(self, values: dict, directions: dict, features=None) -> FeatureJacobian:
        """Derivatives of the features at ``values`` ({path: SI}) along ``directions`` ({name: {path:
        d value / d t}}, SI per unit t): ``{feature: {name: d feature / d t}}`` with how each was
        obtained (:func:`calib.models.rig_jacobian.rig_feature_jacobian`: the modes by eigenvalue
        perturbation, f_ss of a stable orbit by the implicit function theorem, both exact given the
        compile step's differenced matrices). Raises EvaluationFailure where the features themselves
        fail (a lost mode)."""
        from calib.models.rig_jacobian import rig_feature_jacobian

        with blas_single():
            return rig_feature_jacobian(self, values, directions, features)

    def spectra(self, values: dict) -> dict:
        """Caliper z acceleration spectrum of a driven run at ``values`` (plotted in reports, before
        and after): ``{channel: (frequency (n,) Hz, amplitude (n,) m/s^2)}``. The model's time
        simulation needs the untruncated model; with ``truncate_hz`` set it is recompiled without."""
        from calib.models.rig_time import caliper_spectrum_at

        with blas_single():
            compiled = self.compiled(values)
            if self.truncate_hz is not None:
                rig_values, effect_values = E.split_values(dict(values))
                compiled = compile_rig(with_values(self.spec, rig_values),
                                       effects=E.with_effect_values(self.effects, effect_values))
            return caliper_spectrum_at(compiled, self.duration, self.transient, law=self.friction, pads=self.pads)

    def claims(self) -> tuple:
        """Claims of the thesis about this model's parameters, checked by
        :func:`calib.sensitivity.statements.check_claim` in reports: (path, moves, still, claim)."""
        return (("bushing.B3.k.z", ("mode_b_frequency",), ("mode_a_frequency", "stick_slip_frequency"),
                 "thesis sec. 6.3: a stiffness change in Bushing_3's z direction moves mode B (ADAMS mode 19) "
                 "but neither mode A (mode 17) nor the stick-slip cycles"),)

    def placeholders(self) -> dict:
        """{path: why} of values that stand in for data the thesis does not give: every bushing's
        rotational damping (Tables 5.4 and 6.2 print 0.001, each in its own unit, 57x apart)."""
        why = "placeholder: Tables 5.4 and 6.2 print 0.001 (in N*mm*s/rad and N*mm*s/deg), no data"
        return {f"bushing.{b}.c.{ax}": why for b in self.spec.bushings for ax in ("rx", "ry", "rz")}

    def mode_shapes(self, values: dict) -> dict:
        """Stick-state modes A and B at the corner/arm sensors: ``{"stick": (freqs (2,) Hz, shapes
        (n_channels, 2) real part after phase alignment, channel names, mode labels)}`` (plotted in reports)."""
        found = self.tracked_modes(values)
        cols = []
        for k in ("A", "B"):
            y = found[k].mode.shape
            c = np.vdot(y, self.reference_shapes[k])   # phase (and sign) aligned to the nominal shape
            cols.append((y * (c / abs(c) if abs(c) > 0 else 1.0)).real)
        shapes = np.column_stack(cols)
        freqs = np.array([found[k].mode.frequency_hz for k in ("A", "B")])
        return {"stick": (freqs, shapes / np.max(np.abs(shapes), axis=0), self._channels(),
                          ("A (translational)", "B (rotational)"))}

    def mode_labels(self, values: dict) -> dict:
        """How modes A and B are labelled at ``values`` ({path: SI}), JSON-ready: ``{"reference": what
        the labels are given against, "labels": {"A"|"B": LabelDecision.to_dict}}``. A lost or ambiguous
        label is described, not raised (the report says it); EvaluationFailure only where the rig itself
        cannot be compiled."""
        with blas_single():
            result = modes(self.compiled(values), "stick", reference=self.reference, min_mac=self.mac_threshold)
        return {"reference": result.reference,
                "labels": {lab: d.to_dict(result.modes) for lab, d in result.labels.items()}}

    def _channels(self):
        return tuple(f"{s}.{a}" for s in self.spec.sensors for a in ("x", "y", "z"))

    def shape_mac(self, values: dict) -> dict:
        """MAC of the tracked A/B shapes at ``values`` against the nominal ones."""
        found = self.tracked_modes(values)
        return {k: mac(self.reference_shapes[k], found[k].mode.shape) for k in found}



def _nominal_reference(spec: S.RigSpec, effects: tuple, model, truncate_hz, element: str, source) -> ModeReference:
    """Modes A and B of ``model`` (``spec`` with ``effects``, compiled at the nominal) as the adapter's
    reference. With effects they are labelled against the rig without them (``spec`` alone, labelled by its
    own rule) and the bodies the labels know at every evaluation are the rig's own (an effect's bodies stay
    foreign); without effects by the rule for a rig file on its own (:mod:`model.rig.mode_labels`).
    InputError when a label is lost or ambiguous there."""
    base_reference = None
    if effects:
        base = finish(compile_structure(spec), spec, truncate_hz=truncate_hz)
        own = modes(base)
        _certain(own, element, source)
        base_reference = reference_from(own, base, f"rig '{spec.name}' without its effects")
    result = modes(model, reference=base_reference)
    _certain(result, element + (" with its effects" if effects else ""), source)
    return dataclasses.replace(reference_from(result, model, f"the nominal of rig '{spec.name}'"),
                               bodies=None if base_reference is None else base_reference.bodies)


def _certain(result, element: str, source) -> dict:
    """{"A"|"B": Mode} of ``result``; InputError naming the reason when a label is missing or ambiguous
    at nominal (a calibration cannot start from a mode it cannot name)."""
    found = {}
    for label in ("A", "B"):
        try:
            found[label] = result.unambiguous(label)
        except EvaluationFailure as exc:
            raise InputError(element, f"needs one clear mode {label} at its nominal values to track", exc.reason,
                             "check the rig file (bushings, masses), or start the study where the modes are clear",
                             source) from None
    return found


def feature_groups(time_domain: bool = False, stick_slip: str = "run", dataset_features: bool = False,
                   orbit_search: OrbitSearch | None = None) -> tuple[FeatureGroup, ...]:
    """The feature groups of the study options (module docstring), in evaluation order: modes A/B and
    the friction peak always, then the dataset features, then the stick-slip features of one run or
    of the limit cycle."""
    groups = [ModalGroup()]
    if dataset_features:
        groups.append(DatasetGroup())
    if time_domain:
        groups.append(LimitCycleGroup(orbit_search or OrbitSearch()) if stick_slip == "limit_cycle"
                      else TimeDomainGroup())
    return tuple(groups)


def _orbit_options(kw: dict, options: dict) -> dict:
    """The checked limit-cycle options (``stick_slip = "limit_cycle"``): the orbit search and the run length."""
    if kw.get("friction") != "switch" or not kw.get("time_domain"):
        raise InputError("model.options.stick_slip", 'the limit cycle needs time_domain = true and friction = "switch" '
                         '(the exact path is piecewise linear)', options["stick_slip"],
                         'add friction = "switch", time_domain = true')
    if "transient" in kw:
        raise InputError("model.options.transient", 'counts the cycles of one run (stick_slip = "run"); the limit '
                         'cycle is judged by its own search', options["transient"], "remove transient")
    period = options.get("max_period", OrbitSearch.max_period)
    if isinstance(period, bool) or not isinstance(period, int):
        raise InputError("model.options.max_period", "must be an integer 1 .. 8", period, "write max_period = 1")
    duration = kw.get("duration", OrbitSearch.transient)
    search = OrbitSearch(kw.get("pads", "separate"), transient=duration, max_transient=kw.get("max_duration", duration),
                         max_period=period)
    return {"orbit_search": search, "duration": duration}
