"""The driven rig simulation as a pipeline: simulate -> stick-slip and spectrum -> dataset -> plots -> summary.

:func:`run_rig_simulation` is ``calib simulate RIG``; :func:`simulate_rig_dataset` is ``calib data
generate RIG`` (the same run at a brake pressure and a cylinder speed, without plots). Both return a
:class:`RigSimulation`; with an output directory they write ``dataset/`` (through the virtual sensor
chain, :func:`calib.data.rig_sim.trajectory_dataset`), the PNG plots and ``summary.json`` (the
record's :meth:`RigSimulation.to_dict`).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from calib.present.jsonout import to_json_ready
from core.errors import InputError

# the thesis's driven-run results, sec. 6.1: ADAMS model and rig stick-slip frequency, stick:slip time
THESIS_STICK_SLIP = {"adams_f_ss_hz": 3.61, "rig_f_ss_hz": 3.49, "stick_slip_ratio": 9.0}
_NOTE = ("stick_slip_* from the disc-vs-caliper slip velocity (gross slips above 2 mm/s); the rod-force "
         "analysis can count structural ringing (+-100 N at 30-50 Hz) as extra drops")


@dataclass(frozen=True)
class RigSimulation:
    """One driven run of a rig and what was made of it.

    stick_slip : {"disc_vs_caliper": summary, "rod_force": summary} (see
    :func:`model.rig.sim.analysis.stick_slip`); stick_slip_frequency_hz / stick_slip_ratio : of the
    disc-vs-caliper slip velocity, None without stick-slip; deviation_from_adams / _rig : relative to
    :data:`THESIS_STICK_SLIP`; rod_force_after_transient_n : {"max", "min"} N over the second half;
    breakaway_wire_force_n : {"gross", "first_pad"} N (statics); effects : the effects built in (written
    to ``summary.json``, never into the dataset, so a benchmark's answer stays apart from its data); caliper_z_spectrum : {channel,
    resolution_hz, window_s, peaks: [{frequency_hz, amplitude_m_per_s2}]}; files : {name: path} written;
    dataset_stick_slip_frequency_rod_force_hz : the rod-force analysis of the written dataset (None
    when no dataset was written).
    """

    rig: str
    bushings: str
    overrides: dict
    friction: str
    law: str
    pads: str
    duration_s: float
    cutoff_hz: float
    reduced_coordinates: int
    solver: str
    wall_time_s: float
    pressure_pa: float
    drive_speed_m_per_s: float
    stick_slip: dict
    stick_slip_frequency_hz: float | None
    stick_slip_ratio: float | None
    stick_slip_frequency_rod_force_hz: float | None
    stick_slip_ratio_rod_force: float | None
    deviation_from_adams: float | None
    deviation_from_rig: float | None
    rod_force_after_transient_n: dict
    breakaway_wire_force_n: dict
    caliper_z_spectrum: dict
    files: dict
    dataset_stick_slip_frequency_rod_force_hz: float | None = None
    applied: tuple = ()
    parameter_set: str | None = None
    effects: tuple = ()
    units: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The summary document (``summary.json``, ``calib simulate --json``), SI values; the
        dataset's stick-slip key is present only when a dataset was written."""
        doc = {"rig": self.rig, "bushings": self.bushings, "values_si": self.overrides, "units_si": self.units,
               "parameter_set": self.parameter_set, "applied": list(self.applied), "friction": self.friction,
               "law": self.law, "pads": self.pads, "duration_s": self.duration_s, "cutoff_hz": self.cutoff_hz,
               "reduced_coordinates": self.reduced_coordinates, "solver": self.solver,
               "wall_time_s": self.wall_time_s, "pressure_pa": self.pressure_pa,
               "drive_speed_m_per_s": self.drive_speed_m_per_s, "stick_slip": self.stick_slip,
               "stick_slip_frequency_hz": self.stick_slip_frequency_hz, "stick_slip_ratio": self.stick_slip_ratio,
               "stick_slip_frequency_rod_force_hz": self.stick_slip_frequency_rod_force_hz,
               "stick_slip_ratio_rod_force": self.stick_slip_ratio_rod_force, "note": _NOTE,
               "thesis": THESIS_STICK_SLIP, "deviation_from_adams": self.deviation_from_adams,
               "deviation_from_rig": self.deviation_from_rig,
               "rod_force_after_transient_n": self.rod_force_after_transient_n,
               "breakaway_wire_force_n": self.breakaway_wire_force_n,
               "caliper_z_spectrum": self.caliper_z_spectrum, "files": self.files,
               "effects": [e.describe() for e in self.effects]}
        if "dataset" in self.files:
            doc["dataset_stick_slip_frequency_rod_force_hz"] = self.dataset_stick_slip_frequency_rod_force_hz
        return doc


