"""Bifurcation maps: eigenvalues of the sliding linearization over a parameter (thesis Figs. 2.8, 2.9).

Branches are tracked from one parameter value to the next by a minimum-cost assignment of
eigenvalues (``scipy.optimize.linear_sum_assignment`` on their distances); zero crossings of real
parts are found on the grid and, by default, refined by bisection on the number of unstable
eigenvalues (a Hopf bifurcation of the linearization: a complex pair crossing the imaginary axis).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import linear_sum_assignment

from core.errors import InputError
from model.reference.system import LinearFrictionSystem
from model.stability.linear import sliding_eigenvalues

__all__ = ["RealPartCrossing", "BifurcationMap", "bifurcation_map", "real_part_crossings"]


@dataclass(frozen=True)
class RealPartCrossing:
    """A zero crossing of an eigenvalue's real part along a parameter sweep.

    parameter: interpolated value (units of the swept parameter); frequency_hz at the crossing;
    kind ``"hopf"`` (complex pair, Im != 0) or ``"real"`` (a real eigenvalue through zero);
    direction ``"destabilizing"`` if the real part becomes positive as the parameter index grows,
    else ``"stabilizing"``; branch: column of :attr:`BifurcationMap.eigenvalues`.
    """

    parameter: float
    frequency_hz: float
    kind: str
    direction: str
    branch: int


@dataclass(frozen=True)
class BifurcationMap:
    """Eigenvalues of the linearized system over a parameter (Figs. 2.8, 2.9).

    parameter_values : (n_p,); eigenvalues : (n_p, n_b) complex rad/s, one column per tracked branch
    (finite eigenvalues only, nan-padded); real_part : (n_p, n_b) 1/s; frequency_hz : (n_p, n_b) Hz;
    rigid_body : (n_p, n_b) bool; v_rel0 : (n_p,) m/s; crossings: zero crossings of real parts
    (conjugate duplicates and rigid-body modes left out).
    """

    parameter_values: np.ndarray
    eigenvalues: np.ndarray
    real_part: np.ndarray
    frequency_hz: np.ndarray
    rigid_body: np.ndarray
    v_rel0: np.ndarray
    crossings: tuple[RealPartCrossing, ...]
    parameter_name: str = "parameter"


def _track(eigs: list[np.ndarray], rigid: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Order each row's eigenvalues to follow branches (min-cost assignment on |lambda_k - lambda_k+1|)."""
    width = max(len(e) for e in eigs)
    pad = lambda a, fill: np.concatenate([a, np.full(width - len(a), fill)])  # noqa: E731
    rows, rrows = [pad(eigs[0], np.nan + 0j)], [pad(rigid[0], False)]
    for e, r in zip(eigs[1:], rigid[1:]):
        e, r = pad(e, np.nan + 0j), pad(r, False)
        prev = rows[-1]
        cost = np.abs(prev[:, None] - e[None, :])
        cost = np.where(np.isfinite(cost), cost, 1e300)
        _, cols = linear_sum_assignment(cost)
        rows.append(e[cols])
        rrows.append(r[cols])
    return np.array(rows), np.array(rrows)


def real_part_crossings(parameter_values, eigenvalues, rigid_body=None) -> tuple[RealPartCrossing, ...]:
    """Zero crossings of the real parts along tracked branches, linearly interpolated.

    parameter_values : (n_p,); eigenvalues : (n_p, n_b) complex rad/s (columns are branches);
    rigid_body : (n_p, n_b) bool, points left out. Of a complex-conjugate pair only the branch with
    Im > 0 is reported. A sample with real part exactly 0 counts as the crossing point.
    """
    p = np.asarray(parameter_values, dtype=float)
    lam = np.asarray(eigenvalues, dtype=complex)
    skip = np.zeros(lam.shape, bool) if rigid_body is None else np.asarray(rigid_body, bool)
    crossings = []
    for b in range(lam.shape[1]):
        for k in range(len(p) - 1):
            a, c = lam[k, b], lam[k + 1, b]
            if skip[k, b] or skip[k + 1, b] or not (np.isfinite(a) and np.isfinite(c)):
                continue
            ra, rc = a.real, c.real
            if not ((ra < 0 <= rc) or (ra > 0 >= rc)) or (rc == 0 and k + 2 < len(p) and
                                                          np.sign(lam[k + 2, b].real) == np.sign(ra)):
                continue
            s = ra / (ra - rc)
            im = a.imag + s * (c.imag - a.imag)
            scale = max(abs(a), abs(c))
            kind = "hopf" if abs(im) > 1e-9 * scale else "real"
            if kind == "hopf" and im < 0:
                continue
            crossings.append(RealPartCrossing(parameter=float(p[k] + s * (p[k + 1] - p[k])),
                                              frequency_hz=float(abs(im) / (2 * np.pi)), kind=kind,
                                              direction="destabilizing" if ra < 0 else "stabilizing", branch=b))
    return tuple(sorted(crossings, key=lambda x: (x.parameter, x.branch)))


