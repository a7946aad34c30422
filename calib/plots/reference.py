"""PNG plots of a reference-model run: time histories, phase plot, friction curve, eigenvalue map."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from model.friction import SwitchLaw


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def sliding_speed_for_map(trajectory) -> float:
    """A sliding speed on the falling branch for the eigenvalue map: the median |v_rel| in slip (m/s)."""
    slip = np.abs(trajectory.v_rel[~trajectory.stick])
    return float(np.median(slip)) if slip.size else 1e-3


def plot_reference_run(out: Path, name: str, system, law, trajectory, phase_dof: int) -> list[Path]:
    """Write four PNGs into ``out`` and return their paths."""
    t = trajectory.t
    fig = Figure(figsize=(9, 7))
    axes = fig.subplots(3, 1, sharex=True)
    for i, dof in enumerate(system.dof_names):
        axes[0].plot(t, trajectory.x[:, i] * 1e3, label=dof)
        axes[1].plot(t, trajectory.v[:, i], label=dof)
    axes[0].set_ylabel("displacement (mm)")
    axes[1].set_ylabel("velocity (m/s)")
    axes[2].plot(t, trajectory.v_rel, "k", lw=0.8, label="v_rel")
    axes[2].fill_between(t, trajectory.v_rel.min(), trajectory.v_rel.max(), where=trajectory.stick, color="C2",
                         alpha=0.2, label="stick")
    axes[2].set_ylabel("relative velocity (m/s)")
    axes[2].set_xlabel("time (s)")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{name}: {type(law).__name__}, {trajectory.solver}")
    paths = [_save(fig, out / f"{name}_time_histories.png")]

    fig = Figure(figsize=(6, 5))
    ax = fig.subplots()
    ax.plot(trajectory.x[:, phase_dof] * 1e3, trajectory.v_rel, lw=0.8)
    ax.set_xlabel(f"{system.dof_names[phase_dof]} (mm)")
    ax.set_ylabel("relative velocity (m/s)")
    ax.set_title("phase plot (cf. thesis Fig. 2.7)")
    ax.grid(alpha=0.3)
    paths.append(_save(fig, out / f"{name}_phase.png"))

    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    v_peak = law.peak()[0]
    span = 20 * (v_peak if np.isfinite(v_peak) and v_peak > 0 else 1e-3)
    span = max(span, 1.2 * float(np.max(np.abs(trajectory.v_rel))))
    v = np.linspace(-span, span, 4001)
    ax.plot(v, law.mu(v), label=type(law).__name__)
    if isinstance(law, SwitchLaw):
        ax.plot([0, 0], [-law.mu_s, law.mu_s], "C0", lw=2, label="set-valued at 0")
    ax.set_xlabel("relative velocity (m/s)")
    ax.set_ylabel("friction coefficient")
    ax.grid(alpha=0.3)
    ax.legend()
    paths.append(_save(fig, out / f"{name}_friction_curve.png"))

    if not isinstance(law, SwitchLaw):
        from model.stability.plots import plot_modes_complex_plane
        from model.stability import sliding_eigenvalues

        v0 = sliding_speed_for_map(trajectory)
        path = out / f"{name}_eigenvalues.png"
        plot_modes_complex_plane(sliding_eigenvalues(system, law, v0), path,
                                 title=f"{name} linearized about sliding at {v0:.3g} m/s (eq. 2.9)")
        paths.append(path)
    return paths