def run_rig_simulation(selection, duration: float, friction: str, cutoff_hz: float, out=None, *, seed: int = 0,
                       plots: bool = True, pads: str = "separate", operating: dict | None = None, progress=None,
                       effects: tuple = (), condition=None) -> RigSimulation:
    """Simulate the selected rig driven for ``duration`` s and analyse the run; write files into ``out`` if given.

    Parameters
    ----------
    selection : a :class:`calib.inputs.rig_inputs.RigSelection` (rig file or packaged name, bushing set,
        parameter set, ``--set`` overrides, ``--si``, storage; :func:`calib.inputs.rig_inputs.rig_inputs`);
        bushings None: the parameter set's, else the baseline's (:data:`calib.common.baseline.BASELINE`)
    duration : s
    friction : a key of :data:`model.rig.friction.FRICTION_KINDS` (``adams``, ``regularized``, ``switch``)
    cutoff_hz : Hz, modal truncation of the free state
    out : output directory for ``dataset/``, the PNG plots (if ``plots``) and ``summary.json``
    seed : sensor noise seed of the dataset
    pads : ``separate`` or ``combined`` (one equivalent contact)
    operating : {path: SI} of the operating condition (chamber force, drive speed), applied last
    progress : a :class:`calib.common.progress.Progress` told of each stage
    effects : unmodelled effects (or twins) built into the simulated rig (:mod:`model.rig.effects`),
        listed in ``summary.json``, never in the dataset
    condition : an :class:`~calib.data.dataset.OperatingCondition` turned into ``operating`` with the
        rig's own chamber (:func:`calib.data.rig_sim.operating_overrides`)
    """
    from model.rig.compile import compile_rig
    from model.rig.compile.statics import breakaway_wire_force
    from model.rig.friction import rig_friction_law
    from model.rig.sim.analysis import caliper_spectrum, stick_slip
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.params import get_parameter
    from calib.common.baseline import BASELINE
    from calib.common.progress import quiet
    from calib.inputs.rig_inputs import rig_inputs

    from calib.common.limits import Rate, check_duration
    from core.outputs import check_output_path

    if not duration > 0:
        raise InputError("--duration", "must be > 0 s", duration, 'give a positive duration, e.g. "3 s"')
    # per simulated second at 12.5 kHz, measured on the 2-core reference machine: 12501 samples of 778 B,
    # about 1-6 s of computing with a smooth law (CVODES) and 0.05 s with the switch law's exact path
    check_duration("--duration", duration, Rate(12_500, 800, 0.1 if friction == "switch" else 6.0), "the rig simulation")
    if out:
        check_output_path(out, "--out")
    progress = quiet(progress)
    progress.stage("loading and compiling the rig")
    inputs = rig_inputs(selection, default_bushings=BASELINE.bushings)
    spec = inputs.spec
    if condition is not None:
        from calib.data.rig_sim import operating_overrides

        clash = sorted(set(inputs.values) & {"chamber.force", "chamber.pressure", "drive.speed"})
        if clash:
            raise InputError("--set", "must not set the operating condition (it comes from --pressure and --speed)",
                             clash, "drop the --set and give --pressure / --speed")
        operating = {**(operating or {}), **operating_overrides(spec, condition.brake_pressure, condition.ramp_speed)}
    values = {**inputs.values, **(operating or {})}
    model = compile_rig(spec, values, effects=effects)
    law = rig_friction_law(model.spec, friction, model.effects)
    progress.stage(f"simulating {duration:g} s of the driven rig ({friction} friction; a few s of wall time "
                   "per simulated second)")
    traj = simulate_rig(model, duration, law, cutoff_hz=cutoff_hz, pads=pads)
    progress.stage("stick-slip, spectrum" + (", dataset and plots" if out else ""))
    ss = stick_slip(traj)
    spectrum = caliper_spectrum(traj)
    brk = breakaway_wire_force(model)
    f = ss.disc.frequency_hz
    late = traj.wire_tension[traj.t > 0.5 * traj.t[-1]]
    files, dataset_frequency = {}, None
    if out:
        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        dataset_frequency = _write_dataset(traj, model.spec, d / "dataset", seed, friction)
        files["dataset"] = str(d / "dataset")
        if plots:
            files.update(_write_plots(traj, ss, spectrum, d))
        files["summary"] = str(d / "summary.json")
    result = RigSimulation(
        rig=str(spec.path), bushings=spec.bushing_set, overrides=values, friction=friction, law=repr(law),
        pads=pads, duration_s=duration, cutoff_hz=cutoff_hz, reduced_coordinates=traj.rig.m, solver=traj.solver,
        wall_time_s=traj.wall_time_s, pressure_pa=traj.pressure, drive_speed_m_per_s=traj.rig.speed,
        stick_slip=ss.summary(), stick_slip_frequency_hz=f, stick_slip_ratio=ss.disc.stick_slip_ratio,
        stick_slip_frequency_rod_force_hz=ss.force.frequency_hz, stick_slip_ratio_rod_force=ss.force.stick_slip_ratio,
        deviation_from_adams=None if f is None else f / THESIS_STICK_SLIP["adams_f_ss_hz"] - 1,
        deviation_from_rig=None if f is None else f / THESIS_STICK_SLIP["rig_f_ss_hz"] - 1,
        rod_force_after_transient_n={"max": float(late.max()), "min": float(late.min())},
        breakaway_wire_force_n={"gross": brk.gross, "first_pad": brk.first_pad},
        caliper_z_spectrum={"channel": spectrum.channel, "resolution_hz": spectrum.resolution_hz,
                            "window_s": spectrum.window,
                            "peaks": [{"frequency_hz": a, "amplitude_m_per_s2": b} for a, b in spectrum.peaks]},
        files=files, dataset_stick_slip_frequency_rod_force_hz=dataset_frequency, applied=inputs.applied,
        parameter_set=inputs.parameter_set, effects=tuple(model.effects),
        units={p: get_parameter(spec, p)[1] for p in values})
    if out:
        Path(files["summary"]).write_text(json.dumps(to_json_ready(result.to_dict()), indent=2))
    progress.close()
    return result


