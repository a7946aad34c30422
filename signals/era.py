"""Modes of a structure from its free vibration: ERA on windows, poles clustered across windows.

A stick-slip rig rings after every slip; while the pads stick the structure (with the wire) is a
linear system in free vibration, so each stick window is a free decay ``y(k) = C A^k x0``. The
Eigensystem Realization Algorithm (Juang & Pappa 1985) takes the block Hankel matrix ``H0`` of the
window's multi-channel samples and ``H1`` shifted by one sample, the rank-``order`` SVD ``H0 = U S V^T``
(from the eigen-decomposition of the small Gram matrix ``H0^T H0``, :func:`free_decay_poles`),
and realises ``A = S^-1/2 U^T H1 V S^-1/2``, ``C`` = the first block row of ``U S^1/2``: the
eigenvalues ``mu`` of ``A`` give the poles ``lambda = ln(mu) / dt`` (frequency ``|lambda| / 2 pi``,
damping ratio ``-Re lambda / |lambda|``) and ``C`` times the eigenvectors the mode shapes at the
channels (:func:`free_decay_poles`).

A realisation of ``order`` states also has computational poles. :func:`cluster_modes` keeps the
physical ones by consistency: poles of all windows within ``tolerance`` (relative frequency) of each
other form a cluster, and a cluster counts when at least ``min_fraction`` of the windows have a pole
in it; its per-window values (the pole nearest the cluster's median in each window) feed a bootstrap
over windows.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError


# Smallest kept singular value, relative to the largest, for which the Gram path is used: its eigenvalues
# carry an absolute error ~eps * s_0^2, i.e. a relative error ~eps (s_0 / s_k)^2 on s_k^2 (2e-6 at 1e-5);
# a realisation spanning more than that (e.g. an exactly low-order decay asked for a higher order) is
# made by the full SVD instead.
GRAM_MIN_RATIO = 1e-5
METHODS = ("gram", "svd")


def free_decay_poles(y: np.ndarray, dt: float, order: int, rows: int,
                     method: str = "gram") -> tuple[np.ndarray, np.ndarray]:
    """Poles (k,) 1/s with Im > 0 and mode shapes (n_channels, k) complex of a free decay ``y``
    (n_samples, n_channels) sampled every ``dt`` s; ``rows`` block rows of the Hankel matrix.

    ``method`` "gram" (default): the ``order`` leading right singular vectors of ``H0`` from the
    eigen-decomposition of the small Gram matrix ``H0^T H0`` (cols x cols), which with ``H0^T H1``
    is summed from the sample products ``y y^T`` without building the Hankel matrices; the poles
    depend only on the subspace those vectors span (``A`` is similar to ``(V^T G V)^-1 V^T H0^T H1 V``).
    Measured against the full SVD on the 47 stick windows of four 6 s rig datasets: every pole within
    2e-8 relative (tests/signals/test_era.py keeps the SVD path as the reference). Falls back to the
    SVD when the kept singular values span more than ``GRAM_MIN_RATIO``. ``"svd"``: the full SVD of
    ``H0`` (the path before issue 19; 2-4x dearer)."""
    y = np.asarray(y, float)
    n, m = y.shape
    cols = n - rows - 1
    if cols < order or rows * m < order:
        raise InputError("free decay", f"needs more than rows + order samples ({rows} + {order})", n,
                         "use a longer window or a lower order")
    if method not in METHODS:
        raise InputError("ERA method", f"must be one of {METHODS}", method, 'use "gram"')
    if method == "gram":
        out = _gram_realisation(y, order, rows, cols)
        if out is not None:
            A, C = out
            return _poles(A, C, dt)
    H0 = np.vstack([y[i:i + cols].T for i in range(rows)])
    H1 = np.vstack([y[i + 1:i + 1 + cols].T for i in range(rows)])
    U, s, Vt = np.linalg.svd(H0, full_matrices=False)
    U, s, Vt = U[:, :order], s[:order], Vt[:order]
    keep = s > s[0] * 1e-12
    U, s, Vt = U[:, keep], s[keep], Vt[keep]
    r = 1.0 / np.sqrt(s)
    A = (r[:, None] * (U.T @ H1 @ Vt.T)) * r[None, :]
    C = (U * np.sqrt(s)[None, :])[:m]
    return _poles(A, C, dt)


def _gram_realisation(y: np.ndarray, order: int, rows: int, cols: int):
    """(A, C) of the balanced realisation from the smaller Gram matrix of ``H0`` (see
    :func:`free_decay_poles`), or None when the kept singular values span more than ``GRAM_MIN_RATIO``.

    Columns (``cols <= rows * m``, the stick windows): with ``P = y y^T``, ``(H0^T H0)[i, j] =
    sum_r P[i + r, j + r]`` and ``(H0^T H1)[i, j] = sum_r P[i + r, j + r + 1]``; ``U = H0 V S^-1``, so
    ``A = S^-1/2 U^T H1 V S^-1/2 = S^-3/2 V^T (H0^T H1) V S^-1/2`` and ``C = (U S^1/2)[:m] =
    y[:cols]^T V S^-1/2``. Rows (longer windows): ``H0 H0^T`` gives ``U``; ``V = H0^T U S^-1``, so
    ``A = S^-1/2 U^T (H1 H0^T) U S^-3/2`` and ``C = U[:m] S^1/2``."""
    from scipy.linalg import eigh

    m = y.shape[1]
    by_columns = cols <= rows * m
    if by_columns:
        P = y @ y.T
        G = np.zeros((cols, cols))
        N = np.zeros((cols, cols))
        for r in range(rows):
            G += P[r:r + cols, r:r + cols]
            N += P[r:r + cols, r + 1:r + 1 + cols]
    else:
        H0 = np.vstack([y[i:i + cols].T for i in range(rows)])
        H1 = np.vstack([y[i + 1:i + 1 + cols].T for i in range(rows)])
        G, N = H0 @ H0.T, H1 @ H0.T
    k = G.shape[0]
    w, W = eigh(G, subset_by_index=(k - order, k - 1), driver="evr")
    w, W = w[::-1], W[:, ::-1]
    if not w[0] > 0 or w[-1] < w[0] * GRAM_MIN_RATIO ** 2:
        return None
    s = np.sqrt(w)
    if by_columns:
        A = (W.T @ N @ W) / (s[:, None] ** 1.5 * np.sqrt(s)[None, :])
        C = (y[:cols].T @ W) / np.sqrt(s)[None, :]
    else:
        A = (W.T @ N @ W) / (np.sqrt(s)[:, None] * s[None, :] ** 1.5)
        C = W[:m] * np.sqrt(s)[None, :]
    return A, C


def _poles(A: np.ndarray, C: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Poles 1/s with Im > 0 and their shapes at the channels of the realisation (A, C)."""
    mu, V = np.linalg.eig(A)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.log(mu.astype(complex)) / dt
    upper = lam.imag > 0
    return lam[upper], (C @ V)[:, upper]


