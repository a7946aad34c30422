"""The mode table of a rig (``calib modes RIG``): complex modes in one state with mode A/B labels.

Labels (:mod:`model.rig.mode_labels`): with ``reference`` (a base rig: a path or a packaged name) by MAC
against that rig's own labelled modes, computed with the same bushing set and the values of the
parameter set and ``--set`` that it has; without one by the corner shares. Either way a mode whose
kinetic energy sits mostly in bodies the reference does not have (no reference rig: the bodies that
hang on the rig, :func:`model.rig.mode_labels.appendages`) never takes a label, and an ambiguous label
is said with its reason.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from model.rig.mode_labels import AMBIGUITY_MARGIN, LABEL_MAC_MIN, LOCAL_ENERGY_LIMIT, SHARE_MIN


@dataclass(frozen=True)
class RigModeTable:
    """The modes of rig ``name`` (file ``rig``) up to ``f_max_hz``; ``result`` is the
    :func:`model.rig.modes.modes` result; ``plot``: the mode-shape PNG written, or None;
    ``reference_rig``: the file of the base rig the labels were given against (None: the corner
    shares), ``reference_result`` its own modal result."""

    rig: str
    name: str
    bushings: str
    overrides: dict
    f_max_hz: float
    result: object
    plot: str | None = None
    applied: tuple = ()
    parameter_set: str | None = None
    units: dict = field(default_factory=dict)   # {path of overrides: SI unit}
    reference_rig: str | None = None
    reference_result: object = None

    def rows(self) -> list[dict]:
        """One JSON-ready row per mode (SI; ``pivot_m`` None where undefined; ``kinetic_energy``
        {body: fraction}; ``foreign_energy`` the fraction in bodies the reference does not have)."""
        return [{"mode": m.number, "frequency_hz": m.frequency_hz, "damped_frequency_hz": m.damped_frequency_hz,
                 "damping_ratio": m.damping_ratio, "label": m.label, "translation_score": m.translation_score,
                 "rotation_score": m.rotation_score, "pivot_m": [None if x != x else x for x in m.pivot],
                 "kinetic_energy": dict(m.kinetic_energy), "foreign_energy": m.foreign_energy}
                for m in self.result.modes]

    def labels(self) -> dict:
        """{"A"|"B": LabelDecision.to_dict} of the table's labels."""
        return {lab: d.to_dict(self.result.modes) for lab, d in self.result.labels.items()}

    def to_dict(self) -> dict:
        """The ``calib modes --json`` document; ``plot`` only when a plot was written."""
        r = self.result
        doc = {"rig": self.rig, "bushings": self.bushings, "state": r.state, "values_si": self.overrides,
               "units_si": self.units,
               "parameter_set": self.parameter_set, "applied": list(self.applied),
               "n_overdamped_filtered": r.n_overdamped, "n_rigid_filtered": r.n_rigid, "modes": self.rows(),
               "reference": r.reference, "reference_rig": self.reference_rig, "labels": self.labels(),
               "label_rule": {"local_energy_limit": LOCAL_ENERGY_LIMIT, "ambiguity_margin": AMBIGUITY_MARGIN,
                              "min_mac": LABEL_MAC_MIN, "min_share": SHARE_MIN}}
        if self.plot is not None:
            doc["plot"] = self.plot
        return doc


def rig_mode_table(selection, state: str = "stick", f_max_hz: float = 200.0, plot=None, *, progress=None,
                   reference: str | None = None) -> RigModeTable:
    """Load and compile the rig of ``selection`` (a :class:`calib.inputs.rig_inputs.RigSelection`: rig
    path or packaged name, bushing set, parameter set (file or stored study), ``--set`` overrides ({path:
    SI value or quantity string}; bare numbers of dimensional paths only with ``si``), storage;
    :func:`calib.inputs.rig_inputs.rig_inputs`), compute its modes in ``state`` (stick, slip, free) up to
    ``f_max_hz`` Hz, labelled against the base rig ``reference`` if given (module docstring), and, if
    ``plot`` names a PNG file, draw the mode A/B shapes (side view) there. Bushings None: the parameter
    set's, else nominal."""
    from calib.inputs.rig_inputs import rig_inputs
    from model.rig.compile import compile_rig
    from model.rig.modes import modes
    from model.rig.spec.params import get_parameter

    from calib.common.progress import quiet

    progress = quiet(progress)
    progress.stage(f"compiling the rig and its {state}-state modes")
    inputs = rig_inputs(selection)
    spec = inputs.spec
    model = compile_rig(spec, inputs.values)
    base, base_result, label_reference = None, None, None
    if reference is not None:
        base, base_result, label_reference = _reference(reference, spec, inputs.values, state, f_max_hz)
    result = modes(model, state, f_max_hz=f_max_hz, reference=label_reference)
    progress.close()
    written = None
    if plot:
        from model.rig.plots.modes import plot_mode_shapes
        written = str(plot_mode_shapes(model, result, plot))
    return RigModeTable(spec.path, spec.name, spec.bushing_set, inputs.values, f_max_hz, result, written,
                        inputs.applied, inputs.parameter_set, {p: get_parameter(spec, p)[1] for p in inputs.values},
                        base, base_result)


def _reference(reference: str, spec, values: dict, state: str, f_max_hz: float):
    """(file, modal result, ModeReference) of the base rig ``reference``: the rig's bushing set and those
    of ``values`` whose paths it has."""
    from core.errors import InputError
    from model.rig.compile import compile_rig
    from model.rig.mode_labels import reference_from
    from model.rig.modes import modes
    from model.rig.spec.load import load_rig
    from model.rig.spec.params import get_parameter

    try:
        base = load_rig(reference, spec.bushing_set)
    except InputError as exc:   # say which option named it
        raise InputError(f"--reference {reference}", exc.rule, exc.value, exc.fix, exc.source) from None
    own = {}
    for path, v in values.items():
        try:
            get_parameter(base, path)
        except InputError:
            continue      # a path of the added body: the base does not have it
        own[path] = v
    model = compile_rig(base, own)
    result = modes(model, state, f_max_hz=f_max_hz)
    return base.path, result, reference_from(result, model, f"rig '{base.name}' ({base.path})")
