"""``calib simulate RIG``: driven stick-slip simulation of a rig; writes dataset, summary and plots.

RIG is a rig TOML path or a packaged rig name (thesis). --friction: switch (the default, the baseline
of calib.common.baseline), adams (eq. 5.2, the rig file's law), regularized (Appendix B's exponential law with the rig file's mu_s, mu_d and velocities) or
switch: Coulomb, event-driven (the pads stick exactly, or through the rig file's pad stick springs
contact_law.tangential_stiffness as an elasto-plastic stick). --parameters applies a parameter set
(a file from 'calib study export' or a stored study's name); --set overrides single values, with
their units. Every applied value is echoed.
"""
from __future__ import annotations

import argparse

from calib.common.baseline import BASELINE
from calib.common.progress import stderr_progress
from calib.commands._options import add_output, add_rig_value_options, echo_applied, positive_quantity, rig_selection, seed_option

# the friction laws of model.rig.friction.FRICTION_KINDS, written out so that registering the command
# imports no model (tests/calib/test_startup.py checks they are the same)
FRICTION = ("adams", "regularized", "switch")

EXAMPLES = """examples:
  calib simulate thesis --duration "3 s" --out out/sim
  calib simulate thesis --parameters calibrated.toml --friction adams --out out/sim_calibrated
"""


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="driven stick-slip simulation: dataset, summary, plots",
                              description=__doc__, epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("rig", help="rig TOML path or packaged rig name ('thesis')")
    add_rig_value_options(p, BASELINE.bushings)
    p.add_argument("--duration", default="3 s", help="simulated time (s), default 3 s")
    p.add_argument("--friction", default=BASELINE.friction, choices=FRICTION,
                   help=f"friction law (default {BASELINE.friction}, the baseline; adams: eq. 5.2)")
    p.add_argument("--cutoff", default=f"{BASELINE.cutoff_hz:g} Hz",
                   help=f"modal truncation of the free state (Hz), default {BASELINE.cutoff_hz:g} Hz")
    p.add_argument("--pads", default="separate", choices=("separate", "combined"),
                   help="pad contacts: separate (default) or one equivalent contact (equal sharing, eq. 4.10)")
    p.add_argument("--seed", type=seed_option(), default=0, help="sensor noise seed")
    add_output(p, "--out", help="output directory (dataset/, summary.json, PNG plots)")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    p.set_defaults(func=run_simulate)


def run_simulate(args: argparse.Namespace) -> int:
    from calib.commands._options import emit
    from calib.tasks.simulation import run_rig_simulation

    duration = positive_quantity(args.duration, "s", "--duration", args.si)
    cutoff = positive_quantity(args.cutoff, "Hz", "--cutoff", args.si)
    sim = run_rig_simulation(rig_selection(args), duration, args.friction, cutoff, args.out, seed=args.seed,
                             pads=args.pads, progress=stderr_progress())
    ss, sf = sim.stick_slip["disc_vs_caliper"], sim.stick_slip["rod_force"]
    lines = echo_applied(sim.applied)
    lines.append(f"{sim.rig} ({sim.bushings} bushings" + (f", parameter set {sim.parameter_set}" if sim.parameter_set else "")
                 + f", {args.friction}, {args.pads} pads): {duration:g} s in "
                 f"{sim.wall_time_s:.3g} s ({sim.reduced_coordinates} coordinates, {sim.solver})")
    if ss["has_stick_slip"]:
        lines.append(f"stick-slip (disc vs caliper): {ss['frequency_hz']:.4g} Hz (thesis ADAMS 3.61 Hz: "
                     f"{100 * sim.deviation_from_adams:+.1f} %, rig 3.49 Hz: {100 * sim.deviation_from_rig:+.1f} %), "
                     f"stick:slip {ss['stick_slip_ratio']:.3g} (thesis ~9), {ss['n_cycles']} cycles")
    else:
        lines.append(f"no stick-slip of the disc: {ss['reason']}")
    lines.append(f"rod force analysis: {sf['frequency_hz']:.4g} Hz, stick:slip {sf['stick_slip_ratio']:.3g}"
                 if sf["has_stick_slip"] else f"rod force analysis: {sf['reason']}")
    rf, brk = sim.rod_force_after_transient_n, sim.breakaway_wire_force_n
    lines.append(f"rod force {rf['min']:.0f}..{rf['max']:.0f} N; break-away (statics): gross "
                 f"{brk['gross']:.0f} N, first pad {brk['first_pad']:.0f} N")
    lines.append("caliper z peaks: " + ", ".join(f"{p['frequency_hz']:.1f} Hz" for p in sim.caliper_z_spectrum["peaks"]))
    lines += [f"{k}: {v}" for k, v in sim.files.items()]
    emit(args, sim.to_dict(), "\n".join(lines))
    return 0
