"""The thesis's reference models as the commands run them (``calib reference``, ``calib stability``).

:data:`MODELS` are the SDOF mass on belt (section 2.2.1) and the 3-DOF drivetrain (Appendix B);
:func:`law_for` is the friction law each ``--friction`` choice means for them; :func:`run_reference`
integrates one model (the switch law event-driven, a smooth law with the stiff integrator) and
analyses its stick-slip.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

from model.friction import AdamsStepLaw, GaussianStribeckLaw, SwitchLaw
from model.reference import (
    SDOF_CASE_A_FRICTION,
    SDOF_CASE_A_SWITCH,
    THESIS_3DOF_FRICTION,
    SdofParameters,
    ThreeDofParameters,
    sdof_system,
    three_dof_system,
    with_overrides,
)
from model.solve import simulate_regularized, simulate_switch
from signals.stickslip import analyze_relative_velocity
from calib.tasks.reference_names import LAWS, MODEL_NAMES, UNITS  # noqa: F401  (LAWS, UNITS: re-exported)
from core.errors import InputError

MODELS = dict(zip(MODEL_NAMES, ((SdofParameters, sdof_system), (ThreeDofParameters, three_dof_system))))
# dof whose displacement is the phase plot's abscissa: the slider (SDOF), the brake m3 (3-DOF, Fig. 2.7)
PHASE_DOF = {"sdof": 0, "3dof": 2}
SWITCH_STICK_TOLERANCE = 1e-9   # m/s: the switch model's stick is exact (v_rel = 0); any tiny band finds it


def law_for(model: str, friction: str):
    """The friction law a ``--friction`` choice (:data:`LAWS`) means for ``model``."""
    if friction == "regularized":
        return SDOF_CASE_A_FRICTION if model == "sdof" else THESIS_3DOF_FRICTION
    if friction == "switch":
        # SDOF: Case A's 0.5 -> 0.4 (section 2.2.1); 3-DOF: the code's mag = 0.402 and fr = 1.25 read as
        # mu_k = mag, mu_s = fr * mag (the regularized curve itself only peaks at 1.187 * mag)
        return SDOF_CASE_A_SWITCH if model == "sdof" else SwitchLaw(mu_s=THESIS_3DOF_FRICTION.fr * THESIS_3DOF_FRICTION.mag,
                                                                    mu_k=THESIS_3DOF_FRICTION.mag)
    return GaussianStribeckLaw() if friction == "stribeck" else AdamsStepLaw()


def reference_parameters(model: str, overrides: dict):
    """The model's thesis parameters with ``overrides`` ({name: SI value}) applied."""
    return with_overrides(MODELS[model][0](), overrides)


@dataclass(frozen=True)
class ReferenceRun:
    """One integration of a reference model: its inputs, the trajectory (solver, wall time, events)
    and the stick-slip analysis of the relative velocity (``stick_slip``); ``phase_coordinate`` is the
    dof whose displacement the analysis and the phase plot use; ``plots``: PNG paths written."""

    model: str
    law: object
    parameters: object
    duration_s: float
    trajectory: object
    stick_tolerance_m_per_s: float
    stick_slip: object
    phase_coordinate: str
    plots: tuple = ()

    def to_dict(self) -> dict:
        """The ``calib reference --json`` document (SI values)."""
        tr = self.trajectory
        return {"model": self.model, "friction_law": type(self.law).__name__,
                "friction_parameters": {f.name: getattr(self.law, f.name) for f in fields(self.law)},
                "parameters_si": {f.name: getattr(self.parameters, f.name) for f in fields(self.parameters)},
                "units_si": {f.name: UNITS.get(f.name, "") for f in fields(self.parameters)},
                "duration_s": self.duration_s, "solver": tr.solver, "wall_time_s": tr.wall_time_s,
                "rhs_evaluations": tr.n_rhs, "stick_tolerance_m_per_s": self.stick_tolerance_m_per_s,
                "transitions": [{"time_s": t, "kind": kind} for t, kind in tr.events],
                "stick_slip": self.stick_slip.summary(), "plots": list(self.plots)}


def _rates():
    from calib.common.limits import Rate

    # per simulated second, measured on the 2-core reference machine (slowest law of each model):
    # SDOF 25000 samples of 41 B, 0.28 s (switch law); 3-DOF 100000 samples of 73 B, 4.6 s (switch law)
    return {"sdof": Rate(25_000, 41, 0.3), "3dof": Rate(100_000, 73, 5.0)}


RATES = _rates()


def run_reference(model: str, friction: str, overrides: dict, duration: float, stick_tolerance: float | None = None,
                  plot_dir=None) -> ReferenceRun:
    """Integrate reference model ``model`` for ``duration`` s and analyse its stick-slip.

    Parameters
    ----------
    model : a key of :data:`MODELS`
    friction : one of :data:`LAWS` (see :func:`law_for`)
    overrides : {parameter name: SI value}
    duration : s
    stick_tolerance : m/s, |v_rel| below which a smooth law counts as stick (the switch law's stick is
        exact: :data:`SWITCH_STICK_TOLERANCE`)
    plot_dir : write time histories, phase plot, friction curve and eigenvalue map there
    """
    from calib.common.limits import check_duration

    if not duration > 0:
        raise InputError("--duration", "must be > 0 s", duration, 'give a positive duration, e.g. "2 s"')
    check_duration("--duration", duration, RATES[model], f"the {model} model")
    params = reference_parameters(model, overrides)
    law = law_for(model, friction)
    system = MODELS[model][1](params)
    if isinstance(law, SwitchLaw):
        trajectory = simulate_switch(system, law, duration)
        tolerance = SWITCH_STICK_TOLERANCE
    else:
        trajectory = simulate_regularized(system, law, duration)
        tolerance = stick_tolerance
    dof = PHASE_DOF[model]
    result = analyze_relative_velocity(trajectory.t, trajectory.v_rel, tolerance, position=trajectory.x[:, dof])
    plots = ()
    if plot_dir:
        from calib.plots.reference import plot_reference_run

        plots = tuple(str(p) for p in plot_reference_run(Path(plot_dir), model, system, law, trajectory, dof))
    return ReferenceRun(model, law, params, duration, trajectory, tolerance, result, system.dof_names[dof], plots)
