"""Sobol indices (SALib, Saltelli sampling) of every target feature over the study's bounds.

``S1`` first-order and ``ST`` total indices, (n_targets, n_p), with SALib's bootstrap 95 % confidence
half-widths ``S1_conf``, ``ST_conf``; ``n_base`` base samples give ``n_base * (n_p + 2)`` evaluations.
Sampled in internal coordinates (uniform in ln p on a log scale). A failed evaluation (a lost mode,
mu_d > mu_s) drops its whole Saltelli block (A, the n_p A_B^(i), B: the estimators need all of them),
so the indices describe the features where they exist; ``n_blocks_used`` says how many were left.
(Filling failures with the column median, as before, gave the static friction coefficient, which
is mu_s alone, a total index of 0.22 on a bushing, where 15-22 % of the main study's rows failed.)

Convergence, from the same run: Saltelli samples are nested (the first ``N (n_p + 2)`` rows of a
``2N`` sample are the ``N`` sample), so ``ST_half`` are the total indices of the first half and
``convergence`` the largest change ``|ST - ST_half|`` per target: what doubling the sample did.

Default ``n_base`` (DEFAULT_N_BASE): chosen on the main rig study (16 parameters, four targets,
limit-cycle f_ss, ~1 s per evaluation) so that ``calib sensitivity --method sobol`` takes <= 5 min on 2
cores; what that sample resolves there is measured in docs/rig_simulation.md ("Sobol indices").
The failures are listed with their reasons (``failures``).
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
from SALib.analyze import sobol as sobol_analyze
from SALib.sample import sobol as sobol_sample

from calib.sensitivity._sampling import failure_summary, feature_matrix, salib_problem

DEFAULT_N_BASE = 16


@dataclass(frozen=True)
class SobolResult:
    """paths (n_p,), targets (n_t,); S1, ST, S1_conf, ST_conf (n_t, n_p); ST_half (n_t, n_p) the
    first half's totals; convergence (n_t,) max |ST - ST_half|; wall_s the run's wall time;
    n_blocks_used the base samples whose block had no failed evaluation."""

    paths: tuple
    targets: tuple
    S1: np.ndarray
    ST: np.ndarray
    n_evaluations: int
    n_failed: int
    S1_conf: np.ndarray | None = None
    ST_conf: np.ndarray | None = None
    ST_half: np.ndarray | None = None
    n_base: int = 0
    wall_s: float = 0.0
    n_blocks_used: int = 0
    failures: tuple = ()

    @property
    def convergence(self) -> np.ndarray:
        if self.ST_half is None:
            return np.full(len(self.targets), np.nan)
        return np.max(np.abs(self.ST - self.ST_half), axis=1)

    def to_dict(self) -> dict:
        out = {"method": "sobol", "parameters": list(self.paths), "targets": list(self.targets),
               "S1": self.S1.tolist(), "ST": self.ST.tolist(), "n_evaluations": self.n_evaluations,
               "n_failed": self.n_failed, "n_base": self.n_base, "n_blocks_used": self.n_blocks_used,
               "wall_s": self.wall_s, "failures": list(self.failures)}
        if self.ST_conf is not None:
            out.update({"S1_conf95": self.S1_conf.tolist(), "ST_conf95": self.ST_conf.tolist(),
                        "ST_first_half": self.ST_half.tolist(), "max_change_on_doubling": self.convergence.tolist()})
        return out


def complete_blocks(Y: np.ndarray, n_p: int) -> np.ndarray:
    """Y (n_samples, n_targets) without the Saltelli blocks (n_p + 2 rows: A, the n_p A_B^(i), B) that hold
    a failed evaluation (NaN)."""
    blocks = Y.reshape(-1, n_p + 2, Y.shape[1])
    keep = ~np.isnan(blocks).any(axis=(1, 2))
    return blocks[keep].reshape(-1, Y.shape[1])


def indices(sp: dict, Y: np.ndarray, seed: int) -> tuple[np.ndarray, ...]:
    """(S1, ST, S1_conf, ST_conf), each (n_targets, n_p), of a feature matrix Y (n_samples, n_targets)
    from its complete blocks (:func:`complete_blocks`; NaN indices if none)."""
    n_p = sp["num_vars"]
    Y = complete_blocks(Y, n_p)
    if len(Y) == 0:
        nan = np.full((Y.shape[1], n_p), np.nan)
        return nan, nan, nan, nan
    out = [[], [], [], []]
    with warnings.catch_warnings():   # SALib warns on a sample size that is not a power of 2
        warnings.simplefilter("ignore")
        for i in range(Y.shape[1]):
            res = sobol_analyze.analyze(sp, Y[:, i], calc_second_order=False, seed=seed)
            for k, key in enumerate(("S1", "ST", "S1_conf", "ST_conf")):
                out[k].append(res[key])
    return tuple(np.array(o) for o in out)


def analyze(problem, n_base: int = DEFAULT_N_BASE, seed: int = 0, workers: int = 1, progress=None,
            scheduler: str | None = None, source=None) -> SobolResult:
    """Sobol indices with ``n_base`` base samples (module docstring); ``workers`` local processes or a
    dask ``scheduler`` evaluate (``source``: the study's texts, :func:`calib.sensitivity._sampling.feature_matrix`),
    ``progress`` (:class:`calib.common.progress.Progress`) is told of every evaluation."""
    start = time.perf_counter()
    sp = salib_problem(problem)
    X = sobol_sample.sample(sp, n_base, calc_second_order=False, seed=seed)
    Y, failures = feature_matrix(problem, X, progress, f"Sobol, {n_base} base samples", workers, scheduler, source)
    S1, ST, S1c, STc = indices(sp, Y, seed)
    half = indices(sp, Y[: len(Y) // 2], seed)[1] if n_base >= 4 else None
    used = len(complete_blocks(Y, len(problem.space))) // (len(problem.space) + 2)
    return SobolResult(problem.space.paths, problem.targets.names, S1, ST, len(X), len(failures), S1c, STc, half,
                       n_base, time.perf_counter() - start, used, tuple(failure_summary(failures)))
