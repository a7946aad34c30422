"""The reduced rig with eq. 5.2 (ADAMS STEP) pad friction by exponential collocation (solver "exponential").

The rig is linear except three scalar forces: the wire's slack correction (the wire cannot push,
``T = raw + max(-raw, 0)``) and one friction force per pad, ``-mu(u_i) max(N_i, 0)`` along ``w_i``. So it is
a :class:`~model.solve.lure_exp.LureSystem`: ``A`` is the free structure with the taut wire (``K + k_w g g^T``,
``C + c_w g g^T``), the inputs act on the accelerations through the wire row and the pad rows, the outputs
are the raw wire tension, the pad slip velocities and the raw pad normal forces. Same equations as
:class:`model.rig.sim.smooth.SmoothEquations` (friction along the sliding direction; the speed floor of
1e-12 m/s that keeps the casadi expression differentiable is not needed here: ``mu`` is odd).
"""
from __future__ import annotations

import time

import numpy as np

from core.errors import InputError
from model.friction import AdamsStepLaw
from model.rig.sim.reduce import ReducedRig
from model.rig.sim.result import SolverOutput
from model.solve.lure_exp import LureSolver, LureSystem


def rig_lure_system(rig: ReducedRig, law: AdamsStepLaw) -> LureSystem:
    """The reduced rig with ``law`` as a Lur'e system (module docstring)."""
    if not isinstance(law, AdamsStepLaw):
        raise InputError("friction law", "must be eq. 5.2 (AdamsStepLaw) for the exponential solver",
                         type(law).__name__, "use solver='cvodes' for other smooth laws")
    m, nc = rig.m, rig.n_contacts
    g = rig.wire_g
    Z, I = np.zeros((m, m)), np.eye(m)
    A = np.block([[Z, I], [-(rig.K + rig.wire_k * np.outer(g, g)), -(rig.C + rig.wire_c * np.outer(g, g))]])
    zero = np.zeros(m)
    b0 = np.concatenate([zero, rig.f0 + g * (rig.wire_k * rig.elongation0 + rig.wire_c * rig.speed)])
    b1 = np.concatenate([zero, g * rig.wire_k * rig.speed])
    B = np.zeros((2 * m, 1 + nc))
    B[m:, 0] = g
    B[m:, 1:] = rig.w.T
    C = np.vstack([np.concatenate([-rig.wire_k * g, -rig.wire_c * g])]
                  + [np.concatenate([zero, rig.w[i]]) for i in range(nc)]
                  + [np.concatenate([rig.k_n[i] * rig.g[i], rig.c_n[i] * rig.g[i]]) for i in range(nc)])
    d0 = np.concatenate([[rig.wire_k * rig.elongation0 + rig.wire_c * rig.speed], np.zeros(nc), rig.normal_force])
    d1 = np.concatenate([[rig.wire_k * rig.speed], np.zeros(2 * nc)])
    return LureSystem(A=A, b0=b0, b1=b1, B=B, C=C, d0=d0, d1=d1,
                      law=np.array([law.mu_s, law.mu_d, law.v_s, law.v_d], float))


def simulate_exponential_rig(rig: ReducedRig, law: AdamsStepLaw, grid: np.ndarray, rtol: float,
                             atol: float) -> SolverOutput:
    """The run on the uniform output ``grid`` (n,) s from the static state (``q = q' = 0``)."""
    start = time.perf_counter()
    dt = float(grid[1] - grid[0])
    solver = LureSolver(rig_lure_system(rig, law), dt)
    run = solver.run(np.zeros(2 * rig.m), grid.size, rtol, atol)
    wall = time.perf_counter() - start
    system, m, nc = solver.system, rig.m, rig.n_contacts
    q, qd = run.X[:, :m], run.X[:, m:]
    # accelerations from the run's own inputs: the rows of x' = A x + b0 + b1 t + B psi for q''
    qdd = run.X @ system.A[m:].T + system.b0[m:] + np.outer(grid, system.b1[m:]) + run.U @ system.B[m:].T
    tension = run.Y[:, 0] + run.U[:, 0]                   # raw + max(-raw, 0) = max(raw, 0)
    normal = np.maximum(run.Y[:, 1 + nc:], 0.0)
    return SolverOutput(np.ascontiguousarray(q), np.ascontiguousarray(qd), qdd, run.U[:, 1:], normal, tension,
                        "exponential", wall, run.newton_iterations)
