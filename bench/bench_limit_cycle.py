"""Benchmark: f_ss and its gradient from the limit cycle against finite differences of today's transient.

Case: thesis-calibrated bushings, separate pads, the rig file's stick springs, switch law mu_s 0.34,
mu_d 0.3 (a stable period-1 orbit; with the file's 0.26 the orbit is unstable and the run irregular),
400 Hz cut-off. Printed:

* the orbit (period, f_ss, multipliers) and d f_ss / dp for bushing.B1.k.z, friction.mu_s,
  friction.mu_d, contact_law.tangential_stiffness and drive.speed by the implicit function theorem,
  against central finite differences of the orbit (Newton from the nominal orbit, same basis, relative
  step 1e-4): the acceptance is 1e-4 relative;
* today's way: f_ss of a 3 s driven run (integrator switch path, rod-force analysis) at mu_d and at
  mu_d * 0.998, and the cost of one gradient by central differences of such runs (2 runs per
  parameter, timed from one run in this process), against the orbit's f_ss and gradient cost.

Run: ``python bench/bench_limit_cycle.py`` (BLAS limited to one thread).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from model.friction import SwitchLaw  # noqa: E402
from model.rig.compile import compile_rig  # noqa: E402
from model.rig.spec.load import load_rig  # noqa: E402
from model.rig.orbit.sensitivity import stick_slip_orbit  # noqa: E402
from model.rig.spec.params import get_parameter, with_values  # noqa: E402
from model.rig.sim.analysis import stick_slip  # noqa: E402
from model.rig.sim.reduce import reduce_rig  # noqa: E402
from model.rig.sim.simulate import simulate_rig  # noqa: E402

PARAMETERS = ("bushing.B1.k.z", "friction.mu_s", "friction.mu_d", "contact_law.tangential_stiffness", "drive.speed")


def main() -> None:
    spec = with_values(load_rig("thesis", "thesis-calibrated"), {"friction.mu_d": 0.3})
    with threadpool_limits(1):
        P = reduce_rig(compile_rig(spec), 400.0).P
        t0 = time.perf_counter()
        stick_slip_orbit(spec, basis=P)
        w_orbit = time.perf_counter() - t0
        t0 = time.perf_counter()
        lc = stick_slip_orbit(spec, derivatives=PARAMETERS, basis=P)
        w_grad = time.perf_counter() - t0
        print(f"orbit: {lc.status}, period {lc.period_s:.9f} s, f_ss {lc.frequency_hz:.9f} Hz, stick:slip (pads) "
              f"{lc.stick_slip_ratio:.2f}, rod force {lc.rod_force_trough:.1f}..{lc.rod_force_peak:.1f} N, "
              f"|multipliers| {np.round(np.abs(lc.multipliers[:4]), 4).tolist()}; Newton residual {lc.residual:.1e}")
        print(f"cost: orbit from the static state {w_orbit:.2f} s; orbit + 5 derivatives {w_grad:.2f} s")
        print(f"{'parameter':36s} {'d f_ss/dp (IFT)':>16s} {'central FD of orbit':>20s} {'rel. diff':>10s} {'(p/f) df/dp':>11s}")
        worst = 0.0
        t0 = time.perf_counter()
        for path in PARAMETERS:
            p0, _ = get_parameter(spec, path)
            h = 1e-4 * abs(p0)
            f = [stick_slip_orbit(spec, {path: p0 + s * h}, basis=P, start=lc).frequency_hz for s in (1, -1)]
            fd = (f[0] - f[1]) / (2 * h)
            g = lc.frequency_gradient[path]
            worst = max(worst, abs(g / fd - 1))
            print(f"{path:36s} {g:16.9e} {fd:20.9e} {g / fd - 1:10.1e} {g * p0 / lc.frequency_hz:11.4f}")
        w_fd_orbit = time.perf_counter() - t0
        print(f"worst relative difference {worst:.1e} (acceptance 1e-4); FD of the orbit took {w_fd_orbit:.1f} s")
        model = compile_rig(spec)
        rig = reduce_rig(model, 400.0)
        law = SwitchLaw(spec.friction.mu_s, spec.friction.mu_d)
        t0 = time.perf_counter()
        run = simulate_rig(model, 3.0, law, reduced=rig, solver="integrator")
        w_run = time.perf_counter() - t0
        run2 = simulate_rig(model, 3.0, SwitchLaw(spec.friction.mu_s, spec.friction.mu_d * 0.998), reduced=rig,
                            solver="integrator")
        f1, f2 = stick_slip(run).force, stick_slip(run2).force
        lc2 = stick_slip_orbit(spec, {"friction.mu_d": spec.friction.mu_d * 0.998}, basis=P, start=lc)
        print(f"today's f_ss (3 s integrator run, rod force): {f1.frequency_hz} Hz (spread {f1.period_spread:.3f}) at mu_d, "
              f"{f2.frequency_hz} Hz at mu_d * 0.998; orbit {lc.frequency_hz:.6f} -> {lc2.frequency_hz:.6f} Hz "
              f"(IFT predicts {lc.frequency_hz - 0.002 * spec.friction.mu_d * lc.frequency_gradient['friction.mu_d']:.6f})")
        fd_today = w_run * (1 + 2 * len(PARAMETERS))
        print(f"gradient cost: today's central FD of 3 s runs ~{fd_today:.0f} s (11 runs x {w_run:.1f} s measured), "
              f"orbit + IFT {w_grad:.1f} s  ->  {fd_today / w_grad:.0f}x")


if __name__ == "__main__":
    main()
