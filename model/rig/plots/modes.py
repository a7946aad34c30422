"""Pictures of modal results (matplotlib, Agg backend, PNG)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_mode_shapes(model, result, path: str | Path, labels=("A", "B")) -> Path:
    """Side view (x-z plane) of the sensor points and the real part of the labelled modes' shapes.

    One panel per label; arrows are the in-plane displacement at each accelerometer (a1..a9),
    scaled for visibility; the fitted pivot of the in-plane rotation is marked with '*' (Fig. 4.6).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = {s.name: np.array(s.at) for s in model.spec.sensors.values()}
    chans = list(result.channels)
    found = [(lab, result.labelled(lab)) for lab in labels if {"A": result.mode_a, "B": result.mode_b}[lab] is not None]
    fig, axes = plt.subplots(1, max(len(found), 1), figsize=(5 * max(len(found), 1), 5), squeeze=False)
    for ax, (lab, mode) in zip(axes[0], found):
        y = mode.shape
        scale = 0.08 / max(np.abs(y).max(), 1e-12)
        for name, p in pts.items():
            ux, uz = y[chans.index(f"{name}.x")].real, y[chans.index(f"{name}.z")].real
            ax.plot(p[0], p[2], "ko", ms=4)
            ax.annotate("", (p[0] + scale * ux, p[2] + scale * uz), (p[0], p[2]),
                        arrowprops=dict(arrowstyle="->", color="tab:red"))
            ax.text(p[0], p[2] + 0.012, name, fontsize=8)
        if np.all(np.isfinite(mode.pivot)):
            ax.plot(mode.pivot[0], mode.pivot[2], "b*", ms=12)
        ax.set_title(f"mode {lab}: {mode.frequency_hz:.2f} Hz, zeta {mode.damping_ratio:.4f}")
        ax.set_xlabel("x [m] (forward)")
        ax.set_ylabel("z [m] (up)")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    fig.suptitle(f"{model.spec.name}, {model.spec.bushing_set} bushings, {result.state} state")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
