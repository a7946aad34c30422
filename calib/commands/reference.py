"""``calib reference sdof|3dof``: run a thesis reference model and summarise its stick-slip.

Integrates the SDOF mass on belt (section 2.2.1) or the 3-DOF drivetrain (Appendix B) with the
chosen friction law: the switch law event-driven (exact stick and slip phases), a smooth law with the
stiff integrator. Prints the stick-slip summary (frequency, stick:slip ratio, spread, slip
amplitude, or why there is none); ``--plot DIR`` writes time histories, the phase plot, the
friction curve and the eigenvalue map about sliding.
"""
from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path

import numpy as np

from calib.commands._reference_common import (
    MODELS,
    add_model_arguments,
    law_for,
    parse_overrides,
)
from signals.stickslip import analyze_relative_velocity
from model.friction import SwitchLaw
from model.reference import with_overrides
from model.solve import simulate_regularized, simulate_switch
from core.units import to_si

DEFAULT_DURATION = {"sdof": "2 s", "3dof": "1 s"}
# dof whose displacement is the phase plot's abscissa: the slider (SDOF), the brake m3 (3-DOF, Fig. 2.7)
PHASE_DOF = {"sdof": 0, "3dof": 2}


def register(subparsers) -> None:
    p = subparsers.add_parser("reference", help="run the thesis's SDOF or 3-DOF stick-slip model",
                              description=__doc__.splitlines()[0])
    add_model_arguments(p)
    p.add_argument("--duration", help="simulated time (default 2 s SDOF, 1 s 3-DOF)")
    p.add_argument("--stick-tolerance", default="1 mm/s",
                   help="|v_rel| below which a smooth law counts as stick (default 1 mm/s, as ssmetrics.m)")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    p.add_argument("--plot", metavar="DIR", help="write PNG plots to DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from calib.cli import emit

    params_type, builder = MODELS[args.model]
    params = with_overrides(params_type(), parse_overrides(args.model, args.set))
    law = law_for(args.model, args.friction)
    duration = to_si(args.duration or DEFAULT_DURATION[args.model], "s", element="--duration")
    system = builder(params)
    if isinstance(law, SwitchLaw):
        trajectory = simulate_switch(system, law, duration)
        tolerance = 1e-9  # the switch model's stick is exact (v_rel = 0); any tiny band finds it
    else:
        trajectory = simulate_regularized(system, law, duration)
        tolerance = to_si(args.stick_tolerance, "m/s", element="--stick-tolerance")
    dof = PHASE_DOF[args.model]
    result = analyze_relative_velocity(trajectory.t, trajectory.v_rel, tolerance, position=trajectory.x[:, dof])
    doc = {"model": args.model, "friction_law": type(law).__name__,
           "friction_parameters": {f.name: getattr(law, f.name) for f in fields(law)},
           "parameters_si": {f.name: getattr(params, f.name) for f in fields(params)},
           "duration_s": duration, "solver": trajectory.solver, "wall_time_s": trajectory.wall_time_s,
           "rhs_evaluations": trajectory.n_rhs, "stick_tolerance_m_per_s": tolerance,
           "transitions": [{"time_s": t, "kind": kind} for t, kind in trajectory.events],
           "stick_slip": result.summary(), "plots": []}
    lines = [f"{args.model} with {type(law).__name__}: {duration:g} s by {trajectory.solver} in "
             f"{trajectory.wall_time_s:.3f} s ({trajectory.n_rhs} right-hand-side calls), "
             f"{len(trajectory.events)} stick/slip transitions"]
    if result.has_stick_slip:
        lines += [f"  stick-slip frequency  {result.frequency_hz:.5g} Hz over {result.n_cycles} cycles "
                  f"(spread {result.period_spread:.2g})",
                  f"  stick:slip time       {result.stick_slip_ratio:.4g} : 1",
                  f"  slip amplitude        {result.slip_velocity_amplitude:.4g} m/s peak |v_rel|, "
                  f"{result.displacement_amplitude:.4g} m half range of {system.dof_names[dof]}"]
    else:
        lines.append(f"  no stick-slip: {result.reason}")
    if args.plot:
        from calib.plots.reference import plot_reference_run
        doc["plots"] = [str(p) for p in plot_reference_run(Path(args.plot), args.model, system, law, trajectory, dof)]
        lines.append("  plots: " + ", ".join(doc["plots"]))
    emit(args, doc, "\n".join(lines))
    return 0


def sliding_speed_for_map(trajectory) -> float:
    """A sliding speed on the falling branch for the eigenvalue map: the median |v_rel| in slip (m/s)."""
    slip = np.abs(trajectory.v_rel[~trajectory.stick])
    return float(np.median(slip)) if slip.size else 1e-3
