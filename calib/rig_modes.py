"""The mode table of a rig (``calib modes RIG``): complex modes in one state with mode A/B labels."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class RigModeTable:
    """The modes of rig ``name`` (file ``rig``) up to ``f_max_hz``; ``result`` is the
    :func:`model.rig.modes.modes` result; ``plot``: the mode-shape PNG written, or None."""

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

    def rows(self) -> list[dict]:
        """One JSON-ready row per mode (SI; ``pivot_m`` None where undefined)."""
        return [{"mode": m.number, "frequency_hz": m.frequency_hz, "damped_frequency_hz": m.damped_frequency_hz,
                 "damping_ratio": m.damping_ratio, "label": m.label, "translation_score": m.translation_score,
                 "rotation_score": m.rotation_score, "pivot_m": [None if x != x else x for x in m.pivot]}
                for m in self.result.modes]

    def to_dict(self) -> dict:
        """The ``calib modes --json`` document; ``plot`` only when a plot was written."""
        r = self.result
        doc = {"rig": self.rig, "bushings": self.bushings, "state": r.state, "values_si": self.overrides,
               "units_si": self.units,
               "parameter_set": self.parameter_set, "applied": list(self.applied),
               "n_overdamped_filtered": r.n_overdamped, "n_rigid_filtered": r.n_rigid, "modes": self.rows()}
        if self.plot is not None:
            doc["plot"] = self.plot
        return doc


def rig_mode_table(rig, bushings: str | None, overrides: dict, state: str = "stick", f_max_hz: float = 200.0,
                   plot=None, *, parameters: str | None = None, si: bool = False,
                   storage: str | None = None, progress=None) -> RigModeTable:
    """Load and compile ``rig`` (path or packaged name) with the parameter set ``parameters`` (file or
    stored study, :func:`calib.rig_inputs.rig_inputs`) and ``overrides`` ({path: SI value or quantity
    string}; bare numbers of dimensional paths only with ``si``), compute its modes in ``state``
    (stick, slip, free) up to ``f_max_hz`` Hz and, if ``plot`` names a PNG file, draw the mode A/B
    shapes (side view) there. ``bushings`` None: the parameter set's, else nominal."""
    from calib.rig_inputs import rig_inputs
    from model.rig.compile import compile_rig
    from model.rig.modes import modes
    from model.rig.spec.params import get_parameter

    from calib.progress import quiet

    progress = quiet(progress)
    progress.stage(f"compiling the rig and its {state}-state modes")
    inputs = rig_inputs(rig, bushings, parameters, overrides, si=si, storage=storage)
    spec = inputs.spec
    model = compile_rig(spec, inputs.values)
    result = modes(model, state, f_max_hz=f_max_hz)
    progress.close()
    written = None
    if plot:
        from model.rig.plots.modes import plot_mode_shapes
        written = str(plot_mode_shapes(model, result, plot))
    return RigModeTable(spec.path, spec.name, spec.bushing_set, inputs.values, f_max_hz, result, written,
                        inputs.applied, inputs.parameter_set, {p: get_parameter(spec, p)[1] for p in inputs.values})
