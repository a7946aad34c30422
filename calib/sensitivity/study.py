"""Sensitivity of a study's problem, as ``calib sensitivity STUDY.toml`` asks for it.

:func:`study_sensitivity` runs one method (``local`` at nominal or at a stored study's optimum,
``morris``, ``sobol``); the local method also checks the model's claims at that point
(:func:`calib.sensitivity.statements.check_claims`).
"""
from __future__ import annotations

from dataclasses import dataclass

from calib.sensitivity import local, morris, sobol
from calib.sensitivity.statements import check_claims
from core.errors import InputError


@dataclass(frozen=True)
class StudySensitivity:
    """``result``: the method's result (:class:`~calib.sensitivity.local.LocalResult`, MorrisResult or
    SobolResult); ``at``: where the local method was evaluated; ``claims``: the model's claims
    checked there (local only, else None)."""

    study_file: str
    method: str
    result: object
    at: str | None = None
    claims: list | None = None

    def to_dict(self) -> dict:
        """The ``calib sensitivity --json`` document."""
        doc = {"study_file": self.study_file, **self.result.to_dict()}
        if self.claims is not None:
            doc["claims"] = self.claims
        return doc


def study_sensitivity(spec, method: str = "local", *, samples: int | None = None, seed: int = 0,
                      at: str = "nominal", storage: str | None = None, parameters: str | None = None,
                      progress=None, workers: int = 1, scheduler: str | None = None) -> StudySensitivity:
    """Sensitivity of ``spec.problem`` (a :class:`~calib.study.spec.StudySpec`) by ``method``.

    Parameters
    ----------
    method : ``local``, ``morris`` or ``sobol``
    samples : Morris trajectories (default 20) / Sobol base samples (default
        :data:`calib.sensitivity.sobol.DEFAULT_N_BASE`)
    seed : sampling seed (morris, sobol)
    at : local method: ``"nominal"`` or the name of a stored study (its best trial), which must free
        the same parameters
    storage : URL of the storage holding ``at``
    parameters : local method: a parameter-set file or stored study to evaluate at instead (free paths
        it lacks stay nominal; it may not change a fixed parameter)
    progress : a :class:`calib.common.progress.Progress` told of every evaluation
    workers : local processes evaluating the Morris / Sobol samples
    scheduler : a dask scheduler address to evaluate them on instead (None: ``$CALIB_SCHEDULER``, else
        local; :mod:`calib.common.executor`): its workers rebuild the problem from the study's texts
        (:class:`calib.study.spec.StudyTexts`); the result does not depend on where it ran
    """
    if method == "local":
        x, where = None, "nominal"
        if parameters is not None:
            x, where = _point(spec, parameters, storage), f"parameter set {parameters}"
        elif at != "nominal":
            from calib.study.stored import stored_optimum

            opt = stored_optimum(at, storage)
            if opt.spec.problem.space.paths != spec.problem.space.paths:
                raise InputError(f"--at {at}", "the stored study must free the same parameters",
                                 list(opt.spec.problem.space.paths), "use the study's own file")
            x, where = spec.problem.space.as_vector(opt.values), f"best trial of {at}"
        res = local.analyze(spec.problem, x, at=where, progress=progress)
        return StudySensitivity(spec.path, method, res, where, check_claims(spec.problem, res.values))
    if parameters is not None:
        raise InputError("--parameters", "applies to the local method (Morris and Sobol sample the whole box)",
                         parameters, "drop --parameters or use --method local")
    from calib.common.executor import scheduler_address
    from calib.study.spec import study_texts

    remote = {"scheduler": scheduler, "source": study_texts(spec) if scheduler_address(scheduler) else None}
    if method == "morris":
        return StudySensitivity(spec.path, method, morris.analyze(spec.problem, samples or 20, seed=seed,
                                                                  progress=progress, workers=workers, **remote))
    return StudySensitivity(spec.path, method, sobol.analyze(spec.problem, samples or sobol.DEFAULT_N_BASE, seed=seed,
                                                             progress=progress, workers=workers, **remote))


def _point(spec, ref: str, storage):
    """Internal vector of the study's free parameters at the parameter set ``ref``."""
    from calib.study.compare import model_unit
    from calib.study.stored import resolve_parameter_set

    problem = spec.problem
    space = problem.space
    pset = resolve_parameter_set(ref, model_unit(problem.model), storage)
    nominal = {**problem.model.parameters.nominal(), **space.nominal()}
    values = {p: pset.values.get(p, nominal[p]) for p in space.paths}
    expanded = space.expand(values)
    changed = [p for p, v in pset.values.items() if p not in space.paths
               and abs(v - expanded.get(p, nominal[p])) > 1e-9 * max(abs(v), 1e-300)]
    if changed:
        raise InputError(f"--parameters {ref}", "may change only the study's free parameters (and their ties)", changed,
                         "free them in the study file, or compare the sets with 'calib compare'")
    for p in space.parameters:
        if not p.lower <= values[p.path] <= p.upper:
            raise InputError(f"--parameters {ref}", f"{p.path} must lie within the study's bounds "
                             f"[{p.lower:g}, {p.upper:g}] {p.unit}", values[p.path], "widen the bounds in the study file")
    return space.as_vector(values)
