"""The report's figures as PNG bytes, drawn from a :class:`~calib.report.data.ReportData` only.

Convergence history (cost per evaluation and best so far), normalized residuals at nominal and at
the optimum, local sensitivity heatmaps (nominal and optimum), mode shapes before and after (models
with ``mode_shapes(values)``), spectra before and after (models with ``spectra(values)``), the
Pareto front of NSGA-II studies.
"""
from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from calib.report.data import Convergence, ParetoPoints, ReportData  # noqa: E402


def report_figures(data: ReportData) -> dict[str, bytes]:
    """{figure name: PNG} in the order the report shows them; figures without data are left out."""
    figures = {"convergence": convergence_figure(data.convergence, data.study),
               "residuals": residuals_figure(data.comparison),
               "sensitivity": sensitivity_figure(data.sensitivity)}
    if data.mode_shapes:
        figures["mode_shapes"] = mode_shapes_figure(data.mode_shapes)
    if data.spectra:
        figures["spectra"] = spectra_figure(data.spectra)
    if data.pareto is not None:
        figures["pareto_front"] = pareto_figure(data.pareto)
    return figures


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def convergence_figure(convergence: Convergence, study: str) -> bytes:
    """Cost of every complete trial and the best so far against the trial number; failed trials marked."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if convergence.trial_numbers:
        n = np.array(convergence.trial_numbers)
        c = np.array(convergence.costs)
        ax.semilogy(n, np.maximum(c, 1e-30), ".", ms=3, alpha=0.5, label="evaluation")
        ax.semilogy(n, np.maximum(np.minimum.accumulate(c), 1e-30), "-", label="best so far")
    for k, number in enumerate(convergence.failed_numbers):
        ax.axvline(number, color="tab:red", lw=0.5, alpha=0.4, label="failed / interrupted" if k == 0 else None)
    ax.set_xlabel("trial number")
    ax.set_ylabel("chi-square cost (sum of groups)")
    ax.set_title(f"Convergence of {study}")
    ax.legend(loc="upper right", fontsize=8)
    return _png(fig)


def residuals_figure(comparison) -> bytes:
    """Normalized residuals (model - target) / uncertainty at nominal and calibrated, per target."""
    rows = comparison.targets
    names = [r["name"] for r in rows]
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7, 0.4 * len(names) + 1.2))
    for k, label in enumerate(("nominal", "calibrated")):
        vals = [r.get(f"residual_{label}") for r in rows]
        vals = [np.nan if v is None else v for v in vals]
        ax.barh(y + (k - 0.5) * 0.38, vals, height=0.38, label=label)
    ax.axvline(-1, color="k", lw=0.5, ls="--")
    ax.axvline(1, color="k", lw=0.5, ls="--")
    ax.set_yticks(y, names, fontsize=8)
    ax.set_xscale("symlog", linthresh=1)
    ax.set_xlabel("(model - target) / uncertainty")
    ax.legend(fontsize=8)
    return _png(fig)


def sensitivity_figure(results) -> bytes:
    """One heatmap of the normalized sensitivity p/f df/dp per local result."""
    fig, axes = plt.subplots(1, len(results), figsize=(7 * len(results), 0.45 * len(results[0].targets) + 2.5),
                             layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, res in zip(axes, results):
        S = np.nan_to_num(res.sensitivity)
        lim = max(1e-12, float(np.max(np.abs(S))))
        im = ax.imshow(S, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
        ax.set_xticks(range(len(res.paths)), res.paths, rotation=60, ha="right", fontsize=8)
        ax.set_yticks(range(len(res.targets)), res.targets, fontsize=8)
        for i in range(S.shape[0]):
            for j in range(S.shape[1]):
                ax.text(j, i, f"{S[i, j]:.2f}", ha="center", va="center", fontsize=6)
        ax.set_title(f"p/f df/dp at {res.at}")
        fig.colorbar(im, ax=ax, shrink=0.8)
    return _png(fig)


def pareto_figure(pareto: ParetoPoints) -> bytes:
    """Every evaluation and the Pareto front in the plane of the first two group costs."""
    pts, front, groups = pareto.points, pareto.front, pareto.groups
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog(np.maximum(pts[:, 0], 1e-30), np.maximum(pts[:, 1], 1e-30), ".", ms=3, alpha=0.4, label="evaluations")
    order = np.argsort(front[:, 0])
    ax.loglog(np.maximum(front[order, 0], 1e-30), np.maximum(front[order, 1], 1e-30), "o-", color="tab:red", label="Pareto front")
    ax.set_xlabel(f"chi-square of group '{groups[0]}'")
    ax.set_ylabel(f"chi-square of group '{groups[1]}'")
    ax.legend(fontsize=8)
    return _png(fig)


def mode_shapes_figure(shapes: dict) -> bytes:
    """Mode shapes per state (rows) and mode (columns), one bar group per parameter set."""
    states = list(next(iter(shapes.values())))
    n_cols = max(len(shapes[next(iter(shapes))][s][0]) for s in states)
    fig, axes = plt.subplots(len(states), n_cols, figsize=(3.2 * n_cols, 2.6 * len(states)), squeeze=False,
                             layout="constrained")
    for r, state in enumerate(states):
        for c in range(n_cols):
            ax = axes[r, c]
            freqs0, _, dofs = shapes[next(iter(shapes))][state]
            if c >= len(freqs0):
                ax.axis("off")
                continue
            width = 0.8 / len(shapes)
            for k, (label, sh) in enumerate(shapes.items()):
                f, phi, dofs = sh[state]
                ax.bar(np.arange(len(dofs)) + (k - (len(shapes) - 1) / 2) * width, phi[:, c], width,
                       label=f"{label}: {f[c]:.2f} Hz")
            ax.set_xticks(range(len(dofs)), dofs, fontsize=8)
            ax.axhline(0, color="k", lw=0.5)
            ax.set_title(f"{state} mode {c + 1}", fontsize=9)
            ax.legend(fontsize=7)
    return _png(fig)


def spectra_figure(spectra: dict) -> bytes:
    """Spectra of a driven run per channel (rows), one line per parameter set, up to 200 Hz."""
    channels = list(next(iter(spectra.values())))
    fig, axes = plt.subplots(len(channels), 1, figsize=(8, 3 * len(channels)), squeeze=False, layout="constrained")
    for ax, channel in zip(axes[:, 0], channels):
        for label, sp in spectra.items():
            f, amp = sp[channel]
            keep = f <= 200.0
            ax.semilogy(f[keep], np.maximum(amp[keep], 1e-12), lw=0.9, label=label)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"{channel} amplitude (m/s^2)")
        ax.set_title(f"{channel} spectrum of a driven run (cf. thesis Fig. 6.5)", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return _png(fig)
