"""``calib reference sdof|3dof``: run a thesis reference model and summarise its stick-slip.

Integrates the SDOF mass on belt (section 2.2.1) or the 3-DOF drivetrain (Appendix B) with the
chosen friction law: the switch law event-driven (exact stick and slip phases), a smooth law with the
stiff integrator. Prints the stick-slip summary (frequency, stick:slip ratio, spread, slip
amplitude, or why there is none); ``--plot DIR`` writes time histories, the phase plot, the
friction curve and the eigenvalue map about sliding.
"""
from __future__ import annotations

import argparse

from calib.commands._options import add_output, positive_quantity
from calib.commands._reference_common import add_model_arguments, parse_overrides

DEFAULT_DURATION = {"sdof": "2 s", "3dof": "1 s"}


def register(subparsers) -> None:
    p = subparsers.add_parser("reference", help="run the thesis's SDOF or 3-DOF stick-slip model",
                              description=__doc__.splitlines()[0])
    add_model_arguments(p)
    p.add_argument("--duration", help="simulated time (default 2 s SDOF, 1 s 3-DOF)")
    p.add_argument("--stick-tolerance", default="1 mm/s",
                   help="|v_rel| below which a smooth law counts as stick (default 1 mm/s, as ssmetrics.m)")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    add_output(p, "--plot", metavar="DIR", help="write PNG plots to DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from calib.commands._options import emit
    from calib.tasks.reference_run import run_reference

    overrides = parse_overrides(args.model, args.set)
    duration = positive_quantity(args.duration or DEFAULT_DURATION[args.model], "s", "--duration")
    tolerance = None if args.friction == "switch" else positive_quantity(args.stick_tolerance, "m/s", "--stick-tolerance")
    ref = run_reference(args.model, args.friction, overrides, duration, tolerance, plot_dir=args.plot)
    trajectory, result = ref.trajectory, ref.stick_slip
    lines = [f"{args.model} with {type(ref.law).__name__}: {duration:g} s by {trajectory.solver} in "
             f"{trajectory.wall_time_s:.3f} s ({trajectory.n_rhs} right-hand-side calls), "
             f"{len(trajectory.events)} stick/slip transitions"]
    if result.has_stick_slip:
        lines += [f"  stick-slip frequency  {result.frequency_hz:.5g} Hz over {result.n_cycles} cycles "
                  f"(spread {result.period_spread:.2g})",
                  f"  stick:slip time       {result.stick_slip_ratio:.4g} : 1",
                  f"  slip amplitude        {result.slip_velocity_amplitude:.4g} m/s peak |v_rel|, "
                  f"{result.displacement_amplitude:.4g} m half range of {ref.phase_coordinate}"]
    else:
        lines.append(f"  no stick-slip: {result.reason}")
    if args.plot:
        lines.append("  plots: " + ", ".join(ref.plots))
    emit(args, ref.to_dict(), "\n".join(lines))
    return 0
