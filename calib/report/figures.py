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
    figures = {"residuals": residuals_figure(data.comparison),
               "convergence": convergence_figure(data.convergence, data.study),
               "sensitivity": sensitivity_figure(data.sensitivity)}
    if data.mode_shapes:
        figures["mode_shapes"] = mode_shapes_figure(data.mode_shapes)
    if data.spectra:
        figures["spectra"] = spectra_figure(data.spectra, data.target_lines or {}, data.measured_spectra)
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
    """Normalized residuals (model - target) / uncertainty at nominal and calibrated, per target, on a
    linear axis with each value written at its bar and the +-1 band (met) shaded."""
    rows = comparison.targets
    names = [r["name"] for r in rows]
    y = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7.5, 0.7 * len(names) + 1.4))
    ax.axvspan(-1, 1, color="tab:green", alpha=0.12, label="met (within one uncertainty)")
    vals_all = []
    for k, (label, color) in enumerate((("nominal", "tab:gray"), ("calibrated", "tab:blue"))):
        vals = [r.get(f"residual_{label}") for r in rows]
        yk = y + (0.2 if k == 0 else -0.2)
        ax.barh(yk, [np.nan if v is None else v for v in vals], height=0.36, color=color, label=label)
        for yi, v in zip(yk, vals):
            text = "failed" if v is None else f"{v:+.2f}"
            ax.plot([0 if v is None else v], [yi], "|", color="k", ms=8)     # a zero bar stays visible
            ax.annotate(text, (0 if v is None else v, yi), xytext=(4 if (v or 0) >= 0 else -4, 0),
                        textcoords="offset points", ha="left" if (v or 0) >= 0 else "right", va="center", fontsize=8)
            if v is not None:
                vals_all.append(v)
    span = max([1.5] + [abs(v) for v in vals_all])
    ax.set_xlim(-1.25 * span, 1.25 * span)
    ax.axvline(0, color="k", lw=0.6)
    ax.set_yticks(y, names, fontsize=9)
    ax.invert_yaxis()
    ax.set_xlabel("(model - target) / uncertainty  [standard deviations]")
    ax.set_title("Targets: how far the model is from each, nominal and calibrated", fontsize=10)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3, frameon=False)
    ax.grid(axis="x", alpha=0.3)
    return _png(fig)


