"""Sobol indices (SALib, Saltelli sampling) of every target feature over the study's bounds.

``S1`` first-order and ``ST`` total indices, (n_targets, n_p); ``n_base`` base samples give
``n_base * (2 n_p + 2)`` evaluations. Sampled in internal coordinates (uniform in ln p on a log scale).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

from calib.sensitivity._sampling import feature_matrix, salib_problem


@dataclass(frozen=True)
class SobolResult:
    paths: tuple
    targets: tuple
    S1: np.ndarray
    ST: np.ndarray
    n_evaluations: int
    n_failed: int

    def to_dict(self) -> dict:
        return {"method": "sobol", "parameters": list(self.paths), "targets": list(self.targets),
                "S1": self.S1.tolist(), "ST": self.ST.tolist(), "n_evaluations": self.n_evaluations,
                "n_failed": self.n_failed}


def analyze(problem, n_base: int = 256, seed: int = 0) -> SobolResult:
    sp = salib_problem(problem)
    X = sobol_sample.sample(sp, n_base, calc_second_order=False, seed=seed)
    Y, failed = feature_matrix(problem, X)
    s1, st = [], []
    for i in range(Y.shape[1]):
        res = sobol_analyze.analyze(sp, Y[:, i], calc_second_order=False, seed=seed)
        s1.append(res["S1"])
        st.append(res["ST"])
    return SobolResult(problem.space.paths, problem.targets.names, np.array(s1), np.array(st), len(X), failed)
