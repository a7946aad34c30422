"""``calib simulate RIG``: driven stick-slip simulation of a rig; writes dataset, summary and plots.

RIG is a rig TOML path or a packaged rig name (``thesis``). ``--friction``: ``adams`` (eq. 5.2, the
rig file's law), ``regularized`` (Appendix B's exponential law with the rig file's mu_s, mu_d and
velocities, see :func:`model.rig.friction.rig_friction_law`) or ``switch`` (Coulomb, event-driven; the pads stick exactly, or
through the rig file's pad stick springs ``contact_law.tangential_stiffness`` as an elasto-plastic stick).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path


from model.rig.friction import FRICTION_KINDS as FRICTION

THESIS = {"adams_f_ss_hz": 3.61, "rig_f_ss_hz": 3.49, "stick_slip_ratio": 9.0}   # sec. 6.1


def _q(text, unit, element):
    from core.units import to_si

    try:
        return float(text)
    except (TypeError, ValueError):
        return to_si(text, unit, element=element)


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="driven stick-slip simulation: dataset, summary, plots",
                              description=__doc__.splitlines()[0])
    p.add_argument("rig", help="rig TOML path or packaged rig name ('thesis')")
    p.add_argument("--bushings", default="thesis-calibrated", help="bushing set: nominal | thesis-calibrated")
    p.add_argument("--duration", default="3 s", help="simulated time (s), default 3 s")
    p.add_argument("--friction", default="adams", choices=FRICTION, help="friction law (default adams, eq. 5.2)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="parameter override, repeatable (e.g. friction.mu_d=0.28)")
    p.add_argument("--cutoff", default="400 Hz", help="modal truncation of the free state (Hz), default 400 Hz")
    p.add_argument("--pads", default="separate", choices=("separate", "combined"),
                   help="pad contacts: separate (default) or one equivalent contact (equal sharing, eq. 4.10)")
    p.add_argument("--seed", type=int, default=0, help="sensor noise seed")
    p.add_argument("--out", help="output directory (dataset/, summary.json, PNG plots)")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    p.set_defaults(func=run_simulate)


def run(rig, bushings, duration, friction, overrides, cutoff_hz, out, seed=0, plots=True, pads="separate"):
    """Shared by ``calib simulate`` and ``calib data generate RIG``: returns the summary document."""
    from calib.data.dataset import save_dataset
    from calib.jsonout import to_json_ready
    from calib.data.rig_sim import trajectory_dataset
    from calib.data.processing import stick_slip_from_rod_force
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.spec.load import load_rig
    from model.rig.sim.analysis import caliper_spectrum, stick_slip
    from model.rig.sim.simulate import simulate_rig
    from model.rig.compile.statics import breakaway_wire_force

    spec = load_rig(rig, bushings)
    model = compile_rig(spec, overrides)
    law = rig_friction_law(model.spec, friction, model.effects)
    traj = simulate_rig(model, duration, law, cutoff_hz=cutoff_hz, pads=pads)
    ss = stick_slip(traj)
    spectrum = caliper_spectrum(traj)
    brk = breakaway_wire_force(model)
    f = ss.disc.frequency_hz
    doc = {"rig": str(spec.path), "bushings": spec.bushing_set, "overrides": overrides, "friction": friction,
           "law": repr(law), "pads": pads, "duration_s": duration, "cutoff_hz": cutoff_hz, "reduced_coordinates": traj.rig.m,
           "solver": traj.solver, "wall_time_s": traj.wall_time_s, "pressure_pa": traj.pressure,
           "drive_speed_m_per_s": traj.rig.speed,
           "stick_slip": ss.summary(),
           "stick_slip_frequency_hz": f, "stick_slip_ratio": ss.disc.stick_slip_ratio,
           "stick_slip_frequency_rod_force_hz": ss.force.frequency_hz,
           "stick_slip_ratio_rod_force": ss.force.stick_slip_ratio,
           "note": ("stick_slip_* from the disc-vs-caliper slip velocity (gross slips above 2 mm/s); the rod-force "
                    "analysis can count structural ringing (+-100 N at 30-50 Hz) as extra drops"),
           "thesis": THESIS,
           "deviation_from_adams": None if f is None else f / THESIS["adams_f_ss_hz"] - 1,
           "deviation_from_rig": None if f is None else f / THESIS["rig_f_ss_hz"] - 1,
           "rod_force_after_transient_n": {"max": float(traj.wire_tension[traj.t > 0.5 * traj.t[-1]].max()),
                                           "min": float(traj.wire_tension[traj.t > 0.5 * traj.t[-1]].min())},
           "breakaway_wire_force_n": {"gross": brk.gross, "first_pad": brk.first_pad},
           "caliper_z_spectrum": {"channel": spectrum.channel, "resolution_hz": spectrum.resolution_hz,
                                  "window_s": spectrum.window,
                                  "peaks": [{"frequency_hz": a, "amplitude_m_per_s2": b} for a, b in spectrum.peaks]},
           "files": {}}
    if out:
        d = Path(out)
        d.mkdir(parents=True, exist_ok=True)
        ds = trajectory_dataset(traj, model.spec, seed=seed, provenance={"friction": friction})
        save_dataset(ds, d / "dataset")
        doc["files"]["dataset"] = str(d / "dataset")
        back = stick_slip_from_rod_force(ds)
        doc["dataset_stick_slip_frequency_rod_force_hz"] = back.frequency_hz
        if plots:
            from model.rig.plots import sim as P

            doc["files"]["time_histories"] = str(P.plot_time_histories(traj, d / "time_histories.png"))
            doc["files"]["angular_velocities"] = str(P.plot_angular_velocities(traj, d / "angular_velocities.png"))
            doc["files"]["phase_plot"] = str(P.plot_phase(traj, d / "phase_plot.png", result=ss.force))
            doc["files"]["caliper_z_spectrum"] = str(P.plot_spectrum(spectrum, d / "caliper_z_spectrum.png"))
        doc["files"]["summary"] = str(d / "summary.json")
        (d / "summary.json").write_text(json.dumps(to_json_ready(doc), indent=2))
    return to_json_ready(doc)


def run_simulate(args: argparse.Namespace) -> int:
    from calib.cli import emit
    from calib.commands.rig import parse_overrides

    duration = _q(args.duration, "s", "--duration")
    cutoff = _q(args.cutoff, "Hz", "--cutoff")
    doc = run(args.rig, args.bushings, duration, args.friction, parse_overrides(args.overrides), cutoff, args.out,
              seed=args.seed, pads=args.pads)
    ss, sf = doc["stick_slip"]["disc_vs_caliper"], doc["stick_slip"]["rod_force"]
    lines = [f"{doc['rig']} ({doc['bushings']} bushings, {args.friction}, {args.pads} pads): {duration:g} s in "
             f"{doc['wall_time_s']:.3g} s ({doc['reduced_coordinates']} coordinates, {doc['solver']})"]
    if ss["has_stick_slip"]:
        lines.append(f"stick-slip (disc vs caliper): {ss['frequency_hz']:.4g} Hz (thesis ADAMS 3.61 Hz: "
                     f"{100 * doc['deviation_from_adams']:+.1f} %, rig 3.49 Hz: {100 * doc['deviation_from_rig']:+.1f} %), "
                     f"stick:slip {ss['stick_slip_ratio']:.3g} (thesis ~9), {ss['n_cycles']} cycles")
    else:
        lines.append(f"no stick-slip of the disc: {ss['reason']}")
    lines.append(f"rod force analysis: {sf['frequency_hz']:.4g} Hz, stick:slip {sf['stick_slip_ratio']:.3g}"
                 if sf["has_stick_slip"] else f"rod force analysis: {sf['reason']}")
    rf = doc["rod_force_after_transient_n"]
    lines.append(f"rod force {rf['min']:.0f}..{rf['max']:.0f} N; break-away (statics): gross "
                 f"{doc['breakaway_wire_force_n']['gross']:.0f} N, first pad {doc['breakaway_wire_force_n']['first_pad']:.0f} N")
    lines.append("caliper z peaks: " + ", ".join(f"{p['frequency_hz']:.1f} Hz" for p in doc["caliper_z_spectrum"]["peaks"]))
    lines += [f"{k}: {v}" for k, v in doc["files"].items()]
    emit(args, doc, "\n".join(lines))
    return 0
