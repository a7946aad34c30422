"""PNG plots of the stability analyses: eigenvalue maps (Figs. 2.8, 2.9) and the Fig. 2.7 phase plots.

Matplotlib's object interface with the Agg canvas: no pyplot, no global backend switch. Each function
writes one PNG and returns the :class:`matplotlib.figure.Figure` (for inspection in tests).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure

from model.stability import BifurcationMap, QuadraticModes
from model.stability.study import ParametricStudy

__all__ = ["plot_eigenvalue_map", "plot_complex_plane", "plot_modes_complex_plane", "plot_parametric_study"]


def _save(fig: Figure, path) -> Figure:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return fig


def _upper_branches(bmap: BifurcationMap) -> np.ndarray:
    """Columns to draw: one of each conjugate pair (Im >= 0 somewhere), rigid-body-only columns left out."""
    lam = bmap.eigenvalues
    keep = []
    for b in range(lam.shape[1]):
        column = lam[:, b]
        if np.all(bmap.rigid_body[:, b]) or not np.any(np.isfinite(column)):
            continue
        if np.nanmax(column.imag) >= 0:
            keep.append(b)
    return np.array(keep, dtype=int)


def _symlog(set_scale, values) -> None:
    """One fast real divergence (1e3 1/s) next to slow flutter (1e0 1/s): symlog keeps both readable."""
    finite = np.abs(values[np.isfinite(values)])
    if finite.size and finite.max() > 0:
        set_scale("symlog", linthresh=max(0.1 * np.median(finite), 1e-9 * finite.max(), 1e-12))


def plot_eigenvalue_map(bmap: BifurcationMap, path, *, log_x: bool | None = None) -> Figure:
    """Real part (1/s) and frequency (Hz) of every branch over the parameter, crossings marked (Fig. 2.9)."""
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_re, ax_f = fig.subplots(2, 1, sharex=True)
    p = bmap.parameter_values
    if log_x is None:
        log_x = bool(np.all(p > 0) and p.max() / p.min() > 50)
    for b in _upper_branches(bmap):
        ax_re.plot(p, np.where(bmap.rigid_body[:, b], np.nan, bmap.real_part[:, b]), label=f"branch {b}")
        ax_f.plot(p, np.where(bmap.rigid_body[:, b], np.nan, bmap.frequency_hz[:, b]))
    ax_re.axhline(0.0, color="k", lw=0.8)
    _symlog(ax_re.set_yscale, bmap.real_part[~bmap.rigid_body])
    for c in bmap.crossings:
        style = dict(marker="o" if c.direction == "destabilizing" else "s", color="tab:red", ms=6, ls="none")
        ax_re.plot([c.parameter], [0.0], **style)
        ax_f.plot([c.parameter], [c.frequency_hz], **style)
    ax_re.set_ylabel("real part of eigenvalue (1/s)")
    ax_f.set_ylabel("damped frequency (Hz)")
    ax_f.set_xlabel(bmap.parameter_name)
    ax_re.set_title("Eigenvalues linearized about sliding (o destabilizing, s stabilizing crossing)")
    if log_x:
        ax_f.set_xscale("log")
    if len(_upper_branches(bmap)) <= 10:
        ax_re.legend(fontsize="small")
    return _save(fig, path)


def plot_complex_plane(bmap: BifurcationMap, path) -> Figure:
    """Eigenvalue loci in the complex plane, coloured by the parameter (Fig. 2.8)."""
    fig = Figure(figsize=(6.5, 5.0), layout="constrained")
    ax = fig.subplots()
    p = np.broadcast_to(bmap.parameter_values[:, None], bmap.eigenvalues.shape)
    ok = np.isfinite(bmap.eigenvalues) & ~bmap.rigid_body
    values = bmap.parameter_values
    norm = LogNorm() if np.all(values > 0) and values.max() / values.min() > 50 else None
    points = ax.scatter(bmap.eigenvalues.real[ok], bmap.eigenvalues.imag[ok] / (2 * np.pi), c=p[ok], s=8,
                        cmap="viridis", norm=norm)
    _symlog(ax.set_xscale, bmap.eigenvalues.real[ok])
    fig.colorbar(points, ax=ax, label=bmap.parameter_name)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part / 2 pi (Hz)")
    ax.set_title("Complex eigenvalues over the sweep")
    return _save(fig, path)


def plot_modes_complex_plane(modes: QuadraticModes, path, *, title: str = "Complex eigenvalues") -> Figure:
    """The finite eigenvalues of one linearization in the complex plane (rigid-body modes as x)."""
    fig = Figure(figsize=(6.0, 4.5), layout="constrained")
    ax = fig.subplots()
    lam = modes.eigenvalues
    flex = ~modes.infinite & ~modes.rigid_body
    ax.plot(lam[flex].real, lam[flex].imag / (2 * np.pi), "o", label="modes")
    if modes.rigid_body.any():
        ax.plot(lam[modes.rigid_body].real, lam[modes.rigid_body].imag, "x", color="k", label="rigid body")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part / 2 pi (Hz)")
    ax.set_title(title)
    ax.legend(fontsize="small")
    return _save(fig, path)


def plot_parametric_study(study: ParametricStudy, path) -> Figure:
    """Phase plots (position of ``phase_dof`` vs relative velocity) per factor, verdict in the title (Fig. 2.7)."""
    n = len(study.cases)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig = Figure(figsize=(4.2 * cols, 3.6 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, case in zip(axes, study.cases):
        late = case.t >= study.transient_s
        ax.plot(case.v_rel[~late], case.phase_position[~late], color="0.75", lw=0.6, label="transient")
        ax.plot(case.v_rel[late], case.phase_position[late], lw=0.8, label=f"t >= {study.transient_s:g} s")
        ax.set_title(f"{study.parameter} x {case.factor:g}\n{case.verdict}", fontsize="small", wrap=True)
        ax.set_xlabel("relative velocity (m/s)")
        ax.set_ylabel(f"{study.phase_dof} (m)")
    for ax in axes[n:]:
        ax.set_visible(False)
    axes[0].legend(fontsize="x-small")
    return _save(fig, path)
