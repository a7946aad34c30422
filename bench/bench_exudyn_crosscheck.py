"""Benchmark and table: the project's stick-state modes vs the exudyn build of the same rig spec.

Run from the repository root: ``python bench/bench_exudyn_crosscheck.py [--bushings nominal]
[--driven 2.5]``. Prints the modes below 200 Hz side by side (project, exudyn small-motion, exudyn
preloaded tangent with the joint reaction geometric stiffness), their MAC at the sensors, and the
wall times of each route, with the ratio exudyn / project in the same run. ``--driven S`` adds an
exudyn driven run of S s (wire pulled at the drive speed, bristle friction at the pads) and prints
its stick-slip frequency.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from core.errors import EvaluationFailure
from model.rig.compile import compile_rig
from model.rig.crosscheck.build import build_exudyn_rig
from model.rig.crosscheck.modes import exudyn_modes, pair_modes, solve_static
from model.rig.spec.load import load_rig
from model.rig.modes import modes
from model.rig.spec.params import with_values


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bushings", default="thesis-calibrated", choices=["nominal", "thesis-calibrated"])
    ap.add_argument("--driven", type=float, default=0.0, help="duration (s) of an exudyn driven run; 0: none")
    ap.add_argument("--step", type=float, default=5e-4, help="time step (s) of the driven run")
    ap.add_argument("--bristle", type=float, default=1e8, help="bristle stiffness N/m of the driven run")
    ap.add_argument("--law", default="adams", choices=["adams", "switch"], help="pad friction of the driven run")
    ap.add_argument("--preload", default="200 N", help="static wire tension at the start of the driven run")
    args = ap.parse_args()
    spec = load_rig("thesis", args.bushings)

    t = time.perf_counter()
    model = compile_rig(spec)
    t_compile = time.perf_counter() - t
    t = time.perf_counter()
    proj = modes(model, "stick", f_max_hz=200.0)
    t_modes = time.perf_counter() - t

    t = time.perf_counter()
    rig = build_exudyn_rig(spec)
    t_build = time.perf_counter() - t
    static = solve_static(rig)
    small = exudyn_modes(rig, static, "small_motion", f_max_hz=210.0)
    pre = exudyn_modes(rig, static, "static+joints", f_max_hz=210.0)
    t = time.perf_counter()
    exudyn_modes(rig, static, "static+joints", f_max_hz=210.0)
    t_pre = time.perf_counter() - t
    p_small, p_pre = pair_modes(proj, small), pair_modes(proj, pre)

    print(f"rig 'thesis', bushings {args.bushings}: stick-state modes below 200 Hz")
    print(f"{'#':>2} {'project Hz':>11} {'zeta':>7} {'exudyn Hz':>11} {'diff':>10} {'MAC':>8} "
          f"{'preloaded Hz':>13} {'diff':>8} {'MAC':>7} label")
    for i, m in enumerate(proj.modes[:len(p_small.mac)]):
        pre_cols = (f"{p_pre.frequency_exudyn_hz[i]:13.3f} {100 * p_pre.relative_difference[i]:+7.2f}% {p_pre.mac[i]:7.4f}"
                    if i < len(p_pre.mac) else "")
        print(f"{i + 1:2d} {m.frequency_hz:11.4f} {m.damping_ratio:7.4f} {p_small.frequency_exudyn_hz[i]:11.4f} "
              f"{100 * p_small.relative_difference[i]:+9.2e}% {p_small.mac[i]:8.5f} {pre_cols} {m.label}")
    print(f"static (exudyn): penetration {1e3 * np.mean(list(static.penetration.values())):.5f} mm "
          f"(project {1e3 * np.mean([c.penetration for c in model.contacts]):.5f} mm), wire tension {static.wire_tension:.1f} N")
    t_proj = t_compile + t_modes
    t_exu = t_build + static.wall_time_s + small.wall_time_s
    print(f"wall time project: compile {t_compile:.3f} s + modes {t_modes:.3f} s = {t_proj:.3f} s")
    print(f"wall time exudyn:  build {t_build:.3f} s + static {static.wall_time_s:.3f} s + eigenvalues "
          f"{small.wall_time_s:.3f} s = {t_exu:.3f} s  (ratio exudyn/project {t_exu / t_proj:.2f}); "
          f"preloaded tangent incl. joint geometric stiffness {t_pre:.3f} s")

    if args.driven > 0:
        from model.rig.crosscheck.drive import simulate_driven

        s2 = with_values(spec, {"wire.preload": args.preload})
        rig2 = build_exudyn_rig(s2)
        try:
            run = simulate_driven(rig2, solve_static(rig2), duration=args.driven, step=args.step, law=args.law,
                                  bristle_stiffness=args.bristle, bristle_damping=1e4 * (args.bristle / 1e8) ** 0.5)
        except EvaluationFailure as exc:
            print(f"exudyn driven run failed: {exc}")
            return 0
        ss = run.stick_slip
        print(f"exudyn driven run {args.driven} s (step {args.step} s, start at {args.preload}): wall {run.wall_time_s:.1f} s "
              f"({run.wall_time_s / args.driven:.1f} s per simulated s); stick-slip: {ss.reason}")
        if ss.has_stick_slip:
            print(f"  f_ss {ss.frequency_hz:.3f} Hz over {ss.n_cycles} cycles, stick:slip {ss.stick_slip_ratio}, "
                  f"force drop {ss.force_drop:.0f} N, period spread {ss.period_spread:.3f}")
        print(f"  max pad friction / (mu_s N) = {run.friction_overshoot:.3f}")
    return 0


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):   # baselines and project code alike: one BLAS thread
        raise SystemExit(main())
