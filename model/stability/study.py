"""Parametric study of thesis Fig. 2.7: phase plots and stick-slip over a scaled model parameter.

The thesis scales the 3-DOF's suspension stiffness and damping (``k2``, ``c2`` in Fig. 2.5; ``k3``,
``c3`` in Appendix B's code, both accepted) by 1, 2, 4, ... and plots the brake displacement ``x3``
against the relative velocity. Each case here is simulated in full (by default with
:func:`model.solve.regularized.simulate_regularized`, or the event-driven solver for a
:class:`~model.friction.SwitchLaw`) and summarized by :mod:`signals.stickslip`.

As printed, the 3-DOF's drive force (4310 N) exceeds the peak friction (about 3435 N): after a few
slips during the 0.25 s ramp the disc runs away, so there is no sustained stick-slip to summarize
for any of the thesis's factors (measured: no stick after 0.19 s for k3 and c3 times 1, 2, 4, 8). The
study then says "no sustained stick-slip" and gives no frequency; Fig. 2.7's limit cycles cannot be
reproduced from the printed parameters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Callable

import numpy as np

from core.errors import EvaluationFailure, InputError
from signals.stickslip import analyze_relative_velocity
from model.reference.models import ALIASES, SdofParameters, ThreeDofParameters, sdof_system, three_dof_system, \
    with_overrides

__all__ = ["StudyCase", "ParametricStudy", "parametric_study"]

_BUILDERS = {SdofParameters: sdof_system, ThreeDofParameters: three_dof_system}


@dataclass(frozen=True)
class StudyCase:
    """One scaled case of the study.

    factor - ; value: the parameter's SI value; t : (n,) s; phase_position : (n,) m (``phase_dof``);
    v_rel : (n,) m/s; stick : (n,) bool; n_stick_onsets_after_transient: stick onsets (solver events)
    at or after the transient; sustained: True/False from the stick-slip analysis, None when the
    solver could not deliver the case (its reason is the verdict); verdict: one sentence; stickslip: the
    ``signals.stickslip.StickSlipResult`` or None; max_real_part 1/s and unstable_eigenvalues
    (m,) complex rad/s (those with Re > 0 and Im >= 0, rigid-body modes left out) of the linearization
    at ``v_rel0`` (nan / empty when not asked for).
    """

    factor: float
    value: float
    t: np.ndarray
    phase_position: np.ndarray
    v_rel: np.ndarray
    stick: np.ndarray
    n_stick_onsets_after_transient: int
    sustained: bool | None
    verdict: str
    stickslip: object | None
    max_real_part: float
    unstable_eigenvalues: np.ndarray
    solver: str


@dataclass(frozen=True)
class ParametricStudy:
    """Cases of :func:`parametric_study`, in the order of ``factors``."""

    parameter: str
    base_value: float
    phase_dof: str
    transient_s: float
    t_end_s: float
    cases: tuple[StudyCase, ...]
    analysis: str  # the analysis that summarized each case ("signals.stickslip")

    def summary(self) -> dict:
        """JSON-ready dictionary (SI values; arrays left out)."""
        return {
            "parameter": self.parameter, "base_value": self.base_value, "phase_dof": self.phase_dof,
            "transient_s": self.transient_s, "t_end_s": self.t_end_s, "analysis": self.analysis,
            "cases": [{
                "factor": c.factor, "value": c.value, "sustained_stick_slip": c.sustained, "verdict": c.verdict,
                "n_stick_onsets_after_transient": c.n_stick_onsets_after_transient,
                "frequency_hz": getattr(c.stickslip, "frequency_hz", None) if c.sustained else None,
                "stickslip": c.stickslip.summary() if c.stickslip is not None else None,
                "linear_max_real_part_per_s": None if math.isnan(c.max_real_part) else c.max_real_part,
                "linear_unstable_modes": [{"real_part_per_s": float(e.real), "frequency_hz": float(e.imag / (2 * np.pi))}
                                          for e in c.unstable_eigenvalues], "solver": c.solver,
            } for c in self.cases],
        }


def _default_solver(law) -> Callable:
    if hasattr(law, "mu_set"):
        from model.solve.event_driven import simulate_switch
        return simulate_switch
    from model.solve.regularized import simulate_regularized
    return simulate_regularized


def parametric_study(base_params, name: str, factors, law, t_end: float, solver: Callable | None = None, *,
                     phase_dof: str | None = None, transient: float | None = None, n_samples: int = 20001,
                     stick_tolerance: float = 1e-3, v_rel0: float | None = None) -> ParametricStudy:
    """Simulate the reference model with ``name`` scaled by each factor (thesis Fig. 2.7).

    Parameters
    ----------
    base_params : SdofParameters or ThreeDofParameters
    name : str
        Parameter to scale, as printed (``"k2"``/``"c2"`` or the code's ``"k3"``/``"c3"``, or any field).
    factors : sequence of float
        Scale factors, > 0 (the thesis: 1, 2, 4).
    law
        Friction law; the default solver follows it (event-driven for a SwitchLaw, else regularized).
    t_end : float
        Duration of each run, s.
    solver : callable, optional
        ``solver(system, law, t_end, t_eval=...) -> Trajectory``.
    phase_dof : str, optional
        Coordinate for the phase plot (default: the last one, ``x3`` of the 3-DOF, ``x`` of the SDOF).
    transient : float, optional
        s; stick-slip is judged after it. Default ``0.3 * t_end`` (for the 1 s 3-DOF run: after the
        0.25 s ramp, the window the Octave reference README uses).
    n_samples : int
        Output samples per run.
    stick_tolerance : float
        m/s, ``|v_rel|`` below which the contact counts as stuck (the Octave scripts use 1 mm/s).
    v_rel0 : float, optional
        m/s; when given, each case is also linearized about sliding at ``v_rel0``.
    """
    builder = _BUILDERS.get(type(base_params))
    if builder is None:
        raise InputError("base_params", "must be SdofParameters or ThreeDofParameters", type(base_params).__name__,
                         "pass one of the reference models' parameter sets")
    key = ALIASES.get(name, name) if isinstance(base_params, ThreeDofParameters) else name
    known = {f.name for f in fields(base_params)}
    if key not in known:
        raise InputError(f"parameter '{name}'", f"must be one of {sorted(known)}", name, "use a parameter of the model")
    factors = [float(f) for f in factors]
    if not factors or not all(f > 0 and math.isfinite(f) for f in factors):
        raise InputError("factors", "must be finite numbers > 0", factors, "use e.g. 1, 2, 4")
    if not (t_end > 0 and math.isfinite(t_end)):
        raise InputError("t_end", "must be a finite duration > 0 s", t_end, "give e.g. 1.0")
    transient = 0.3 * t_end if transient is None else float(transient)
    if not 0 <= transient < t_end:
        raise InputError("transient", f"must be in [0, t_end = {t_end}) s", transient, "give a shorter transient")
    solve = solver or _default_solver(law)
    base_value = float(getattr(base_params, key))
    t_eval = np.linspace(0.0, t_end, int(n_samples))
    cases = []
    for factor in factors:
        params = with_overrides(base_params, {key: factor * base_value})
        system = builder(params)
        dof = phase_dof or system.dof_names[-1]
        if dof not in system.dof_names:
            raise InputError("phase_dof", f"must be one of {list(system.dof_names)}", dof, "name a coordinate")
        try:
            traj = solve(system, law, t_end, t_eval=t_eval)
        except EvaluationFailure as exc:   # one case the solver cannot deliver is a result, not the study's end
            cases.append(_failed_case(factor, factor * base_value, t_eval, exc.reason))
            continue
        cases.append(_case(factor, factor * base_value, traj, system, law, dof, transient, stick_tolerance, v_rel0))
    return ParametricStudy(parameter=key, base_value=base_value, phase_dof=phase_dof or system.dof_names[-1],
                           transient_s=transient, t_end_s=float(t_end), cases=tuple(cases),
                           analysis="signals.stickslip")


def _failed_case(factor, value, t_eval, reason: str) -> StudyCase:
    empty = np.full(t_eval.size, np.nan)
    return StudyCase(factor=factor, value=value, t=t_eval, phase_position=empty, v_rel=empty,
                     stick=np.zeros(t_eval.size, bool), n_stick_onsets_after_transient=0, sustained=None,
                     verdict=f"solver failed: {reason}", stickslip=None, max_real_part=math.nan,
                     unstable_eigenvalues=np.array([], dtype=complex), solver="failed")


def _case(factor, value, traj, system, law, dof, transient, stick_tolerance, v_rel0) -> StudyCase:
    position = traj.x[:, system.dof_names.index(dof)]
    onsets = sum(1 for t, kind in traj.events if kind == "stick" and t >= transient)
    result = analyze_relative_velocity(traj.t, traj.v_rel, stick_tolerance, position=position, transient=transient)
    sustained = bool(result.has_stick_slip)
    verdict = (f"stick-slip at {result.frequency_hz:.4g} Hz over {result.n_cycles} cycles" if sustained
               else result.reason if result.reason.startswith("no sustained stick-slip")
               else f"no sustained stick-slip: {result.reason}")
    max_re, unstable = math.nan, np.array([], dtype=complex)
    if v_rel0 is not None:
        from model.stability import sliding_eigenvalues
        modes = sliding_eigenvalues(system, law, v_rel0)
        keep = ~modes.infinite & ~modes.rigid_body
        max_re = modes.max_real_part
        pick = keep & (modes.eigenvalues.real > 0) & (modes.eigenvalues.imag >= 0)
        unstable = modes.eigenvalues[pick]
    return StudyCase(factor=factor, value=value, t=traj.t, phase_position=position, v_rel=traj.v_rel,
                     stick=traj.stick, n_stick_onsets_after_transient=onsets, sustained=sustained, verdict=verdict,
                     stickslip=result, max_real_part=max_re, unstable_eigenvalues=unstable, solver=traj.solver)
