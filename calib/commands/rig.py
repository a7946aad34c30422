"""``calib modes RIG``: the stick-state (or slip-state) mode table of a rig, with mode A/B labels.

RIG is a path to a rig TOML file or the name of a packaged rig (thesis). --parameters applies a
parameter set (a file from 'calib study export', or a stored study's name); --set PATH=VALUE overrides
any parameter addressed by a path (see model.rig.spec.params), with its unit, e.g.
--set bushing.B3.k.z="900 N/mm". Every applied value is echoed.
"""
from __future__ import annotations

import argparse

from calib.progress import stderr_progress
from calib.commands._options import add_output, add_rig_value_options, echo_applied, rig_overrides
from core.errors import InputError

EXAMPLES = """examples:
  calib modes thesis
  calib modes thesis --parameters calibrated.toml --max-frequency 60
  calib modes thesis --parameters rig_4mms_8bar --set bushing.B4.k.y="600 N/mm" --plot modes.png
"""


def register(subparsers) -> None:
    p = subparsers.add_parser("modes", help="complex modes of a rig with mode A/B labels",
                              description=__doc__, epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("rig", help="rig TOML path or packaged rig name ('thesis')")
    add_rig_value_options(p, "nominal")
    p.add_argument("--state", default="stick", choices=("stick", "slip", "free"), help="linearisation (default stick)")
    p.add_argument("--max-frequency", type=float, default=200.0, metavar="HZ", help="list modes up to this frequency")
    add_output(p, "--plot", kind="file", metavar="PNG", help="write the mode A/B shapes (side view) to this PNG file")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=run_modes)


def run_modes(args: argparse.Namespace) -> int:
    from calib.cli import emit
    from calib.rig_modes import rig_mode_table

    if not args.max_frequency > 0:
        raise InputError("--max-frequency", "must be > 0 Hz", args.max_frequency, "give e.g. --max-frequency 200")
    table = rig_mode_table(args.rig, args.bushings, rig_overrides(args.overrides), args.state, args.max_frequency,
                           plot=args.plot, parameters=args.parameters, si=args.si, storage=args.storage,
                           progress=stderr_progress())
    rows, result = table.rows(), table.result
    lines = echo_applied(table.applied)
    lines += [f"{table.name} ({table.bushings} bushings"
              + (f", parameter set {table.parameter_set}" if table.parameter_set else "") + f"), {result.state} state: "
              f"{len(rows)} modes <= {args.max_frequency:g} Hz; filtered {result.n_overdamped} overdamped, {result.n_rigid} rigid",
              f"{'mode':>4} {'f [Hz]':>9} {'zeta':>8} {'trans':>6} {'rot':>6}  label"]
    for r in rows:
        label = {"A": "A (translational)", "B": "B (rotational)"}.get(r["label"], "")
        lines.append(f"{r['mode']:>4} {r['frequency_hz']:9.2f} {r['damping_ratio']:8.4f} {r['translation_score']:6.2f} "
                     f"{r['rotation_score']:6.2f}  {label}")
    if table.plot:
        lines.append(f"plot: {table.plot}")
    emit(args, table.to_dict(), "\n".join(lines))
    return 0