def simulate_rig_dataset(selection, condition, *, duration: float, friction: str, cutoff_hz: float, out,
                         seed: int = 0, progress=None, effects: tuple = ()) -> RigSimulation:
    """:func:`run_rig_simulation` of ``selection`` at ``condition`` (a
    :class:`~calib.data.dataset.OperatingCondition`: brake pressure -> chamber force of the rig file's
    chamber, speed -> drive speed, :func:`calib.data.rig_sim.operating_overrides`, over the selection's
    parameter set and overrides) with ``effects``, writing the dataset and ``summary.json`` into ``out``,
    no plots."""
    return run_rig_simulation(selection, duration, friction, cutoff_hz, out, seed=seed, plots=False, progress=progress,
                              effects=effects, condition=condition)


def _write_dataset(traj, spec, directory: Path, seed: int, friction: str) -> float | None:
    """Save the run as a dataset; return the stick-slip frequency (Hz) its rod force shows."""
    from calib.data.dataset import save_dataset
    from calib.data.processing import stick_slip_from_rod_force
    from calib.data.rig_sim import trajectory_dataset

    ds = trajectory_dataset(traj, spec, seed=seed, provenance={"friction": friction})
    save_dataset(ds, directory)
    return stick_slip_from_rod_force(ds).frequency_hz


def _write_plots(traj, ss, spectrum, d: Path) -> dict:
    from model.rig.plots import sim as P

    return {"time_histories": str(P.plot_time_histories(traj, d / "time_histories.png")),
            "angular_velocities": str(P.plot_angular_velocities(traj, d / "angular_velocities.png")),
            "phase_plot": str(P.plot_phase(traj, d / "phase_plot.png", result=ss.force)),
            "caliper_z_spectrum": str(P.plot_spectrum(spectrum, d / "caliper_z_spectrum.png"))}
