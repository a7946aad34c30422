"""Sobol indices (SALib, Saltelli sampling) of every target feature over the study's bounds.

``S1`` first-order and ``ST`` total indices, (n_targets, n_p); ``n_base`` base samples give
``n_base * (2 n_p + 2)`` evaluations. Sampled in internal coordinates (uniform in ln p on a log scale).
Saltelli's estimator needs every row of its design, so a failed evaluation is imputed with the median
of that feature over the successful samples; the result says so (``missing``) and lists the failures
with their reasons.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

from calib.sensitivity._sampling import failure_summary, feature_matrix, salib_problem


@dataclass(frozen=True)
class SobolResult:
    paths: tuple
    targets: tuple
    S1: np.ndarray
    ST: np.ndarray
    n_evaluations: int
    n_failed: int
    failures: tuple = ()
    missing: str = ""

    def to_dict(self) -> dict:
        return {"method": "sobol", "parameters": list(self.paths), "targets": list(self.targets),
                "S1": self.S1.tolist(), "ST": self.ST.tolist(), "n_evaluations": self.n_evaluations,
                "n_failed": self.n_failed, "failures": list(self.failures), "missing_evaluations": self.missing}


def analyze(problem, n_base: int = 256, seed: int = 0, progress=None) -> SobolResult:
    sp = salib_problem(problem)
    X = sobol_sample.sample(sp, n_base, calc_second_order=False, seed=seed)
    Y, failures = feature_matrix(problem, X, progress, f"Sobol, {n_base} base samples")
    missing = ""
    if failures:
        Y = np.where(np.isnan(Y), np.nanmedian(Y, axis=0), Y)
        missing = (f"{len(failures)} of {len(X)} failed evaluations imputed with the median of the successful "
                   "samples (Saltelli's estimator needs every row); indices involving them are biased toward 0")
    s1, st = [], []
    for i in range(Y.shape[1]):
        res = sobol_analyze.analyze(sp, Y[:, i], calc_second_order=False, seed=seed)
        s1.append(res["S1"])
        st.append(res["ST"])
    return SobolResult(problem.space.paths, problem.targets.names, np.array(s1), np.array(st), len(X), len(failures),
                       tuple(failure_summary(failures)), missing)
