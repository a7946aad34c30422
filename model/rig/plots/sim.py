"""PNG plots of a simulated rig run (matplotlib, Agg): time histories, angular velocities (Fig. 6.2),
the caliper phase plot (Fig. 6.4) and the caliper z spectrum (Fig. 6.5)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_time_histories(traj, path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    ax[0].plot(traj.t, traj.wire_tension)
    ax[0].set_ylabel("rod force F [N]")
    for i, name in enumerate(traj.contact_names):
        ax[1].plot(traj.t, traj.slip_velocity[:, i] * 1e3, lw=0.8, label=name)
        ax[2].plot(traj.t, traj.friction_force[:, i], lw=0.8, label=name)
    ax[1].set_ylabel("pad slip velocity [mm/s]")
    ax[1].legend(fontsize=7)
    ax[2].set_ylabel("friction force [N]")
    ax[3].plot(traj.t, traj.column("a1z"), lw=0.6)
    ax[3].set_ylabel("a1z caliper top [m/s²]")
    ax[3].set_xlabel("time [s]")
    fig.suptitle(f"rig simulation ({traj.law}, {traj.solver})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_angular_velocities(traj, path) -> Path:
    """Fig. 6.2: disc and caliper angular velocity relative to the wheel hub."""
    plt = _plt()
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    ax[0].plot(traj.t, traj.caliper_speed, lw=0.7)
    ax[0].set_ylabel("caliper [rad/s]")
    ax[1].plot(traj.t, traj.disc_speed, lw=0.7)
    ax[1].set_ylabel("disc [rad/s]")
    ax[1].set_xlabel("time [s]")
    fig.suptitle("angular velocities relative to the hub (thesis Fig. 6.2)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_phase(traj, path, n_cycles: int = 3, result=None) -> Path:
    """Fig. 6.4: caliper angle vs relative velocity (disc vs caliper) over the first counted cycles."""
    plt = _plt()
    t = traj.t
    if result is not None and result.has_stick_slip:
        on = result.cycle_onsets_s[: n_cycles + 1]
        sel = (t >= on[0]) & (t <= on[-1])
    else:
        sel = t >= t[0] + 0.5 * (t[-1] - t[0])
    v = traj.slip_velocity.mean(axis=1)
    fig, ax = plt.subplots(figsize=(7, 6))
    sc = ax.scatter(np.degrees(traj.caliper_angle[sel]), v[sel] * 1e3, c=t[sel], s=2, cmap="viridis")
    fig.colorbar(sc, label="time [s]")
    ax.set_xlabel("caliper angle about the axle [deg]")
    ax.set_ylabel("disc - caliper slip velocity at r_e [mm/s]")
    ax.set_title("phase plot (thesis Fig. 6.4)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_spectrum(spectrum, path, f_max: float = 200.0) -> Path:
    """Fig. 6.5: caliper z acceleration spectrum."""
    plt = _plt()
    sel = spectrum.frequency_hz <= f_max
    fig, ax = plt.subplots(figsize=(9, 4.5))
    ax.plot(spectrum.frequency_hz[sel], spectrum.amplitude[sel])
    for f, a in spectrum.peaks:
        ax.annotate(f"{f:.1f} Hz", (f, a), fontsize=7)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(f"{spectrum.channel} amplitude [m/s²]")
    ax.set_title(f"caliper z spectrum {spectrum.window[0]:.2f}-{spectrum.window[1]:.2f} s "
                 f"(resolution {spectrum.resolution_hz:.2g} Hz; thesis Fig. 6.5)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