def sensitivity_figure(results) -> bytes:
    """One heatmap per local result: parameters (rows, most influential first) by targets (columns).

    The cells write the normalized sensitivity S = p/f df/dp; the colour is S divided by the largest |S|
    of its target (column), so each target shows which parameters move it most: the friction
    coefficients move the stick-slip frequency 100x more than any bushing does, and on one colour scale
    for all cells they left the bushing cells of the mode targets white. The figure says so."""
    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results) + 2.5, 0.32 * len(results[0].paths) + 2.4),
                             layout="constrained", squeeze=False)
    for ax, res in zip(axes[0], results):
        order = [res.paths.index(p) for p, _ in res.ranking()]
        S = np.nan_to_num(res.sensitivity)[:, order].T          # (n_p, n_t)
        scale = np.max(np.abs(S), axis=0)                        # (n_t,) the largest |S| of each target
        R = S / np.where(scale > 0, scale, 1.0)
        im = ax.imshow(R, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
        ax.set_yticks(range(len(order)), [res.paths[j] for j in order], fontsize=8)
        ax.set_xticks(range(len(res.targets)), [f"{t}\n(max |S| {m:.2g})" for t, m in zip(res.targets, scale)],
                      rotation=20, ha="right", fontsize=7.5)
        for i in range(S.shape[0]):
            for j in range(S.shape[1]):
                if abs(S[i, j]) >= 0.005:
                    ax.text(j, i, f"{S[i, j]:.2f}", ha="center", va="center", fontsize=7.5,
                            color="w" if abs(R[i, j]) > 0.6 else "k")
        ax.set_title(f"at {res.at}", fontsize=10)
        fig.colorbar(im, ax=ax, shrink=0.8, label="S / largest |S| of the target (column)")
    fig.suptitle("Which parameter moves which target: numbers are S = % change of the target per % change of the "
                 "parameter;\ncolour is S relative to the largest |S| of each target (column), so every target's "
                 "strongest parameters stand out", fontsize=9.5)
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
    """Mode shapes per state (rows) and mode (columns), one bar group per parameter set, sensor
    channels on the x axis (rotated so they do not overlap)."""
    states = list(next(iter(shapes.values())))
    n_cols = max(len(shapes[next(iter(shapes))][s][0]) for s in states)
    fig, axes = plt.subplots(len(states), n_cols, figsize=(6.5 * n_cols, 3.4 * len(states)), squeeze=False,
                             layout="constrained")
    for r, state in enumerate(states):
        for c in range(n_cols):
            ax = axes[r, c]
            freqs0, _, dofs, *named = shapes[next(iter(shapes))][state]
            if c >= len(freqs0):
                ax.axis("off")
                continue
            width = 0.8 / len(shapes)
            for k, (label, sh) in enumerate(shapes.items()):
                f, phi, dofs = sh[state][:3]
                ax.bar(np.arange(len(dofs)) + (k - (len(shapes) - 1) / 2) * width, phi[:, c], width,
                       label=f"{label}: {f[c]:.2f} Hz")
            ax.set_xticks(range(len(dofs)), dofs, fontsize=7, rotation=90)
            ax.axhline(0, color="k", lw=0.5)
            ax.set_ylabel("shape (normalized) [-]", fontsize=8)
            ax.set_xlabel("sensor channel", fontsize=8)
            # a model that names its modes (the rig: A translational, B rotational) is titled by name
            ax.set_title(f"{state} state: mode {named[0][c]}" if named else f"{state}: mode {c + 1} of {len(freqs0)}",
                         fontsize=9)
            ax.legend(fontsize=7)
            ax.grid(axis="y", alpha=0.3)
    return _png(fig)


LEVEL_BAND_HZ = (20.0, 200.0)   # the band of the spectra figure (above the band-pass corner)


def level_ratio(model: tuple, measured: tuple, band=LEVEL_BAND_HZ) -> float | None:
    """Median amplitude of the model's spectrum over the measured one's in ``band`` (Hz): how far apart
    the two levels sit (a peak-free, robust measure); None when either is empty there."""
    parts = []
    for f, amp in (model, measured):
        f, amp = np.asarray(f), np.asarray(amp)
        keep = (f > band[0]) & (f <= band[1])
        parts.append(float(np.median(amp[keep])) if keep.any() else 0.0)
    return parts[0] / parts[1] if parts[0] > 0 and parts[1] > 0 else None


def spectra_figure(spectra: dict, target_lines: dict | None = None, measured: dict | None = None) -> bytes:
    """Spectra of a driven run per channel (rows), one line per parameter set, the measured spectrum
    when given, and the mode targets marked, up to 200 Hz.

    When the measured level sits more than 10x from the model's (:func:`level_ratio`), the panel says
    so and why that is not a failed calibration: the study fits frequencies (and mu_s), not levels,
    which follow the excitation (how abrupt the slip is), the modal participation and the sensor
    mounting. (The README walkthrough's "measured" run is the synthetic generator's smooth sawtooth,
    calib/data/synthetic.py: no slip impact, a made-up participation; the model's slip impacts reach
    ~190 m/s^2 on a1z, and its median level over 20-200 Hz is ~340x the stand-in's, measured.)"""
    channels = list(next(iter(spectra.values())))
    fig, axes = plt.subplots(len(channels), 1, figsize=(8.5, 3.4 * len(channels)), squeeze=False, layout="constrained")
    for ax, channel in zip(axes[:, 0], channels):
        if measured and channel in measured:
            f, amp = measured[channel]
            keep = (f > 0) & (f <= 200.0)
            ax.semilogy(f[keep], np.maximum(amp[keep], 1e-12), lw=0.9, color="k", alpha=0.6, label="measured")
        for label, sp in spectra.items():
            f, amp = sp[channel]
            keep = (f > 0) & (f <= 200.0)
            ax.semilogy(f[keep], np.maximum(amp[keep], 1e-12), lw=0.9, label=f"model, {label}")
        for k, (name, hz) in enumerate((target_lines or {}).items()):
            ax.axvline(hz, color="tab:red", lw=0.8, ls="--")
            ax.annotate(f"{name} {hz:.4g} Hz", (hz, 0.98 - 0.07 * k), xycoords=("data", "axes fraction"),
                        xytext=(3, 0), textcoords="offset points", va="top", fontsize=7.5, color="tab:red",
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
        ratio = level_ratio(list(spectra.values())[-1][channel], measured[channel]) \
            if measured and channel in measured else None
        if ratio is not None and not 0.1 <= ratio <= 10:
            ax.annotate(f"levels: the model sits {ratio:.3g}x {'above' if ratio > 1 else 'below'} the measurement "
                        f"(median, {LEVEL_BAND_HZ[0]:g}-{LEVEL_BAND_HZ[1]:g} Hz). Compare peak frequencies: the study\n"
                        "fits frequencies, not levels, which follow the excitation (how abrupt the slip is), modal "
                        "participation and mounting", (0.01, 0.02), xycoords="axes fraction", fontsize=7.5,
                        va="bottom", bbox={"boxstyle": "round,pad=0.25", "fc": "lightyellow", "ec": "0.6"})
        ax.set_xlim(0, 200)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel(f"{channel} amplitude [m/s^2]")
        ax.set_title(f"{channel}: spectrum of a driven stick-slip run (cf. thesis Fig. 6.5); peaks sit on "
                     "stick-slip harmonics", fontsize=9)
        ax.legend(fontsize=8, loc="lower right")
        ax.grid(alpha=0.3)
    return _png(fig)
