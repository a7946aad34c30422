"""Linear stability of the thesis's reference models about sliding (``calib stability``).

:func:`stability_of_reference` gives the eigenvalues of a model linearized about sliding at
``v_rel0`` (eq. 2.9), the negative-damping criterion of eq. (2.5) for the SDOF, optionally a
bifurcation sweep of any parameter (Figs. 2.8, 2.9) and the parametric study of Fig. 2.7, and writes
their plots.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from calib.tasks.reference_run import MODELS, UNITS, law_for, reference_parameters
from model.reference import with_overrides


@dataclass(frozen=True)
class Sweep:
    """A bifurcation sweep: ``parameter`` (a parameter name of the model), ``values`` (n,) SI."""

    parameter: str
    values: np.ndarray


@dataclass(frozen=True)
class FactorStudy:
    """The Fig. 2.7 study: ``parameter`` scaled by each of ``factors``, each run for ``t_end`` s."""

    parameter: str
    factors: tuple
    t_end: float


@dataclass(frozen=True)
class StabilityReport:
    """modes : :class:`~model.stability.linear.QuadraticModes` about sliding; criterion : eq. (2.5)
    (SDOF only, else None); sweep : :class:`~model.stability.bifurcation.BifurcationMap` or None;
    study : :class:`~model.stability.study.ParametricStudy` or None; plots : PNG paths written."""

    model: str
    law: object
    v_rel0: float
    parameters: object
    modes: object
    criterion: object | None
    sweep: object | None
    study: object | None
    plots: tuple = ()

    def eigenvalue_rows(self) -> list[dict]:
        """One JSON-ready row per eigenvalue (None for the parts of an infinite one)."""
        m = self.modes
        return [{"real_part_per_s": None if m.infinite[j] else float(lam.real),
                 "imag_part_rad_per_s": None if m.infinite[j] else float(lam.imag),
                 "frequency_hz": float(m.frequency_hz[j]),
                 "damping_ratio": None if math.isnan(m.damping_ratio[j]) else float(m.damping_ratio[j]),
                 "rigid_body": bool(m.rigid_body[j]), "infinite": bool(m.infinite[j])}
                for j, lam in enumerate(m.eigenvalues)]

    def to_dict(self) -> dict:
        """The ``calib stability --json`` document (SI values)."""
        crit, bmap = self.criterion, self.sweep
        return {"model": self.model, "friction_law": type(self.law).__name__, "v_rel0_m_per_s": self.v_rel0,
                "parameters_si": {f.name: getattr(self.parameters, f.name) for f in fields(self.parameters)},
                "units_si": {f.name: UNITS.get(f.name, "") for f in fields(self.parameters)},
                "eigenvalues": self.eigenvalue_rows(), "max_real_part_per_s": self.modes.max_real_part,
                "n_unstable": self.modes.n_unstable,
                "negative_damping_criterion": None if crit is None else {
                    "gamma_n_s_per_m": crit.gamma, "friction_damping_n_s_per_m": crit.friction_damping,
                    "effective_damping_n_s_per_m": crit.effective_damping, "unstable": crit.unstable,
                    "marginal": crit.marginal},
                "sweep": None if bmap is None else {
                    "parameter": bmap.parameter_name, "values": bmap.parameter_values,
                    "crossings": [{"parameter_value": c.parameter, "frequency_hz": c.frequency_hz,
                                   "kind": c.kind, "direction": c.direction} for c in bmap.crossings]},
                "study": None if self.study is None else self.study.summary(), "plots": list(self.plots)}


def stability_of_reference(model: str, friction: str, overrides: dict, v_rel0: float, *, sweep: Sweep | None = None,
                           study: FactorStudy | None = None, plot_dir=None) -> StabilityReport:
    """Stability of reference model ``model`` (a key of :data:`calib.tasks.reference_run.MODELS`) about sliding.

    Parameters
    ----------
    friction : a ``--friction`` choice (:func:`calib.tasks.reference_run.law_for`)
    overrides : {parameter name: SI value}
    v_rel0 : m/s, sliding speed of the linearization
    sweep, study : optional bifurcation sweep and Fig. 2.7 study
    plot_dir : write the eigenvalue, bifurcation and study plots there
    """
    from model.stability import negative_damping_criterion, sliding_eigenvalues

    params = reference_parameters(model, overrides)
    law = law_for(model, friction)
    builder = MODELS[model][1]
    system = builder(params)
    modes = sliding_eigenvalues(system, law, v_rel0)
    criterion = None
    if model == "sdof":
        criterion = negative_damping_criterion(float(system.C[0, 0]), law, v_rel0, system.normal_force)
    plots = Path(plot_dir) if plot_dir else None
    written = []
    if plots:
        from model.stability.plots import plot_modes_complex_plane
        plot_modes_complex_plane(modes, plots / f"{model}_eigenvalues.png", title=f"{model} about sliding at {v_rel0:g} m/s")
        written.append(str(plots / f"{model}_eigenvalues.png"))
    bmap = None
    if sweep is not None:
        from model.stability import bifurcation_map

        key = sweep.parameter
        build = lambda value: builder(with_overrides(params, {key: value}))  # noqa: E731
        bmap = bifurcation_map(build, law, sweep.values, v_rel0, parameter_name=f"{key} ({UNITS[key]})")
        if plots:
            from model.stability.plots import plot_complex_plane, plot_eigenvalue_map
            for name, fn in (("eigenvalue_map", plot_eigenvalue_map), ("complex_plane", plot_complex_plane)):
                fn(bmap, plots / f"{model}_{name}.png")
                written.append(str(plots / f"{model}_{name}.png"))
    result = None
    if study is not None:
        from model.stability.study import parametric_study
        result = parametric_study(params, study.parameter, list(study.factors), law, study.t_end, v_rel0=v_rel0)
        if plots:
            from model.stability.plots import plot_parametric_study
            plot_parametric_study(result, plots / f"{model}_study_{result.parameter}.png")
            written.append(str(plots / f"{model}_study_{result.parameter}.png"))
    return StabilityReport(model, law, v_rel0, params, modes, criterion, bmap, result, tuple(written))
