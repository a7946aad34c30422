"""What ``calib data show`` reports of a dataset: channels with their RMS, stick-slip of the rod
force, the static friction of eq. (4.10) and a quick-look plot."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.data.dataset import RigDataset

STATIC_FRICTION_GEOMETRY = "thesis section 4.3.2: r_p 30 mm, r_d 0.18 m, r_e 0.137 m"


@dataclass(frozen=True)
class DatasetOverview:
    """dataset : the dataset described; channel_rms : {channel: RMS in SI}; stick_slip : the
    rod-force stick-slip summary (None without an ``F`` channel); static_friction : eq. (4.10) from the
    stick-slip peaks ({mu_s_mean_peak, mu_s_max, mean_peak_force_n, pressure_pa, geometry}; None
    without stick-slip or a ``p`` channel); plots : PNG paths written."""

    dataset: RigDataset
    channel_rms: dict
    stick_slip: dict | None
    static_friction: dict | None
    plots: tuple = ()

    def to_dict(self) -> dict:
        """The ``calib data show --json`` document without the ``dataset`` path (SI values)."""
        ds = self.dataset
        return {"n_samples": ds.n_samples, "sample_rate_hz": ds.sample_rate, "duration_s": ds.duration,
                "start_time_s": ds.start_time,
                "condition": {"brake_pressure_pa": ds.condition.brake_pressure,
                              "ramp_speed_m_per_s": ds.condition.ramp_speed},
                "channels": [{"name": c.name, "quantity": c.quantity, "coupling": c.coupling, "placement": c.placement,
                              "position_m": c.position.tolist(), "direction": c.direction.tolist(),
                              "rms_si": self.channel_rms[c.name]} for c in ds.channels],
                "provenance": ds.provenance, "stick_slip": self.stick_slip,
                "static_friction_eq_4_10": self.static_friction, "plots": list(self.plots)}


def dataset_overview(ds: RigDataset, plot_dir=None) -> DatasetOverview:
    """Describe ``ds``; with ``plot_dir`` (created if needed) write ``quick_look.png`` there."""
    from calib.data.processing import static_friction, stick_slip_from_rod_force

    ss = stick_slip_from_rod_force(ds).summary() if "F" in ds.channel_names else None
    mu = None
    if ss and ss["has_stick_slip"] and "p" in ds.channel_names:
        sf = static_friction(ds)
        mu = {"mu_s_mean_peak": sf.mu_s_mean_peak, "mu_s_max": sf.mu_s_max,
              "mean_peak_force_n": float(np.mean(sf.peak_forces)), "pressure_pa": sf.pressure,
              "geometry": STATIC_FRICTION_GEOMETRY}
    rms = {c.name: float(np.sqrt(np.mean(ds.column(c.name) ** 2))) for c in ds.channels}
    plots = ()
    if plot_dir:
        from calib.data.plots import plot_quick_look

        d = Path(plot_dir)
        d.mkdir(parents=True, exist_ok=True)
        plots = (str(plot_quick_look(ds, d / "quick_look.png")),)
    return DatasetOverview(ds, rms, ss, mu, plots)
