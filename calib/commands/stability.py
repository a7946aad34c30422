"""``calib stability sdof|3dof``: linear stability of the thesis's reference models about sliding.

Prints the eigenvalues of the model linearized about sliding at ``--v-rel0`` (eq. 2.9), the
negative-damping criterion of eq. (2.5) for the SDOF, optionally a bifurcation sweep of any
parameter (Figs. 2.8, 2.9) and the parametric study of Fig. 2.7; ``--plot DIR`` writes the PNGs.
Every value given on the command line carries its unit (``--set k3="6000 N/mm"``,
``--v-rel0 "1 mm/s"``).
"""
from __future__ import annotations

import argparse

from calib.commands._options import add_output, integer
from calib.common.limits import MAX_SWEEP_POINTS, MAX_SWEEP_POINTS_WHY
from calib.commands._options import quantity as option
from calib.commands._reference_common import add_model_arguments, canonical, parse_overrides, quantity
from core.errors import InputError


def register(subparsers) -> None:
    p = subparsers.add_parser("stability", help="eigenvalues about sliding, eq. (2.5), bifurcation sweep, Fig. 2.7",
                              description=__doc__.splitlines()[0])
    add_model_arguments(p)
    p.add_argument("--v-rel0", default="1 mm/s",
                   help="sliding speed of the linearization (default 1 mm/s: the falling branch of the thesis law)")
    p.add_argument("--sweep", metavar="NAME", help="parameter to sweep for the bifurcation map")
    p.add_argument("--from", dest="sweep_from", metavar="VALUE", help="first value of the sweep, with unit")
    p.add_argument("--to", dest="sweep_to", metavar="VALUE", help="last value of the sweep, with unit")
    p.add_argument("--n", type=integer(2, MAX_SWEEP_POINTS, MAX_SWEEP_POINTS_WHY), default=60, help="number of sweep values (default 60)")
    p.add_argument("--spacing", choices=("log", "linear"), default="log")
    p.add_argument("--study", metavar="NAME", help="parameter of the Fig. 2.7 study (k2, c2, ...)")
    p.add_argument("--factors", type=float, nargs="+", default=[1.0, 2.0, 4.0])
    p.add_argument("--t-end", default="1 s", help="duration of each study run (default 1 s)")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    add_output(p, "--plot", metavar="DIR", help="write PNG plots to DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from calib.commands._options import emit
    from calib.tasks.reference_stability import FactorStudy, stability_of_reference

    overrides = parse_overrides(args.model, args.set)
    v_rel0 = option(args.v_rel0, "m/s", "--v-rel0")
    sweep = _sweep(args) if args.sweep else None
    study = (FactorStudy(args.study, tuple(args.factors), option(args.t_end, "s", "--t-end"))
             if args.study else None)
    rep = stability_of_reference(args.model, args.friction, overrides, v_rel0, sweep=sweep, study=study,
                                 plot_dir=args.plot)
    modes = rep.modes
    lines = [f"{args.model}: {type(rep.law).__name__}, linearized about sliding at v_rel0 = {v_rel0:g} m/s",
             "  eigenvalue (1/s, rad/s)          f (Hz)    zeta"]
    for row in rep.eigenvalue_rows():
        if row["infinite"]:
            lines.append("  infinite (massless coordinate)")
            continue
        tag = "  rigid body" if row["rigid_body"] else ""
        zeta = "-" if row["damping_ratio"] is None else f"{row['damping_ratio']:+.4f}"
        lines.append(f"  {row['real_part_per_s']:+12.5g} {row['imag_part_rad_per_s']:+12.5g}j "
                     f"{row['frequency_hz']:9.4g}  {zeta}{tag}")
    lines.append(f"  unstable eigenvalues: {modes.n_unstable} (max real part {modes.max_real_part:+.5g} 1/s)")
    crit = rep.criterion
    if crit is not None:
        lines.append(f"  eq. (2.5): gamma + N dmu/dv_rel = {crit.effective_damping:+.5g} N s/m -> "
                     f"{'unstable' if crit.unstable else 'marginal' if crit.marginal else 'stable'}")
    bmap = rep.sweep
    if bmap is not None:
        lines.append(f"  sweep of {bmap.parameter_name} over [{bmap.parameter_values[0]:g}, "
                     f"{bmap.parameter_values[-1]:g}]: {len(bmap.crossings)} real-part zero crossings")
        lines += [f"    {c.direction} {c.kind} at {c.parameter:.6g} ({c.frequency_hz:.4g} Hz)" for c in bmap.crossings]
    if rep.study is not None:
        lines.append(f"  Fig. 2.7 study of {rep.study.parameter} ({rep.study.analysis}):")
        lines += [f"    x {c.factor:g}: {c.verdict}" for c in rep.study.cases]
    if rep.plots:
        lines.append("  plots: " + ", ".join(rep.plots))
    emit(args, rep.to_dict(), "\n".join(lines))
    return 0


def _sweep(args):
    """The ``--sweep NAME --from V --to V --n N --spacing`` options as a :class:`~calib.tasks.reference_stability.Sweep`."""
    import numpy as np

    from calib.tasks.reference_stability import Sweep

    if args.sweep_from is None or args.sweep_to is None:
        raise InputError("--sweep", "needs --from and --to (values with units)", args.sweep,
                         'add e.g. --from "1000 N/mm" --to "10000 N/mm"')
    if args.n < 2:
        raise InputError("--n", "must be >= 2", args.n, "use e.g. --n 60")
    key = canonical(args.model, args.sweep)
    lo, hi = quantity(args.model, args.sweep, args.sweep_from), quantity(args.model, args.sweep, args.sweep_to)
    if args.spacing == "log":
        if not (lo > 0 and hi > 0):
            raise InputError("--from/--to", "must be > 0 for --spacing log", (lo, hi), "use --spacing linear")
        return Sweep(key, np.geomspace(lo, hi, args.n))
    return Sweep(key, np.linspace(lo, hi, args.n))
