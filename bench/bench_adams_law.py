"""Benchmark: the eq. 5.2 (ADAMS STEP) rig run, exponential collocation (new default) against CVODES
(today's path) and against a tight-tolerance reference, in the same process on the same reduced rig.

Cases (the rig file's eq. 5.2 law mu_s 0.34 / mu_d 0.26 / v_s 0.06 / v_d 1.8 mm/s, 4 mm/s drive, 400 Hz
cut-off, 12.5 kHz output, from the static state):

* anchor: thesis-calibrated rig at its 8 bar (2200 N) -- the irregular partial-slip regime;
* regular: stiff knuckle (stiffness scale 2.717) at 8 bar on a 30 mm piston (2262 N) -- both pads slip together.

Runs per case: ``cvodes`` (today: ``solver="cvodes"``, rtol 1e-6, atol 1e-9), ``exponential`` (the new
default, same tolerances), ``reference`` (CVODES at rtol 1e-8, atol 1e-11: 100x tighter) and
``exponential/100`` (the new path 100x tighter: how far the reference itself is from converged).

Printed: CPU time (``time.process_time``) of each ``simulate_rig`` call (``exponential/100``: the new path
100x tighter, and its difference to ``exponential`` is the new path's own error estimate), speed-up cvodes / exponential;
the kernel's first-use compile cost (into an empty cache directory); the new path's cost split (modal
form and level weights, kernel, channels); and the error of cvodes and exponential against the
reference in the quantities the product uses: stick-slip frequency (disc vs caliper, the feature
``stick_slip_frequency``; and the rod-force sawtooth), stick:slip ratio, peak and trough rod force after
the transient (``peak_rod_force``), the caliper spectrum's peaks (a1z, the stick modes the sensors see),
max |error| over time of the rod force F and of a1z, and the gross slip onset times (matched in order).
Acceptance: speed-up >= 10x and every exponential error <= 1.5x the cvodes error (or below the
reference's own distance from the exponential/100 run, where the reference cannot tell).

Run: ``nice python bench/bench_adams_law.py [--duration 3] [--transient 1] [--repeat 3]`` (one BLAS thread;
cvodes and exponential timed as the least CPU of ``--repeat`` calls, the machine being shared).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from model.rig.compile import compile_rig  # noqa: E402
from model.rig.sim.analysis import caliper_spectrum, gross_slips, stick_slip  # noqa: E402
from model.rig.sim.expo import rig_lure_system  # noqa: E402
from model.rig.sim.reduce import reduce_rig  # noqa: E402
from model.rig.sim.simulate import simulate_rig  # noqa: E402
from model.rig.spec.load import load_rig  # noqa: E402
from model.solve import lure_exp  # noqa: E402

TOL = (1e-6, 1e-9)
FACTOR = 1.5


def _cpu(fn, repeat: int = 1):
    """(result, least CPU s, least wall s) over ``repeat`` calls (the machine is shared: the least is the
    run least disturbed by others)."""
    cpu, wall = np.inf, np.inf
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        cpu, wall = min(cpu, time.process_time() - c0), min(wall, time.perf_counter() - w0)
    return out, cpu, wall


def quantities(traj, transient: float) -> dict:
    """What the product reads off a run (module docstring)."""
    ss = stick_slip(traj, transient=transient)
    after = traj.t >= transient
    spec = caliper_spectrum(traj, "a1z", t_start=transient)
    onsets = gross_slips(traj)[:, 0] if traj.t[-1] > 0.5 else np.zeros(0)
    return {"f_ss disc [Hz]": ss.disc.frequency_hz if ss.disc.has_stick_slip else np.nan,
            "f_ss rod force [Hz]": ss.force.frequency_hz if ss.force.has_stick_slip else np.nan,
            "stick:slip disc [-]": ss.disc.stick_slip_ratio if ss.disc.has_stick_slip else np.nan,
            "peak rod force [N]": float(traj.wire_tension[after].max()),
            "trough rod force [N]": float(traj.wire_tension[after].min()),
            "a1z spectrum peaks [Hz]": np.array(sorted(f for f, _ in spec.peaks[:3])),
            "onsets": onsets, "F": traj.wire_tension, "a1z": traj.column("a1z")}


def errors(q: dict, ref: dict) -> dict:
    out = {}
    for key in ("f_ss disc [Hz]", "f_ss rod force [Hz]", "stick:slip disc [-]", "peak rod force [N]",
                "trough rod force [N]"):
        out[key] = abs(q[key] - ref[key])
    a, b = q["a1z spectrum peaks [Hz]"], ref["a1z spectrum peaks [Hz]"]
    out["a1z spectrum peaks [Hz]"] = float(np.abs(a - b).max()) if a.size == b.size and a.size else np.nan
    out["max |F error| [N]"] = float(np.abs(q["F"] - ref["F"]).max())
    out["max |a1z error| [m/s^2]"] = float(np.abs(q["a1z"] - ref["a1z"]).max())
    n = min(q["onsets"].size, ref["onsets"].size)
    out["slip onsets max |dt| [s]"] = float(np.abs(q["onsets"][:n] - ref["onsets"][:n]).max()) if n else np.nan
    out["slip onsets count diff"] = abs(q["onsets"].size - ref["onsets"].size)
    return out


def compile_cost() -> float:
    """Wall time of the kernel's first use on a machine without the cached library (compile + load)."""
    old = os.environ.get("CREEPGROAN_CACHE")
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["CREEPGROAN_CACHE"] = tmp
        lure_exp.kernel.cache_clear()
        t0 = time.perf_counter()
        lure_exp.kernel()
        cost = time.perf_counter() - t0
        lure_exp.kernel.cache_clear()
    if old is None:
        os.environ.pop("CREEPGROAN_CACHE")
    else:
        os.environ["CREEPGROAN_CACHE"] = old
    lure_exp.kernel()   # the user's cache, as every later call sees it
    return cost


