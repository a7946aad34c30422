"""``calib modes RIG``: the stick-state (or slip-state) mode table of a rig, with mode A/B labels.

RIG is a path to a rig TOML file or the name of a packaged rig (``thesis``). ``--set PATH=VALUE``
overrides any parameter addressed by a path (see :mod:`model.rig.spec.params`), e.g.
``--set bushing.B3.k.z="900 N/mm"``; a bare number only for a dimensionless path.
"""
from __future__ import annotations

import argparse

from calib.commands._options import output_path, rig_overrides
from core.errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser("modes", help="complex modes of a rig with mode A/B labels",
                              description=__doc__.splitlines()[0])
    p.add_argument("rig", help="rig TOML path or packaged rig name ('thesis')")
    p.add_argument("--bushings", default="nominal", help="bushing set: nominal | thesis-calibrated (default nominal)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="parameter override, repeatable (e.g. body.caliper.mass='3 kg')")
    p.add_argument("--state", default="stick", choices=("stick", "slip", "free"), help="linearisation (default stick)")
    p.add_argument("--max-frequency", type=float, default=200.0, metavar="HZ", help="list modes up to this frequency")
    p.add_argument("--plot", metavar="PNG", help="write the mode A/B shapes (side view) to this PNG file")
    p.add_argument("--json", action="store_true", help="print one JSON document")
    p.set_defaults(func=run_modes)


def run_modes(args: argparse.Namespace) -> int:
    from calib.cli import emit
    from calib.rig_modes import rig_mode_table

    if not args.max_frequency > 0:
        raise InputError("--max-frequency", "must be > 0 Hz", args.max_frequency, "give e.g. --max-frequency 200")
    output_path(args.plot, "--plot", kind="file")
    table = rig_mode_table(args.rig, args.bushings, rig_overrides(args.overrides), args.state, args.max_frequency,
                           plot=args.plot)
    rows, result = table.rows(), table.result
    lines = [f"{table.name} ({table.bushings} bushings), {result.state} state: "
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
