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
                      at: str = "nominal", storage: str | None = None, workers: int = 1) -> StudySensitivity:
    """Sensitivity of ``spec.problem`` (a :class:`~calib.study_spec.StudySpec`) by ``method``.

    Parameters
    ----------
    method : ``local``, ``morris`` or ``sobol``
    samples : Morris trajectories (default 20) / Sobol base samples (default
        :data:`calib.sensitivity.sobol.DEFAULT_N_BASE`)
    seed : sampling seed (morris, sobol)
    at : local method: ``"nominal"`` or the name of a stored study (its best trial), which must free
        the same parameters
    storage : URL of the storage holding ``at``
    workers : processes evaluating the Morris / Sobol samples
    """
    if method == "local":
        x, where = None, "nominal"
        if at != "nominal":
            from calib.stored import stored_optimum

            opt = stored_optimum(at, storage)
            if opt.spec.problem.space.paths != spec.problem.space.paths:
                raise InputError(f"--at {at}", "the stored study must free the same parameters",
                                 list(opt.spec.problem.space.paths), "use the study's own file")
            x, where = spec.problem.space.as_vector(opt.values), f"best trial of {at}"
        res = local.analyze(spec.problem, x, at=where)
        return StudySensitivity(spec.path, method, res, where, check_claims(spec.problem, res.values))
    if method == "morris":
        return StudySensitivity(spec.path, method, morris.analyze(spec.problem, samples or 20, seed=seed,
                                                                  workers=workers))
    return StudySensitivity(spec.path, method, sobol.analyze(spec.problem, samples or sobol.DEFAULT_N_BASE, seed=seed,
                                                             workers=workers))
