"""Benchmark: the exact switch-law path against today's integrator path, same process, same reduced rig.

Cases (switch law mu_s 0.34 / mu_d 0.26, the rig file's pad stick springs, 400 Hz cut-off, 12.5 kHz
output, from the static state):

* regular: 8 bar (2262 N), stiff knuckle (stiffness scale 2.717), 3 s -- wall time ratio, event
  times, rod-force f_ss (:func:`model.rig.sim.analysis.stick_slip`) and the slip-onset frequency;
* anchor: thesis-calibrated rig (irregular partial-slip regime), 4 s -- wall time ratio and how
  many events / gross cycles the two paths share before their sequences differ.

Run: ``python bench/bench_switch_exact.py [--duration 3] [--anchor-duration 4] [--repeat 3]``
(BLAS limited to one thread; the exact path is timed as the best of ``--repeat`` runs, each building
its phases from scratch, the integrator once).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from model.friction import SwitchLaw  # noqa: E402
from model.rig.compile import compile_rig  # noqa: E402
from model.rig.spec.load import load_rig  # noqa: E402
from model.rig.sim.analysis import stick_slip  # noqa: E402
from model.rig.sim.reduce import reduce_rig  # noqa: E402
from model.rig.sim.simulate import simulate_rig  # noqa: E402

LAW = SwitchLaw(mu_s=0.34, mu_k=0.26)


def _timed(fn, repeat=1):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def _onset_frequency(traj, pad=0):
    t = np.array([t for t, i, k in traj.events if k == "slip" and i == pad])
    return 1.0 / np.diff(t[t > 0.3]).mean() if t[t > 0.3].size > 1 else float("nan")


def compare(name, model, duration, repeat):
    rig = reduce_rig(model, 400.0)
    exact, w_exact = _timed(lambda: simulate_rig(model, duration, LAW, reduced=rig, solver="exact"), repeat)
    integ, w_integ = _timed(lambda: simulate_rig(model, duration, LAW, reduced=rig, solver="integrator"))
    print(f"[{name}] {duration:g} s at 12.5 kHz, {rig.m} reduced coordinates, {len(exact.events)} / "
          f"{len(integ.events)} events (exact / integrator)")
    print(f"  wall: integrator {w_integ:.2f} s ({integ.n_rhs} rhs calls), exact {w_exact * 1e3:.0f} ms "
          f"({exact.n_rhs} closed-form evaluations)  ->  speed-up {w_integ / w_exact:.0f}x")
    seq_e = [(i, k) for _, i, k in exact.events]
    seq_i = [(i, k) for _, i, k in integ.events]
    same = next((j for j, (a, b) in enumerate(zip(seq_e, seq_i)) if a != b), min(len(seq_e), len(seq_i)))
    dt = np.abs(np.array([t for t, _, _ in exact.events[:same]]) - np.array([t for t, _, _ in integ.events[:same]]))
    gross = sum(1 for i, k in seq_e[:same] if k == "slip" and i == seq_e[0][0])
    print(f"  same event sequence for {same} events ({gross} cycles); event times: max |dt| {dt.max():.2e} s over them, "
          f"{dt[:max(1, same // 3)].max():.2e} s over the first third")
    fe, fi = stick_slip(exact).force, stick_slip(integ).force
    if fe.has_stick_slip and fi.has_stick_slip:
        print(f"  rod-force f_ss: exact {fe.frequency_hz:.5f} Hz, integrator {fi.frequency_hz:.5f} Hz "
              f"(diff {fe.frequency_hz / fi.frequency_hz - 1:+.2e}); slip-onset frequency {_onset_frequency(exact):.6f} / "
              f"{_onset_frequency(integ):.6f} Hz")
    print(f"  rod force max |exact - integrator| {np.max(np.abs(exact.wire_tension - integ.wire_tension)):.3g} N")
    return w_integ / w_exact


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=3.0, help="s, regular case")
    ap.add_argument("--anchor-duration", type=float, default=4.0, help="s, thesis-calibrated case")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    spec = load_rig("thesis", "thesis-calibrated")
    with threadpool_limits(1):
        regular = compile_rig(spec, {"flex.knuckle.stiffness_scale": 2.717, "chamber.force": "2262 N"})
        r1 = compare("regular: 8 bar, stiff knuckle", regular, args.duration, args.repeat)
        r2 = compare("anchor: thesis-calibrated", compile_rig(spec), args.anchor_duration, args.repeat)
    print(f"speed-up exact vs integrator: regular {r1:.0f}x, anchor {r2:.0f}x (acceptance: >= 50x)")


if __name__ == "__main__":
    main()
