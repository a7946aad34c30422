"""Model-to-model anchor: fit estimated quantities so modes A/B match the thesis's ADAMS model.

Targets (Table 6.1 with the Table 6.2 bushings): mode 17 = ODS mode A, 31.07 Hz (translational);
mode 19 = ODS mode B, 49.36 Hz (rotational). Only quantities the thesis does NOT give (masses,
inertias, beam-idealisation stiffness of the rig file's estimates) are fitted; the bushing tables
stay as printed. Modes are followed by MAC from the starting model (threshold 0.6), so the fit never
silently swaps to another mode. Residuals are log frequency ratios plus a weak pull (``prior``)
towards the file's estimates so that the change is spread over the parameters, not piled on one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from core.errors import EvaluationFailure
from model.rig.compile import compile_rig
from model.rig.modes import modes, track
from model.rig.spec.params import get_parameter

THESIS_TARGETS_HZ = {"A": 31.07, "B": 49.36}   # Table 6.1, modes 17 and 19


@dataclass(frozen=True)
class AnchorFit:
    """values: fitted SI values by path; start: the file's values; frequencies_hz: fitted A/B;
    start_frequencies_hz: before the fit; macs: MAC of the fitted A/B against the start shapes."""
    values: dict
    start: dict
    frequencies_hz: dict
    start_frequencies_hz: dict
    macs: dict
    n_evaluations: int
    success: bool
    message: str


def anchor_frequencies(spec, overrides: dict, references: dict | None = None, threshold: float = 0.6):
    """Stick-state A/B frequencies (Hz) and the modes; A/B found by MAC against ``references`` if given."""
    r = modes(compile_rig(spec, overrides))
    if references is None:
        return {k: r.labelled(k).frequency_hz for k in ("A", "B")}, {k: r.labelled(k) for k in ("A", "B")}, {}
    out, found, macs = {}, {}, {}
    for k, shape in references.items():
        t = track(r, shape, threshold)
        out[k], found[k], macs[k] = t.mode.frequency_hz, t.mode, t.mac
    return out, found, macs


def fit_anchor(spec, paths: list[str], lower: list[float], upper: list[float], targets: dict | None = None,
               prior: float = 0.05, max_nfev: int = 60, jac: str = "3-point") -> AnchorFit:
    """Fit ``paths`` (bounded by ``lower``/``upper``, SI) so the stick modes A/B hit ``targets`` (Hz)."""
    targets = THESIS_TARGETS_HZ if targets is None else targets
    start = {p: get_parameter(spec, p)[0] for p in paths}
    f0, m0, _ = anchor_frequencies(spec, {})
    refs = {k: m.shape for k, m in m0.items()}
    x0 = np.log(np.array([start[p] for p in paths]))
    lo, hi = np.log(np.asarray(lower, float)), np.log(np.asarray(upper, float))
    count = [0]

    def residual(x):
        count[0] += 1
        try:
            f, _, _ = anchor_frequencies(spec, dict(zip(paths, np.exp(x))), refs)
        except EvaluationFailure:
            return np.full(2 + len(x), 10.0)
        return np.r_[[np.log(f[k] / targets[k]) for k in ("A", "B")], prior * (x - x0)]

    sol = least_squares(residual, np.clip(x0, lo + 1e-9, hi - 1e-9), bounds=(lo, hi), x_scale=1.0, diff_step=1e-3,
                        max_nfev=max_nfev, method="trf", jac=jac)
    values = dict(zip(paths, np.exp(sol.x)))
    f, _, macs = anchor_frequencies(spec, values, refs)
    ok = all(abs(f[k] / targets[k] - 1) <= 0.05 for k in targets)
    return AnchorFit(values, start, f, f0, macs, count[0], bool(ok), sol.message)
