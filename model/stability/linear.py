"""Linear stability of a system with one frictional contact about steady sliding.

Thesis section 2.1.2 (eq. 2.5) and section 2.2.2 (eq. 2.8, 2.9, Figs. 2.8 and 2.9). The project's
form is ``M x'' + C x' + K x = f(t) - w F`` with ``F = mu(v_rel) N`` and ``v_rel = w . x' + v_s``
(see :mod:`model.reference.system`). Linearized about sliding at ``v_rel0`` the perturbation obeys

    M dx'' + C_eff dx' + K dx = 0,   C_eff = C + N mu'(v_rel0) w w^T,

so a falling friction curve (``mu' < 0``) removes damping along ``w``. The thesis writes eq. (2.9)
as ``M x'' + [C - F_f] x' + K x = 0`` and solves ``polyeig(K, C-Ff, M)``: its ``F_f`` is the
Jacobian of the friction force vector on the right-hand side with respect to the velocities,
``F_f = d(-w F)/dx' = -N mu'(v_rel0) w w^T``, hence ``C - F_f = C_eff``.

Functions here are free functions returning frozen dataclasses:
:func:`linearize_sliding`, :func:`quadratic_eigenvalues`, :func:`negative_damping_criterion`
(the bifurcation map is in :mod:`model.stability.bifurcation`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from core.errors import InputError
from model.reference.system import LinearFrictionSystem

__all__ = ["LinearizedSystem", "QuadraticModes", "CriterionResult", "linearize_sliding", "quadratic_eigenvalues",
           "negative_damping_criterion", "sliding_eigenvalues"]


@dataclass(frozen=True)
class LinearizedSystem:
    """The linearization of eq. (2.9) about steady sliding.

    M, C_eff, K : (n, n) kg, N s/m, N/m; ``friction_damping`` : (n, n) N s/m is ``N mu' w w^T``
    (the thesis's ``-F_f``); ``dmu_dv_rel`` 1/(m/s) is the slope of the law at ``v_rel0`` m/s.
    """

    M: np.ndarray
    C_eff: np.ndarray
    K: np.ndarray
    friction_damping: np.ndarray
    v_rel0: float
    dmu_dv_rel: float


@dataclass(frozen=True)
class QuadraticModes:
    """Solutions of ``(lambda^2 M + lambda C + K) x = 0``, sorted by frequency then real part.

    eigenvalues : (2n,) complex, rad/s (``inf`` where M is singular: infinite eigenvalues, last);
    eigenvectors : (n, 2n) complex, unit 2-norm, largest component real and positive;
    frequency_hz : (2n,) Hz, ``|Im lambda| / 2 pi`` (0 for rigid-body and infinite ones);
    damping_ratio : (2n,) -, ``-Re lambda / |lambda|`` (nan for rigid-body and infinite ones);
    rigid_body : (2n,) bool, ``|lambda|`` below the zero tolerance (singular K: rigid-body modes);
    infinite : (2n,) bool.
    """

    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    rigid_body: np.ndarray
    infinite: np.ndarray

    @property
    def finite_eigenvalues(self) -> np.ndarray:
        """(n_finite,) complex rad/s."""
        return self.eigenvalues[~self.infinite]

    @property
    def max_real_part(self) -> float:
        """Largest real part (1/s) of the finite, non-rigid-body eigenvalues (-inf if there are none)."""
        keep = ~self.infinite & ~self.rigid_body
        return float(np.max(self.eigenvalues[keep].real)) if keep.any() else -math.inf

    @property
    def n_unstable(self) -> int:
        """Number of finite, non-rigid-body eigenvalues with a positive real part."""
        keep = ~self.infinite & ~self.rigid_body
        return int(np.sum(self.eigenvalues[keep].real > 0))


@dataclass(frozen=True)
class CriterionResult:
    """Eq. (2.5) with an unambiguous sign, for ``m x'' + gamma x' + k x = mu(v - x') N``.

    effective_damping N s/m = gamma + N * dmu/dv_rel(v_rel0); unstable iff it is < 0, marginal iff it
    is exactly 0 (e.g. the thesis's undamped SDOF at the belt speed 1 m/s, where the law is flat to
    machine precision: linear theory says nothing there).
    friction_damping N s/m = N * dmu/dv_rel(v_rel0) (negative on a falling curve).
    """

    effective_damping: float
    unstable: bool
    marginal: bool
    friction_damping: float
    dmu_dv_rel: float
    gamma: float
    v_rel0: float
    normal_force: float

def _slope(law, v_rel0: float) -> float:
    if hasattr(law, "dz_dt"):
        raise InputError(f"friction law {type(law).__name__}", "is path dependent; its linearization needs "
                         "the bristle state, not only the steady-state slope", type(law).__name__,
                         "linearize a memoryless law (regularized, stribeck, adams, switch)")
    if not math.isfinite(v_rel0):
        raise InputError("v_rel0", "must be a finite relative velocity in m/s", v_rel0,
                         "give the sliding speed, e.g. 0.01")
    if hasattr(law, "mu_set") and v_rel0 == 0:
        raise InputError("v_rel0", "must be != 0 for the switch law (set-valued at 0, no sliding there)",
                         v_rel0, "give a sliding speed on the slip branch")
    return float(law.dmu_dv(float(v_rel0)))


def linearize_sliding(system: LinearFrictionSystem, law, v_rel0: float) -> LinearizedSystem:
    """Linearize ``system`` about steady sliding at relative velocity ``v_rel0`` (eq. 2.9).

    Parameters
    ----------
    system : LinearFrictionSystem
        ``M x'' + C x' + K x = f - w F``, ``F = mu(w . x' + v_s) N``.
    law
        A memoryless friction law with ``dmu_dv`` (slope w.r.t. relative velocity, 1/(m/s)).
    v_rel0 : float
        Relative velocity (m/s) of the sliding state, signed as ``v_rel``.

    Returns
    -------
    LinearizedSystem
        ``C_eff = C + N mu'(v_rel0) w w^T`` (N s/m). In the thesis's notation
        ``C_eff = C - F_f`` with ``F_f = -N mu' w w^T``, so ``polyeig(K, C-Ff, M)`` is
        ``quadratic_eigenvalues(M, C_eff, K)``.

    Notes
    -----
    Only ``mu'(v_rel0)`` enters, so the result holds for perturbations of any motion with a constant
    ``v_rel = v_rel0``. Whether such a steady sliding state exists is a separate question: for the
    printed 3-DOF it needs ``F_e = mu(v_rel0) N``, i.e. mu = 4310/7200 = 0.599, above the curve's peak
    0.477, so the printed drive admits no sliding equilibrium (the disc runs away, see the Octave
    reference README); the linearization is then a frozen-coefficient one.
    """
    slope = _slope(law, v_rel0)
    w = np.asarray(system.w, dtype=float)
    friction_damping = system.normal_force * slope * np.outer(w, w)
    return LinearizedSystem(M=np.array(system.M, dtype=float), C_eff=np.asarray(system.C, float) + friction_damping,
                            K=np.array(system.K, dtype=float), friction_damping=friction_damping,
                            v_rel0=float(v_rel0), dmu_dv_rel=slope)


def _square(name: str, a, n: int | None) -> np.ndarray:
    a = np.atleast_2d(np.asarray(a, dtype=float))
    if a.ndim != 2 or a.shape[0] != a.shape[1] or (n is not None and a.shape[0] != n):
        raise InputError(f"matrix {name}", f"must be square{'' if n is None else f' ({n} x {n})'}", a.shape,
                         "give M, C, K with the same (n, n) shape")
    if not np.all(np.isfinite(a)):
        raise InputError(f"matrix {name}", "must be finite", "nan/inf entries", "check the model parameters")
    return a


def quadratic_eigenvalues(M, C, K, *, zero_tol: float = 1e-7) -> QuadraticModes:
    """Eigenvalues and eigenvectors of ``(lambda^2 M + lambda C + K) x = 0`` (MATLAB's polyeig).

    Companion linearization ``A z = lambda B z``, ``z = [x; lambda x]``,
    ``A = [[0, I], [-K, -C]]``, ``B = [[I, 0], [0, M]]``, solved by ``scipy.linalg.eig`` (QZ) after
    the Fan-Lin-Van Dooren scaling ``lambda = s mu``, ``s = sqrt(|K|/|M|)`` (2-norms), which puts the
    eigenvalues near 1 so that tolerances are relative.

    Parameters
    ----------
    M, C, K : (n, n) kg, N s/m, N/m
    zero_tol : float
        Eigenvalues with ``|lambda| <= zero_tol * s`` are rigid-body modes (singular K). A defective
        double zero (rigid body, no damping along it) comes out of QZ as ``~sqrt(eps) * s``, hence the
        default 1e-7 (5x that).

    Returns
    -------
    QuadraticModes
        Singular M gives infinite eigenvalues (a massless coordinate), flagged and placed last.

    Raises
    ------
    InputError
        Non-square or non-finite matrices, or a singular pencil (a coordinate with no mass, damping
        or stiffness: every lambda solves the problem).
    """
    M = _square("M", M, None)
    n = M.shape[0]
    C, K = _square("C", C, n), _square("K", K, n)
    norm_m, norm_c, norm_k = (np.linalg.norm(a, 2) for a in (M, C, K))
    if norm_m > 0 and norm_k > 0:
        scale = math.sqrt(norm_k / norm_m)
        delta = 2.0 / (norm_k + norm_c * scale)
    elif max(norm_m, norm_c, norm_k) > 0:
        scale, delta = 1.0, 1.0 / max(norm_m, norm_c, norm_k)
    else:
        raise InputError("matrices M, C, K", "must not all be zero", 0.0, "give the system's matrices")
    Ms, Cs, Ks = scale ** 2 * delta * M, scale * delta * C, delta * K
    eye, zero = np.eye(n), np.zeros((n, n))
    A = np.block([[zero, eye], [-Ks, -Cs]])
    B = np.block([[eye, zero], [zero, Ms]])
    (alpha, beta), z = scipy.linalg.eig(A, B, homogeneous_eigvals=True)
    size = np.hypot(np.abs(alpha), np.abs(beta))
    if np.any(size < 1e-12):
        raise InputError("quadratic eigenproblem", "is singular (some coordinate has no mass, damping or stiffness)",
                         "det(lambda^2 M + lambda C + K) == 0 for every lambda", "constrain or remove that coordinate")
    infinite = np.abs(beta) <= 1e-10 * np.abs(alpha)
    mu = np.full(2 * n, np.inf + 0j)
    mu[~infinite] = alpha[~infinite] / beta[~infinite]
    rigid = ~infinite & (np.abs(mu) <= zero_tol)

    vectors = np.empty((n, 2 * n), dtype=complex)
    for j in range(2 * n):
        top, bottom = z[:n, j], z[n:, j]
        x = top if (not infinite[j] and abs(mu[j]) <= 1) else (bottom if infinite[j] else bottom / mu[j])
        x = x / np.linalg.norm(x)
        vectors[:, j] = x * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))]))

    lam = np.full(2 * n, np.inf + 0j)
    lam[~infinite] = scale * mu[~infinite]
    lam[rigid] = 0j
    with np.errstate(invalid="ignore", divide="ignore"):
        freq = np.where(infinite | rigid, 0.0, np.abs(lam.imag) / (2 * np.pi))
        zeta = np.where(infinite | rigid, np.nan, -lam.real / np.abs(lam))
    # conjugates differ in the last bits: sort on values rounded relative to the eigenvalue scale
    unit = scale / (2 * np.pi)
    key_freq = np.round(freq / unit, 9)
    key_re = np.where(infinite, np.inf, np.round(np.where(infinite, 0.0, lam.real) / scale, 9))
    order = np.lexsort((np.where(infinite, 0.0, lam.imag), key_re, key_freq, infinite))
    return QuadraticModes(eigenvalues=lam[order], eigenvectors=vectors[:, order], frequency_hz=freq[order],
                          damping_ratio=zeta[order], rigid_body=rigid[order], infinite=infinite[order])


def sliding_eigenvalues(system: LinearFrictionSystem, law, v_rel0: float, **kwargs) -> QuadraticModes:
    """:func:`quadratic_eigenvalues` of :func:`linearize_sliding` (the thesis's ``polyeig(K, C-Ff, M)``)."""
    lin = linearize_sliding(system, law, v_rel0)
    return quadratic_eigenvalues(lin.M, lin.C_eff, lin.K, **kwargs)


def negative_damping_criterion(gamma: float, law, v_rel0: float, normal_force: float) -> CriterionResult:
    """Eq. (2.5) with an unambiguous sign, for the SDOF on a belt ``m x'' + gamma x' + k x = mu(v - x') N``.

    Linearized, ``m dx'' + (gamma + N dmu/dv_rel(v_rel0)) dx' + k dx = 0`` (``v_rel = v - x'``, so
    ``d/dx' = -d/dv_rel``). Unstable iff ``c_eff = gamma + N dmu/dv_rel < 0`` (then both eigenvalues
    have real part ``-c_eff / 2m > 0``).

    The thesis prints ``gamma - (dmu/dv_rel) F_n < 0 => instability``. With the slope taken w.r.t. the
    relative velocity that says a *rising* curve destabilizes, which contradicts its own text (a falling
    curve acts as negative damping). It reads right only if the slope is taken w.r.t. the mass
    velocity ``x' = v - v_rel``: ``gamma - (dmu/dx') N = gamma + (dmu/dv_rel) N``. This function uses
    the relative-velocity slope with the plus sign.

    Parameters
    ----------
    gamma : float
        Viscous damping at the interface, N s/m.
    law
        Memoryless friction law (``dmu_dv``: slope w.r.t. relative velocity, 1/(m/s)).
    v_rel0 : float
        Sliding speed, m/s.
    normal_force : float
        N, > 0.
    """
    if not (normal_force > 0 and math.isfinite(normal_force)):
        raise InputError("normal_force", "must be a finite force > 0 N", normal_force, "give the normal load in N")
    if not math.isfinite(gamma):
        raise InputError("gamma", "must be a finite damping in N s/m", gamma, "give the interface damping")
    slope = _slope(law, v_rel0)
    friction_damping = normal_force * slope
    effective = float(gamma) + friction_damping
    return CriterionResult(effective_damping=effective, unstable=bool(effective < 0), marginal=bool(effective == 0),
                           friction_damping=friction_damping, dmu_dv_rel=slope, gamma=float(gamma),
                           v_rel0=float(v_rel0), normal_force=float(normal_force))