def _refine(build_system, law, v_rel0, crossing, p_lo, p_hi, zero_tol, max_iter=60):
    """Bisect on the number of unstable eigenvalues between p_lo and p_hi; None if it does not change."""
    def count(x):
        modes = sliding_eigenvalues(build_system(x), law, float(v_rel0(x)) if callable(v_rel0) else v_rel0,
                                    zero_tol=zero_tol)
        return modes.n_unstable, modes
    n_lo, _ = count(p_lo)
    n_hi, modes = count(p_hi)
    if n_lo == n_hi:
        return None
    a, b = p_lo, p_hi
    for _ in range(max_iter):
        mid = 0.5 * (a + b)
        if abs(b - a) <= 1e-13 * max(abs(a), abs(b)) or mid in (a, b):
            break
        n_mid, m_mid = count(mid)
        if n_mid == n_lo:
            a = mid
        else:
            b, modes = mid, m_mid
    keep = ~modes.infinite & ~modes.rigid_body
    lam = modes.eigenvalues[keep]
    near = lam[np.argmin(np.abs(lam.real))]
    kind = "hopf" if abs(near.imag) > 1e-6 * abs(near) else "real"
    direction = "destabilizing" if n_hi > n_lo else "stabilizing"
    return RealPartCrossing(parameter=0.5 * (a + b), frequency_hz=float(abs(near.imag) / (2 * np.pi)), kind=kind,
                            direction=direction, branch=crossing.branch)


def bifurcation_map(build_system: Callable[[float], LinearFrictionSystem], law, parameter_values,
                    v_rel0: float | Callable[[float], float], *, parameter_name: str = "parameter",
                    zero_tol: float = 1e-7, refine: bool = True) -> BifurcationMap:
    """Eigenvalues of the system linearized about sliding, over any parameter (Figs. 2.8, 2.9).

    Parameters
    ----------
    build_system : callable
        ``value -> LinearFrictionSystem``, e.g.
        ``lambda k: three_dof_system(with_overrides(ThreeDofParameters(), {"k3": k}))``.
    law
        Memoryless friction law.
    parameter_values : (n_p,) array
        Strictly monotonic, finite, n_p >= 2.
    v_rel0 : float or callable
        Sliding speed m/s, or ``value -> v_rel0`` to sweep the speed itself.
    parameter_name : str
        Label kept with the result (plots).
    zero_tol : float
        See :func:`quadratic_eigenvalues`.
    refine : bool
        Locate each crossing found on the grid by bisection on the number of unstable eigenvalues
        (to ~1e-13 relative), and take its kind and frequency from the eigenvalue nearest the
        imaginary axis there. Without it (or where the count does not change across the step, e.g. two
        branches crossing in opposite directions within one step) the crossing is the linear
        interpolation of :func:`real_part_crossings`, whose kind is only as good as the grid: a complex
        pair that crosses between two samples where it is still real is reported as two "real" ones.
    """
    p = np.asarray(parameter_values, dtype=float).ravel()
    if p.size < 2 or not np.all(np.isfinite(p)):
        raise InputError(f"parameter values of '{parameter_name}'", "must be >= 2 finite numbers", p.tolist(),
                         "give a sweep such as numpy.linspace(a, b, 50)")
    steps = np.diff(p)
    if not (np.all(steps > 0) or np.all(steps < 0)):
        raise InputError(f"parameter values of '{parameter_name}'", "must be strictly monotonic", p.tolist(),
                         "sort the sweep and drop duplicates")
    speeds = np.array([float(v_rel0(x)) if callable(v_rel0) else float(v_rel0) for x in p])
    eigs, rigid = [], []
    for x, v in zip(p, speeds):
        modes = sliding_eigenvalues(build_system(float(x)), law, v, zero_tol=zero_tol)
        eigs.append(modes.eigenvalues[~modes.infinite])
        rigid.append(modes.rigid_body[~modes.infinite])
    lam, rig = _track(eigs, rigid)
    with np.errstate(invalid="ignore"):
        freq = np.abs(lam.imag) / (2 * np.pi)
    crossings = real_part_crossings(p, lam, rig)
    if refine:
        refined = []
        for c in crossings:
            k = int(np.searchsorted(p, c.parameter) - 1) if steps[0] > 0 else \
                int(np.searchsorted(-p, -c.parameter) - 1)
            k = min(max(k, 0), len(p) - 2)
            better = _refine(build_system, law, v_rel0, c, float(p[k]), float(p[k + 1]), zero_tol)
            better = better or c
            # the Im < 0 twin of a pair, or a branch swap at a double root, refines to the same point
            duplicate = any(r.kind == better.kind and r.direction == better.direction
                            and math.isclose(r.parameter, better.parameter, rel_tol=1e-9) for r in refined)
            if not duplicate:
                refined.append(better)
        crossings = tuple(sorted(refined, key=lambda x: (x.parameter, x.branch)))
    return BifurcationMap(parameter_values=p, eigenvalues=lam, real_part=lam.real, frequency_hz=freq,
                          rigid_body=rig, v_rel0=speeds, crossings=crossings, parameter_name=parameter_name)
