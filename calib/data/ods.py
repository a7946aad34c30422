"""Operating deflection shapes (thesis section 4.3.1, Appendix C) and their rigid planar motion.

At a chosen frequency the complex acceleration amplitude of every channel is taken from an
amplitude-correct Hann spectrum (:func:`signals.spectra.amplitude_spectrum`) of the
band-passed signals. The three channels of each accelerometer are turned into a vector in the rig
frame by solving ``D a_rig = a_channels`` with ``D`` the channels' sensing directions (this covers
the spreadsheet's signed axis codes of Appendix C and any skewed mounting; Appendix C instead
flips signs and sorts with ``sortrows(v, abs(1))``, which sorts by the *signed* code -- the
intended sort is by ``|code|``). Displacement is ``A / (j*omega)^2`` as in Appendix C.

Primary modes (Fig. 4.6): the displacement shape is made as real as possible (rotated by
``0.5*arg(sum u^2)``), then a small rigid planar motion ``u = t + theta z' x (r - c)`` is fitted by
least squares in the plane of the two axes with the largest motion. The pivot is the
instantaneous centre ``p`` where that motion vanishes. The shape is ``"rotational"`` when the
rotational displacement at the sensors (``|theta| * rms radius``) is at least
``rotation_threshold`` times the translation at their centroid (the pivot lies within
``1/rotation_threshold`` rms radii of the sensors), else ``"translational"``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from calib.data.channels import AXES, ODS_SENSORS
from signals.spectra import amplitude_spectrum, bandpass
from calib.data.processing import time_window
from core.errors import InputError


@dataclass(frozen=True)
class PlanarMotion:
    """Rigid planar fit of a (real-ised) displacement shape.

    plane : the two rig axes, e.g. ("x", "z"); translation : (2,) m at the sensor centroid;
    rotation : rad (about the plane normal, right-handed in (plane[0], plane[1]));
    pivot : (2,) m in the plane (None for a pure translation); rotation_ratio : rotational over
    translational displacement (see module docstring); rigid_fraction : share of the in-plane
    shape energy the rigid motion explains; kind : "translational" or "rotational".
    """

    plane: tuple[str, str]
    translation: np.ndarray
    rotation: float
    pivot: np.ndarray | None
    rotation_ratio: float
    rigid_fraction: float
    kind: str


@dataclass(frozen=True)
class ODSResult:
    """requested_frequency_hz, frequency_hz (bin used), resolution_hz (sample_rate / n);
    sensors : names; positions : (n_sensors, 3) m; acceleration : (n_sensors, 3) complex m/s^2;
    displacement : (n_sensors, 3) complex m; complexity : 0 for a real (mono-phase) shape, 1 for a
    travelling one; motion : the rigid planar fit."""

    requested_frequency_hz: float
    frequency_hz: float
    resolution_hz: float
    sensors: tuple[str, ...]
    positions: np.ndarray
    acceleration: np.ndarray
    displacement: np.ndarray
    complexity: float
    motion: PlanarMotion
    observed: np.ndarray | None = None

    def summary(self) -> dict:
        m = self.motion
        return {
            "requested_frequency_hz": self.requested_frequency_hz, "frequency_hz": self.frequency_hz,
            "resolution_hz": self.resolution_hz, "sensors": list(self.sensors),
            "displacement_amplitude_m": np.abs(self.displacement).tolist(),
            "displacement_phase_rad": np.angle(self.displacement).tolist(),
            "complexity": self.complexity, "kind": m.kind, "plane": list(m.plane),
            "rotation_rad": m.rotation, "translation_m": m.translation.tolist(),
            "pivot_m": None if m.pivot is None else m.pivot.tolist(),
            "rotation_ratio": m.rotation_ratio, "rigid_fraction": m.rigid_fraction,
            "observed_axes": None if self.observed is None else [
                "".join(a for a, seen in zip(AXES, row) if seen) for row in self.observed],
        }


def mac(a, b) -> float:
    """Modal assurance criterion of two shapes (any shape, flattened; complex allowed)."""
    a, b = np.ravel(a), np.ravel(b)
    return float(np.abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def realise(shape) -> tuple[np.ndarray, float]:
    """Rotate a complex shape to be as real as possible; returns (real shape, complexity)."""
    u = np.asarray(shape, dtype=complex)
    s2 = np.sum(u ** 2)
    energy = np.sum(np.abs(u) ** 2)
    if energy == 0:
        return np.zeros(u.shape), 0.0
    return np.real(u * np.exp(-0.5j * np.angle(s2))), float(1.0 - abs(s2) / energy)


def fit_planar_motion(positions, displacement, plane: tuple[str, str] | None = None,
                      rotation_threshold: float = 0.5, observed=None) -> PlanarMotion:
    """Rigid planar motion of real displacements (n, 3) m at positions (n, 3) m; ``observed`` (n, 3)
    bool marks the components the sensors measure (default all): the fit uses only those."""
    r = np.asarray(positions, dtype=float)
    u = np.asarray(displacement, dtype=float)
    seen = np.ones(u.shape, dtype=bool) if observed is None else np.asarray(observed, dtype=bool)
    if plane is None:
        energy = np.sum(np.where(seen, u, 0.0) ** 2, axis=0)
        plane = tuple(AXES[i] for i in sorted(np.argsort(energy)[::-1][:2]))
    ia, ib = AXES.index(plane[0]), AXES.index(plane[1])
    c = r.mean(axis=0)
    ra, rb = r[:, ia] - c[ia], r[:, ib] - c[ib]
    n = r.shape[0]
    # u_a = t_a - theta * rb ; u_b = t_b + theta * ra
    design = np.zeros((2 * n, 3))
    design[:n, 0], design[:n, 2] = 1.0, -rb
    design[n:, 1], design[n:, 2] = 1.0, ra
    rhs = np.concatenate((u[:, ia], u[:, ib]))
    rows = np.concatenate((seen[:, ia], seen[:, ib]))
    if rows.sum() < 3:
        raise InputError("ODS", f"needs at least 3 measured components in the {plane[0]}{plane[1]} plane for a "
                         "rigid planar fit", int(rows.sum()), "add sensors or axes in that plane, or choose --plane")
    design, rhs = design[rows], rhs[rows]
    sol, *_ = np.linalg.lstsq(design, rhs, rcond=None)
    t_a, t_b, theta = sol
    energy = float(rhs @ rhs)
    rigid = 1.0 - float(np.sum((design @ sol - rhs) ** 2)) / energy if energy > 0 else 0.0
    radius = float(np.sqrt(np.mean(ra ** 2 + rb ** 2)))
    trans = float(np.hypot(t_a, t_b))
    ratio = abs(theta) * radius / trans if trans > 0 else np.inf
    pivot = None
    if abs(theta) > 0:
        pivot = np.array([c[ia] - t_b / theta, c[ib] + t_a / theta])
    kind = "rotational" if ratio >= rotation_threshold else "translational"
    return PlanarMotion(plane=(plane[0], plane[1]), translation=np.array([t_a, t_b]), rotation=float(theta),
                        pivot=pivot if kind == "rotational" else None, rotation_ratio=float(ratio),
                        rigid_fraction=rigid, kind=kind)


def operating_deflection_shape(dataset, frequency: float, *, t_start: float | None = None,
                               t_end: float | None = None, sensors: tuple[str, ...] = ODS_SENSORS,
                               band: tuple[float, float] | None = (20.0, 4000.0),
                               snap_to_peak_hz: float = 0.0, plane: tuple[str, str] | None = None,
                               rotation_threshold: float = 0.5) -> ODSResult:
    """ODS of ``dataset`` at ``frequency`` Hz.

    Parameters
    ----------
    t_start, t_end : s, analysis window (Appendix C: 4 to 5.8 s); default the whole record
    sensors : accelerometers to use (default those of a1..a8 the dataset has, as Appendix C; a9 is on
        the rotating disc); a sensor may have 1, 2 or 3 channels: its rig vector is solved from the
        channels present and the planar fit uses only the components they measure
    band : band-pass (Hz) applied before the transform (causal 8th order, as Appendix C), or None
    snap_to_peak_hz : if > 0, use the bin with the largest summed power within +- this many Hz
    plane : rig axes of the rigid planar fit, e.g. ("x", "z"); default the two with most motion
    """
    if not np.isfinite(frequency) or frequency <= 0:
        raise InputError("frequency", "must be > 0 Hz", frequency, "give e.g. --freq 25")
    fs = dataset.sample_rate
    if frequency >= fs / 2:
        raise InputError("frequency", f"must be below Nyquist ({fs / 2:g} Hz)", frequency, "choose a lower frequency")
    window = time_window(dataset, t_start, t_end)
    present = set(dataset.channel_names)
    sensors = tuple(s for s in sensors if any(f"{s}{a}" in present for a in AXES))
    if not sensors:
        raise InputError("ODS", "needs accelerometer channels of a1..a8", ", ".join(dataset.channel_names),
                         "import the acceleration channels (a1x..a8z)")
    names = [f"{s}{a}" for s in sensors for a in AXES if f"{s}{a}" in present]
    cols = np.column_stack([dataset.column(nm) for nm in names])[window]
    if band is not None:
        cols = bandpass(cols, fs, low_hz=band[0], high_hz=min(band[1], 0.45 * fs))
    spec = amplitude_spectrum(cols, fs, channels=tuple(names))
    k = spec.nearest_bin(frequency)
    if snap_to_peak_hz > 0:
        near = np.flatnonzero(np.abs(spec.frequency_hz - frequency) <= snap_to_peak_hz)
        power = np.sum(np.abs(spec.amplitude[near]) ** 2, axis=1)
        k = int(near[np.argmax(power)])
    f_used = float(spec.frequency_hz[k])
    if f_used <= 0:
        raise InputError("frequency", "is below the spectral resolution", frequency,
                         f"choose at least {spec.resolution_hz:g} Hz or a longer window")
    acc = np.zeros((len(sensors), 3), dtype=complex)
    pos = np.zeros((len(sensors), 3))
    observed = np.zeros((len(sensors), 3), dtype=bool)
    column = {nm: j for j, nm in enumerate(names)}
    for i, s in enumerate(sensors):
        mine = [f"{s}{a}" for a in AXES if f"{s}{a}" in present]
        infos = [dataset.info(nm) for nm in mine]
        directions = np.array([c.direction for c in infos])
        if np.linalg.matrix_rank(directions, tol=1e-6) < len(mine):
            raise InputError(f"sensor '{s}'", "channel directions must be independent", directions.tolist(),
                             "fix the directions of its channels")
        y = spec.amplitude[k, [column[nm] for nm in mine]]
        acc[i] = np.linalg.lstsq(directions, y, rcond=None)[0]   # exact for 3 channels; min-norm for 1-2
        observed[i] = np.abs(directions).max(axis=0) > 0.5 if len(mine) < 3 else True
        pos[i] = infos[0].position
    omega = 2 * np.pi * f_used
    disp = acc / (1j * omega) ** 2
    real, complexity = realise(disp)
    motion = fit_planar_motion(pos, real, plane=plane, rotation_threshold=rotation_threshold, observed=observed)
    return ODSResult(requested_frequency_hz=float(frequency), frequency_hz=f_used,
                     resolution_hz=spec.resolution_hz, sensors=tuple(sensors), positions=pos,
                     acceleration=acc, displacement=disp, complexity=complexity, motion=motion,
                     observed=observed)


def animation_frames(result: ODSResult, n_frames: int = 24, scale: float | None = None) -> np.ndarray:
    """(n_frames, n_sensors, 3) m: positions + scale * Re(U exp(j w t)) over one period.

    ``scale`` defaults to making the largest displacement 5 % of the sensor cloud's size
    (Appendix C uses a fixed factor s = 12).
    """
    u = result.displacement
    if scale is None:
        extent = np.ptp(result.positions, axis=0).max()
        peak = np.abs(u).max()
        scale = 0.05 * extent / peak if peak > 0 else 1.0
    phases = np.exp(2j * np.pi * np.arange(n_frames) / n_frames)
    return result.positions[None] + scale * np.real(u[None] * phases[:, None, None])


@dataclass(frozen=True)
class ODSReport:
    """What ``calib ods`` reports: the ODS ``result``, its animation ``frames`` (n_frames, n_sensors, 3) m
    (:func:`animation_frames`) and the PNG/GIF paths written."""

    result: ODSResult
    frames: np.ndarray
    plots: tuple = ()

    def to_dict(self) -> dict:
        """The ``calib ods --json`` document (SI values)."""
        doc = self.result.summary()
        doc["animation_frames_m"] = self.frames.tolist()
        doc["plots"] = list(self.plots)
        return doc


def ods_report(dataset, frequency: float, *, t_start: float | None = None, t_end: float | None = None,
               snap_to_peak_hz: float = 0.0, plane: tuple[str, str] | None = None, plot_dir=None,
               animate: bool = False) -> ODSReport:
    """:func:`operating_deflection_shape` and its animation frames; with ``plot_dir`` (created if
    needed) the ODS plot and, if ``animate``, an animated GIF."""
    res = operating_deflection_shape(dataset, frequency, t_start=t_start, t_end=t_end,
                                     snap_to_peak_hz=snap_to_peak_hz, plane=plane)
    frames = animation_frames(res)
    plots = []
    if plot_dir:
        from pathlib import Path

        from calib.data.plots import animate_ods, plot_ods

        d = Path(plot_dir)
        d.mkdir(parents=True, exist_ok=True)
        plots.append(str(plot_ods(res, frames, d / f"ods_{res.frequency_hz:.3g}Hz.png")))
        if animate:
            plots.append(str(animate_ods(res, frames, d / f"ods_{res.frequency_hz:.3g}Hz.gif")))
    return ODSReport(res, frames, tuple(plots))
