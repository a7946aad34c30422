"""``calib stability sdof|3dof``: linear stability of the thesis's reference models about sliding.

Prints the eigenvalues of the model linearized about sliding at ``--v-rel0`` (eq. 2.9), the
negative-damping criterion of eq. (2.5) for the SDOF, optionally a bifurcation sweep of any
parameter (Figs. 2.8, 2.9) and the parametric study of Fig. 2.7; ``--plot DIR`` writes the PNGs.
Every value given on the command line carries its unit (``--set k3="6000 N/mm"``,
``--v-rel0 "1 mm/s"``).
"""
from __future__ import annotations

import argparse
import math
from dataclasses import fields
from pathlib import Path

import numpy as np

from calib.commands._reference_common import (
    MODELS,
    UNITS,
    add_model_arguments,
    canonical,
    law_for,
    parse_overrides,
    quantity,
)
from core.errors import InputError
from model.reference import with_overrides
from core.units import to_si


def register(subparsers) -> None:
    p = subparsers.add_parser("stability", help="eigenvalues about sliding, eq. (2.5), bifurcation sweep, Fig. 2.7",
                              description=__doc__.splitlines()[0])
    add_model_arguments(p)
    p.add_argument("--v-rel0", default="1 mm/s",
                   help="sliding speed of the linearization (default 1 mm/s: the falling branch of the thesis law)")
    p.add_argument("--sweep", metavar="NAME", help="parameter to sweep for the bifurcation map")
    p.add_argument("--from", dest="sweep_from", metavar="VALUE", help="first value of the sweep, with unit")
    p.add_argument("--to", dest="sweep_to", metavar="VALUE", help="last value of the sweep, with unit")
    p.add_argument("--n", type=int, default=60, help="number of sweep values (default 60)")
    p.add_argument("--spacing", choices=("log", "linear"), default="log")
    p.add_argument("--study", metavar="NAME", help="parameter of the Fig. 2.7 study (k2, c2, ...)")
    p.add_argument("--factors", type=float, nargs="+", default=[1.0, 2.0, 4.0])
    p.add_argument("--t-end", default="1 s", help="duration of each study run (default 1 s)")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    p.add_argument("--plot", metavar="DIR", help="write PNG plots to DIR")
    p.set_defaults(func=run)


def _mode_rows(modes) -> list[dict]:
    return [{"real_part_per_s": None if modes.infinite[j] else float(lam.real),
             "imag_part_rad_per_s": None if modes.infinite[j] else float(lam.imag),
             "frequency_hz": float(modes.frequency_hz[j]),
             "damping_ratio": None if math.isnan(modes.damping_ratio[j]) else float(modes.damping_ratio[j]),
             "rigid_body": bool(modes.rigid_body[j]), "infinite": bool(modes.infinite[j])}
            for j, lam in enumerate(modes.eigenvalues)]


