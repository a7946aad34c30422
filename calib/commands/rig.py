"""``calib modes RIG``: the stick-state (or slip-state) mode table of a rig, with mode A/B labels.

RIG is a path to a rig TOML file or the name of a packaged rig (thesis). --parameters applies a
parameter set (a file from 'calib study export', or a stored study's name); --set PATH=VALUE overrides
any parameter addressed by a path (see model.rig.spec.params), with its unit, e.g.
--set bushing.B3.k.z="900 N/mm". Every applied value is echoed.

Labels: mode A (translational) and B (rotational) are the rig's modes. With --reference BASE (the rig
file RIG was made from, e.g. thesis) they go to the modes whose sensor shapes match BASE's own A and B
best (MAC); without it to the largest translation / rotation share at the corner sensors. A mode with
most of its kinetic energy in bodies the reference does not have (column 'outside': the share in the
bodies BASE lacks; without --reference, in the bodies that hang on the rig: a body on one other body,
carrying no sensor, contact or load) never takes a label: it is a local resonance of those bodies. Two candidates within 0.1 (MAC or share) make a label ambiguous: the table says so and why.
"""
from __future__ import annotations

import argparse

from calib.common.progress import stderr_progress
from calib.commands._options import add_output, add_rig_value_options, echo_applied, rig_selection
from core.errors import InputError

EXAMPLES = """examples:
  calib modes thesis
  calib modes thesis --parameters calibrated.toml --max-frequency 60
  calib modes thesis --parameters rig_4mms_8bar --set bushing.B4.k.y="600 N/mm" --plot modes.png
  calib modes my_rig_with_a_bracket.toml --bushings thesis-calibrated --reference thesis
"""


def register(subparsers) -> None:
    p = subparsers.add_parser("modes", help="complex modes of a rig with mode A/B labels",
                              description=__doc__, epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("rig", help="rig TOML path or packaged rig name ('thesis')")
    add_rig_value_options(p, "nominal")
    p.add_argument("--state", default="stick", choices=("stick", "slip", "free"), help="linearisation (default stick)")
    p.add_argument("--max-frequency", type=float, default=200.0, metavar="HZ", help="list modes up to this frequency")
    add_output(p, "--plot", kind="file", metavar="PNG", help="write the mode A/B shapes (side view) to this PNG file")
    p.add_argument("--reference", metavar="BASE",
                   help="label A/B against the modes of this base rig (path or packaged name) that RIG was made from")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=run_modes)


def run_modes(args: argparse.Namespace) -> int:
    from calib.commands._options import emit
    from calib.tasks.rig_modes import rig_mode_table

    if not args.max_frequency > 0:
        raise InputError("--max-frequency", "must be > 0 Hz", args.max_frequency, "give e.g. --max-frequency 200")
    table = rig_mode_table(rig_selection(args), args.state, args.max_frequency, plot=args.plot,
                           progress=stderr_progress(), reference=args.reference)
    rows, result = table.rows(), table.result
    lines = echo_applied(table.applied)
    lines += [f"{table.name} ({table.bushings} bushings"
              + (f", parameter set {table.parameter_set}" if table.parameter_set else "") + f"), {result.state} state: "
              f"{len(rows)} modes <= {args.max_frequency:g} Hz; filtered {result.n_overdamped} overdamped, {result.n_rigid} rigid",
              f"labels against {result.reference}",
              f"{'mode':>4} {'f [Hz]':>9} {'zeta':>8} {'trans':>6} {'rot':>6} {'outside':>7}  {'most energy':<16}  label"]
    for r in rows:
        label = {"A": "A (translational)", "B": "B (rotational)"}.get(r["label"], "")
        if label and result.labels[r["label"]].ambiguous:
            label += " AMBIGUOUS"
        body, share = next(iter(r["kinetic_energy"].items()), ("-", 0.0))
        lines.append(f"{r['mode']:>4} {r['frequency_hz']:9.2f} {r['damping_ratio']:8.4f} {r['translation_score']:6.2f} "
                     f"{r['rotation_score']:6.2f} {r['foreign_energy']:7.2f}  {body[:11]:<11} {share:4.2f}  {label}")
    lines.append("outside: kinetic energy share in bodies the reference does not have ("
                 + ("bodies the base rig lacks" if table.reference_rig else "no reference rig: bodies hanging on one other body")
                 + "); above 0.5 a mode never takes a label")
    for lab, d in result.labels.items():
        if d.index is None:
            lines.append(f"no mode {lab}: {d.note}")
        elif d.ambiguous:
            lines.append(f"mode {lab} is ambiguous: {d.note}")
    if table.reference_result is not None:
        for lab, d in table.reference_result.labels.items():
            if d.index is None or d.ambiguous:
                lines.append(f"the reference's own mode {lab}: {d.note}")
    if table.plot:
        lines.append(f"plot: {table.plot}")
    emit(args, table.to_dict(), "\n".join(lines))
    return 0