def split(rig, law, duration, repeat):
    """CPU of the new path's parts: modal form + level weights, kernel."""
    grid = np.arange(int(np.floor(duration * 12_500 + 1e-9)) + 1) / 12_500
    solver, setup, _ = _cpu(lambda: lure_exp.LureSolver(rig_lure_system(rig, law), grid[1]), repeat)
    run, kernel_cpu, _ = _cpu(lambda: solver.run(np.zeros(2 * rig.m), grid.size, *TOL), repeat)
    return setup, kernel_cpu, run


def compare(name, model, duration, transient, repeat, rows):
    rig = reduce_rig(model, 400.0)
    law = model.friction_law
    runs = {}
    for label, kw in (("cvodes", dict(solver="cvodes", rtol=TOL[0], atol=TOL[1])),
                      ("exponential", dict(rtol=TOL[0], atol=TOL[1])),
                      ("reference", dict(solver="cvodes", rtol=TOL[0] / 100, atol=TOL[1] / 100)),
                      ("exponential/100", dict(rtol=TOL[0] / 100, atol=TOL[1] / 100))):
        timed = repeat if label in ("cvodes", "exponential") else 1
        traj, cpu, wall = _cpu(lambda: simulate_rig(model, duration, reduced=rig, **kw), timed)
        runs[label] = (traj, cpu, wall, quantities(traj, transient))
    ref = runs["reference"][3]
    print(f"\n[{name}] {duration:g} s at 12.5 kHz, {rig.m} reduced coordinates, transient {transient:g} s")
    for label, (traj, cpu, wall, _) in runs.items():
        print(f"  {label:16s} CPU {cpu:7.2f} s  wall {wall:7.2f} s  ({traj.solver}, {traj.n_rhs} rhs / Newton iterations)")
    speedup = runs["cvodes"][1] / runs["exponential"][1]
    setup, kernel_cpu, run = split(rig, law, duration, repeat)
    total = runs["exponential"][1]
    print(f"  speed-up cvodes / exponential (least CPU of {repeat}, whole simulate_rig call): {speedup:.1f}x")
    print(f"  exponential cost: modal form + level weights {setup:.3f} s, kernel {kernel_cpu:.3f} s "
          f"({run.steps} steps, {run.rejected} rejected, {run.newton_failures} Newton failures, "
          f"{run.newton_iterations / max(run.steps, 1):.1f} Newton iterations per step, "
          f"{1e6 * kernel_cpu / max(run.steps, 1):.1f} us per step), channels and the rest "
          f"{max(total - setup - kernel_cpu, 0.0):.3f} s")
    e_old = errors(runs["cvodes"][3], ref)
    e_new = errors(runs["exponential"][3], ref)
    e_floor = errors(runs["exponential/100"][3], ref)
    e_self = errors(runs["exponential"][3], runs["exponential/100"][3])
    print(f"  {'quantity':28s} {'reference':>12s} {'|cvodes-ref|':>13s} {'|expo-ref|':>12s} "
          f"{'|expo/100-ref|':>14s} {'|expo-expo/100|':>15s} {'ratio':>7s}  verdict")
    ok = True
    for key in e_old:
        value = ref.get(key, "")
        shown = (f"{value:12.6g}" if np.isscalar(value) else f"{np.array2string(np.asarray(value), precision=2):>12s}"
                 ) if key in ref else f"{'':12s}"
        ratio = e_new[key] / e_old[key] if e_old[key] > 0 else (0.0 if e_new[key] == 0 else np.inf)
        # where the reference's own distance from the converged (exponential/100) run exceeds the cvodes
        # error, the reference cannot rank the two: judged against that floor instead
        fine = bool(e_new[key] <= FACTOR * max(e_old[key], e_floor[key]) or np.isnan(e_old[key]))
        ok &= fine
        print(f"  {key:28s} {shown} {e_old[key]:13.3g} {e_new[key]:12.3g} {e_floor[key]:14.3g} {e_self[key]:15.3g} "
              f"{ratio:7.2f}  "
              f"{'ok' if fine else 'WORSE'}")
    rows.append((name, speedup, ok))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=3.0, help="s")
    ap.add_argument("--transient", type=float, default=1.0, help="s, skipped by the cycle analyses")
    ap.add_argument("--repeat", type=int, default=3, help="timed calls of cvodes and exponential (least CPU)")
    args = ap.parse_args()
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} (1/5/15 min), "
          f"{os.cpu_count()} cores")
    print(f"kernel compile on first use (empty cache): {compile_cost():.2f} s wall")
    spec = load_rig("thesis", "thesis-calibrated")
    rows = []
    compare("anchor: thesis-calibrated, 8 bar", compile_rig(spec), args.duration, args.transient, args.repeat, rows)
    compare("regular: stiff knuckle, 2262 N", compile_rig(spec, {"flex.knuckle.stiffness_scale": 2.717,
                                                                   "chamber.force": "2262 N"}),
            args.duration, args.transient, args.repeat, rows)
    print()
    for name, speedup, ok in rows:
        print(f"{name}: speed-up {speedup:.1f}x (acceptance >= 10x: {'met' if speedup >= 10 else 'NOT met'}); "
              f"accuracy {'no worse than cvodes (x' + str(FACTOR) + ')' if ok else 'WORSE than cvodes somewhere'}")


if __name__ == "__main__":
    with threadpool_limits(1, user_api="blas"):
        main()
