"""PNG plots of datasets, spectra and ODS (matplotlib, Agg backend)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

# lines between sensor pairs as Appendix C draws them (1-2, 4-3, 5-6, 7-8)
_PAIRS = ((0, 1), (3, 2), (4, 5), (6, 7))


def _figure(*args, **kwargs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.figure(*args, **kwargs)


def plot_quick_look(dataset, path: str | Path, channels=("F", "x", "p", "a1x", "a1z")) -> Path:
    """Time histories of a few channels (thesis Fig. 4.1), one panel each."""
    present = [c for c in channels if c in dataset.channel_names]
    plt, fig = _figure(figsize=(9, 1.8 * max(len(present), 1) + 0.6))
    t = dataset.time
    for k, name in enumerate(present, 1):
        ax = fig.add_subplot(len(present), 1, k)
        info = dataset.info(name)
        ax.plot(t, dataset.column(name), lw=0.6)
        ax.set_ylabel(f"{name} [{ {'acceleration': 'm/s²', 'pressure': 'Pa', 'force': 'N', 'position': 'm'}[info.quantity] }]")
        ax.grid(alpha=0.3)
    fig.axes[-1].set_xlabel("t [s]") if fig.axes else None
    fig.suptitle(f"{dataset.condition.brake_pressure / 1e5:g} bar, {dataset.condition.ramp_speed * 1e3:g} mm/s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_spectrum(spectrum, path: str | Path, *, f_max: float = 200.0, peaks=(), unit="m/s²") -> Path:
    """Amplitude spectra of the spectrum's channels up to ``f_max`` (thesis Fig. 4.2/4.3)."""
    plt, fig = _figure(figsize=(9, 4))
    ax = fig.add_subplot(1, 1, 1)
    sel = spectrum.frequency_hz <= f_max
    for j in range(spectrum.amplitude.shape[1]):
        label = spectrum.channels[j] if j < len(spectrum.channels) else None
        ax.semilogy(spectrum.frequency_hz[sel], np.abs(spectrum.amplitude[sel, j]), lw=0.7, label=label)
    for p in peaks:
        ax.axvline(p.frequency_hz, color="k", lw=0.5, ls=":")
    ax.set_xlabel("f [Hz]")
    ax.set_ylabel(f"amplitude [{unit}]")
    ax.grid(alpha=0.3, which="both")
    if spectrum.channels:
        ax.legend(fontsize=7, ncol=4)
    ax.set_title(f"Hann, amplitude-correct, resolution {spectrum.resolution_hz:.3g} Hz")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_ods(result, frames: np.ndarray, path: str | Path) -> Path:
    """Sensor positions and the deflected shape at a few phases, pivot marked with '*' (Fig. 4.6)."""
    plt, fig = _figure(figsize=(7, 6))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    p = result.positions
    ax.scatter(p[:, 0], p[:, 1], p[:, 2], color="0.6", s=12, label="rest")
    for k in range(0, frames.shape[0], max(1, frames.shape[0] // 4)):
        q = frames[k]
        ax.scatter(q[:, 0], q[:, 1], q[:, 2], s=14)
        for a, b in _PAIRS:
            if b < q.shape[0]:
                ax.plot(q[[a, b], 0], q[[a, b], 1], q[[a, b], 2], color="0.5", lw=0.8)
    for i, s in enumerate(result.sensors):
        ax.text(p[i, 0], p[i, 1], p[i, 2] + 0.02, s[1:], fontsize=8)
    m = result.motion
    if m.pivot is not None:
        axes = {"x": 0, "y": 1, "z": 2}
        point = p.mean(axis=0).copy()
        point[axes[m.plane[0]]], point[axes[m.plane[1]]] = m.pivot
        ax.scatter([point[0]], [point[1]], [point[2]], marker="*", s=160, color="r", label="pivot")
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.set_title(f"ODS at {result.frequency_hz:.3g} Hz: {m.kind}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_spectrogram(sg, path: str | Path, *, f_max: float = 200.0, title: str = "") -> Path:
    """Amplitude spectrogram (dB re the maximum) up to ``f_max``."""
    plt, fig = _figure(figsize=(9, 4))
    ax = fig.add_subplot(1, 1, 1)
    sel = sg.frequency_hz <= f_max
    a = sg.amplitude[sel]
    db = 20 * np.log10(np.maximum(a, 1e-12 * a.max()) / a.max())
    mesh = ax.pcolormesh(sg.time_s, sg.frequency_hz[sel], db, shading="auto", vmin=-60, vmax=0)
    fig.colorbar(mesh, ax=ax, label="dB re max")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("f [Hz]")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def animate_ods(result, frames: np.ndarray, path: str | Path, fps: int = 12) -> Path:
    """Animated GIF of the ODS frames (Appendix C's commented-out movie), pairs joined as in its plot."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    plt, fig = _figure(figsize=(6, 5))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    lo, hi = frames.min(axis=(0, 1)), frames.max(axis=(0, 1))
    pad = 0.05 * (hi - lo).max()

    def draw(k):
        ax.cla()
        q = frames[k]
        ax.scatter(q[:, 0], q[:, 1], q[:, 2], color="k", s=14)
        for a, b in _PAIRS:
            if b < q.shape[0]:
                ax.plot(q[[a, b], 0], q[[a, b], 1], q[[a, b], 2], color="0.5")
        ax.set_xlim(lo[0] - pad, hi[0] + pad), ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_zlim(lo[2] - pad, hi[2] + pad)
        ax.set_title(f"ODS {result.frequency_hz:.3g} Hz ({result.motion.kind}), frame {k + 1}/{frames.shape[0]}")
        return []

    anim = FuncAnimation(fig, draw, frames=frames.shape[0])
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return Path(path)


def plot_frf(frf, resonances, path: str | Path, f_max: float = 200.0) -> Path:
    """The FRF modal indicator (sum of |H|^2 over the accelerometer channels) with the resonances
    marked by their ODS kind, and the mean coherence below it."""
    plt, fig = _figure(figsize=(9, 5.5))
    ax, axc = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    f = frf.frequency_hz
    keep = (f > 0) & (f <= f_max)
    ax.semilogy(f[keep], np.sqrt(frf.indicator[keep]), lw=0.9, color="k")
    for k, r in enumerate(resonances):
        color = {"translational": "tab:blue", "rotational": "tab:orange"}.get(r.ods_kind, "tab:gray")
        ax.axvline(r.frequency_hz, color=color, lw=0.8, ls="--")
        ax.annotate(f"{r.frequency_hz:.1f} Hz, {r.ods_kind or 'no ODS'}", (r.frequency_hz, 0.06 + 0.09 * (k % 3)),
                    xycoords=("data", "axes fraction"), textcoords="offset points", xytext=(4, 0), fontsize=8,
                    color=color, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
    ax.set_ylabel("sqrt(sum |H|^2) [(m/s^2)/N]")
    ax.set_title(f"Rod force -> acceleration FRF (H1, resolution {frf.resolution_hz:.2g} Hz)", fontsize=10)
    ax.grid(alpha=0.3)
    axc.plot(f[keep], np.mean(frf.coherence[keep], axis=1), lw=0.9)
    axc.set_ylim(0, 1.05)
    axc.set_xlabel("frequency [Hz]")
    axc.set_ylabel("mean coherence [-]")
    axc.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