@dataclass(frozen=True, eq=False)
class ModeCluster:
    """A mode found in many windows: frequency_hz, damping_ratio (medians); frequencies, dampings
    (n_windows,) per window (nan where the window had no pole in the cluster); shape (n_channels,)
    complex, unit norm, largest entry real (mean of the windows' aligned shapes); fraction of windows."""

    frequency_hz: float
    damping_ratio: float
    frequencies: np.ndarray
    dampings: np.ndarray
    shape: np.ndarray
    fraction: float


def _unit(shape: np.ndarray) -> np.ndarray:
    k = int(np.argmax(np.abs(shape)))
    if abs(shape[k]) == 0:
        return shape
    return shape * np.exp(-1j * np.angle(shape[k])) / np.linalg.norm(shape)


def cluster_modes(windows: list, *, f_min: float, f_max: float, max_damping: float = 0.1, tolerance: float = 0.01,
                  min_fraction: float = 0.5) -> list[ModeCluster]:
    """Modes consistent across ``windows`` [(poles (k,), shapes (n_channels, k))] (module docstring)."""
    f_all, w_all = [], []
    per = []
    for w, (lam, shapes) in enumerate(windows):
        f = np.abs(lam) / (2 * np.pi)
        z = -lam.real / np.abs(lam)
        ok = (f >= f_min) & (f <= f_max) & (z > 0) & (z < max_damping) & np.isfinite(f)
        per.append((f[ok], z[ok], shapes[:, ok]))
        f_all += list(f[ok])
        w_all += [w] * int(ok.sum())
    if not f_all:
        return []
    order = np.argsort(f_all)
    f_sorted = np.array(f_all)[order]
    # split the sorted frequencies where consecutive poles are more than the tolerance apart
    groups, start = [], 0
    for i in range(1, f_sorted.size + 1):
        if i == f_sorted.size or f_sorted[i] > f_sorted[i - 1] * (1 + tolerance):
            groups.append(f_sorted[start:i])
            start = i
    n_w = len(windows)
    out = []
    for g in groups:
        centre = float(np.median(g))
        fr, zs, shapes = np.full(n_w, np.nan), np.full(n_w, np.nan), []
        for w, (f, z, sh) in enumerate(per):
            near = np.flatnonzero(np.abs(f / centre - 1) <= tolerance)
            if near.size:
                j = near[np.argmin(np.abs(f[near] - centre))]
                fr[w], zs[w] = f[j], z[j]
                shapes.append(_unit(sh[:, j]))
        frac = float(np.isfinite(fr).mean())
        if frac < min_fraction:
            continue
        ref = shapes[0]
        mean = np.zeros_like(ref)
        for s in shapes:
            c = np.vdot(s, ref)
            mean += s * (c / abs(c) if abs(c) > 0 else 1.0)
        out.append(ModeCluster(float(np.nanmedian(fr)), float(np.nanmedian(zs)), fr, zs, _unit(mean), frac))
    return out