def run(args: argparse.Namespace) -> int:
    from calib.cli import emit
    from model.stability import negative_damping_criterion, sliding_eigenvalues

    params_type, builder = MODELS[args.model]
    params = with_overrides(params_type(), parse_overrides(args.model, args.set))
    law = law_for(args.model, args.friction)
    v_rel0 = to_si(args.v_rel0, "m/s", element="--v-rel0")
    system = builder(params)
    modes = sliding_eigenvalues(system, law, v_rel0)
    doc = {"model": args.model, "friction_law": type(law).__name__, "v_rel0_m_per_s": v_rel0,
           "parameters_si": {f.name: getattr(params, f.name) for f in fields(params)},
           "eigenvalues": _mode_rows(modes), "max_real_part_per_s": modes.max_real_part,
           "n_unstable": modes.n_unstable, "negative_damping_criterion": None, "sweep": None, "study": None,
           "plots": []}
    lines = [f"{args.model}: {type(law).__name__}, linearized about sliding at v_rel0 = {v_rel0:g} m/s",
             "  eigenvalue (1/s, rad/s)          f (Hz)    zeta"]
    for row in doc["eigenvalues"]:
        if row["infinite"]:
            lines.append("  infinite (massless coordinate)")
            continue
        tag = "  rigid body" if row["rigid_body"] else ""
        zeta = "-" if row["damping_ratio"] is None else f"{row['damping_ratio']:+.4f}"
        lines.append(f"  {row['real_part_per_s']:+12.5g} {row['imag_part_rad_per_s']:+12.5g}j "
                     f"{row['frequency_hz']:9.4g}  {zeta}{tag}")
    lines.append(f"  unstable eigenvalues: {modes.n_unstable} (max real part {modes.max_real_part:+.5g} 1/s)")
    if args.model == "sdof":
        crit = negative_damping_criterion(float(system.C[0, 0]), law, v_rel0, system.normal_force)
        doc["negative_damping_criterion"] = {
            "gamma_n_s_per_m": crit.gamma, "friction_damping_n_s_per_m": crit.friction_damping,
            "effective_damping_n_s_per_m": crit.effective_damping, "unstable": crit.unstable,
            "marginal": crit.marginal}
        lines.append(f"  eq. (2.5): gamma + N dmu/dv_rel = {crit.effective_damping:+.5g} N s/m -> "
                     f"{'unstable' if crit.unstable else 'marginal' if crit.marginal else 'stable'}")

    plots = Path(args.plot) if args.plot else None
    if plots:
        from model.stability.plots import plot_modes_complex_plane
        plot_modes_complex_plane(modes, plots / f"{args.model}_eigenvalues.png",
                                 title=f"{args.model} about sliding at {v_rel0:g} m/s")
        doc["plots"].append(str(plots / f"{args.model}_eigenvalues.png"))

    if args.sweep:
        bmap = _sweep(args, params, builder, law, v_rel0)
        doc["sweep"] = {"parameter": bmap.parameter_name, "values": bmap.parameter_values,
                        "crossings": [{"parameter_value": c.parameter, "frequency_hz": c.frequency_hz,
                                       "kind": c.kind, "direction": c.direction} for c in bmap.crossings]}
        lines.append(f"  sweep of {bmap.parameter_name} over [{bmap.parameter_values[0]:g}, "
                     f"{bmap.parameter_values[-1]:g}]: {len(bmap.crossings)} real-part zero crossings")
        lines += [f"    {c.direction} {c.kind} at {c.parameter:.6g} ({c.frequency_hz:.4g} Hz)" for c in bmap.crossings]
        if plots:
            from model.stability.plots import plot_complex_plane, plot_eigenvalue_map
            for name, fn in (("eigenvalue_map", plot_eigenvalue_map), ("complex_plane", plot_complex_plane)):
                fn(bmap, plots / f"{args.model}_{name}.png")
                doc["plots"].append(str(plots / f"{args.model}_{name}.png"))

    if args.study:
        from model.stability.study import parametric_study
        study = parametric_study(params, args.study, args.factors, law, to_si(args.t_end, "s", element="--t-end"),
                                 v_rel0=v_rel0)
        doc["study"] = study.summary()
        lines.append(f"  Fig. 2.7 study of {study.parameter} ({study.analysis}):")
        lines += [f"    x {c.factor:g}: {c.verdict}" for c in study.cases]
        if plots:
            from model.stability.plots import plot_parametric_study
            plot_parametric_study(study, plots / f"{args.model}_study_{study.parameter}.png")
            doc["plots"].append(str(plots / f"{args.model}_study_{study.parameter}.png"))
    if doc["plots"]:
        lines.append("  plots: " + ", ".join(doc["plots"]))
    emit(args, doc, "\n".join(lines))
    return 0


def _sweep(args, params, builder, law, v_rel0):
    from model.stability import bifurcation_map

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
        values = np.geomspace(lo, hi, args.n)
    else:
        values = np.linspace(lo, hi, args.n)
    build = lambda value: builder(with_overrides(params, {key: value}))  # noqa: E731
    return bifurcation_map(build, law, values, v_rel0, parameter_name=f"{key} ({UNITS[key]})")
