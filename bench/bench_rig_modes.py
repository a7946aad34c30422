"""Benchmark: modal analysis of the compiled thesis rig vs a dense eig of the unreduced system.

Run from the repository root: ``python bench/bench_rig_modes.py``. Prints wall times (best of
``--repeat``) of (1) ``modes(model)`` on the Craig-Bampton model (the per-evaluation cost of a
calibration), (2) the same with modal truncation below 400 Hz, and (3) the baseline: every flexible
body kept with all its FE interior modes (an exact change of basis of the full FE assembly) and a
dense ``scipy.linalg.eig`` of its state matrix; plus compile times and the ratio baseline/reduced,
and what the labels cost on top of the eigen-solve (``modes`` / ``complex_modes`` of the same state,
and ``body_energies`` alone, the kinetic energy per body the label rule needs).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg as sla

from model.rig.compile import compile_rig
from model.rig.spec.load import load_rig
from model.rig.modes import body_energies, complex_modes, modes


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    spec = load_rig("thesis", "thesis-calibrated")
    t_cr, reduced = best(lambda: compile_rig(spec), args.repeat)
    t_ct, trunc = best(lambda: compile_rig(spec, truncate_hz=400.0), args.repeat)
    t_cf, full = best(lambda: compile_rig(spec, modes="all"), 1)
    t_mr, res = best(lambda: modes(reduced), args.repeat)
    t_mt, res_t = best(lambda: modes(trunc), args.repeat)
    t_eig, (_, X) = best(lambda: complex_modes(reduced.stick), args.repeat)
    t_energy, _ = best(lambda: body_energies(reduced, reduced.stick, X[:, :40]), args.repeat)

    def dense_full():
        st = full.stick
        n = st.n
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(st.M, st.K), -np.linalg.solve(st.M, st.C)]])
        return sla.eig(A, right=True)

    t_full, _ = best(dense_full, max(1, args.repeat - 2))
    lam, _ = complex_modes(full.stick)
    lam = lam[(lam.imag > 1e-6) & (-lam.real / np.abs(lam) < 1)]
    f_full = np.sort(np.abs(lam) / (2 * np.pi))
    fa, fb = res.labelled("A").frequency_hz, res.labelled("B").frequency_hz
    err = lambda f: np.min(np.abs(f_full - f)) / f   # noqa: E731
    print(f"stick DOFs: reduced {reduced.stick.n}, truncated(<400 Hz) {trunc.stick.n}, unreduced {full.stick.n}")
    print(f"compile  : reduced {t_cr*1e3:8.1f} ms   truncated {t_ct*1e3:8.1f} ms   unreduced {t_cf*1e3:8.1f} ms")
    print(f"modes    : reduced {t_mr*1e3:8.1f} ms   truncated {t_mt*1e3:8.1f} ms   baseline dense eig (unreduced) {t_full*1e3:8.1f} ms")
    print(f"ratio baseline/reduced modes: {t_full / t_mr:6.1f}x   baseline/truncated: {t_full / t_mt:6.1f}x")
    print(f"labels   : modes / its eigen-solve (complex_modes {t_eig*1e3:.1f} ms) {t_mr / t_eig:5.2f}x; kinetic energy "
          f"per body of 40 modes {t_energy*1e3:.2f} ms ({t_energy / t_mr:.1%} of modes)")
    print(f"mode A {fa:.3f} Hz, B {fb:.3f} Hz (reduced); nearest unreduced: rel. error A {err(fa):.2e}, B {err(fb):.2e}")
    print(f"truncated: A {res_t.labelled('A').frequency_hz:.3f} Hz, B {res_t.labelled('B').frequency_hz:.3f} Hz")


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):   # baselines and project code alike: one BLAS thread
        main()
