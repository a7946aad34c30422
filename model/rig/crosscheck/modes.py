"""Static equilibrium and stick-state complex modes of the exudyn build of the rig.

Three linearisations of the exudyn system (:func:`exudyn_modes`, ``linearization=``):

- ``"small_motion"``: about the undeformed reference configuration, loads off, pad normal springs
  at the tangent of eq. (5.1) at exudyn's own static penetration. This is the linearisation
  :func:`model.rig.compile.compile_rig` makes (its K has no load-dependent term; the static solution
  only sets the contact stiffness), so the two assemblies must agree here.
- ``"static"``: exudyn's own tangent at its nonlinear static equilibrium under the chamber force and
  the wire preload (``SolveStatic``, state copied to the initial state because
  ``ComputeODE2Eigenvalues`` uses the initial state). It contains the load-dependent stiffness of
  the connectors (bushings, springs, wire tension T/L across the wire) but, as measured
  (exudyn-facts.md), not that of the joint reactions.
- ``"static+joints"``: ``"static"`` plus the joint reaction geometric stiffness
  ``-d(C_q^T lambda)/dq`` at fixed multipliers (exudyn's sign of lambda), by central differences of exudyn's constraint
  Jacobian: the complete tangent of the preloaded rig.

Measured with the thesis-calibrated bushings (tests/model/rig/test_exudyn_crosscheck.py): the
small-motion modes below 200 Hz equal the project's to < 1e-6 (MAC 1.00000). The preloaded tangent
("static+joints") moves the lightly damped modes by <= 1 % (mode B +0.95 %: +0.60 % in exudyn's own
tangent at the deformed configuration, +0.36 % more from the joint reactions) and the two
heavily damped modes 1-2 (zeta 0.17, 0.67; the damper fork swinging sideways on bushing B5) by
-3.4 % / +2.2 %: the 1000 N wire preload moves the fork top 1.08 mm sideways, tilting the strut
line by 2.9 mrad, and the sideways swing sees the strut damper (11.2 N*s/mm) and spring only
through that line's lateral component (0.117 -> 0.114; squared, -5 %). Tilting the strut line alone
in the small-motion model reproduces -2.0 % / +2.0 %; the strut's 45 N static force (transverse
stiffness F/L) most of the rest. The clamp (chamber force) alone moves every mode by < 0.07 %; the
wire's own transverse stiffness T/L by < 0.15 %. These are real first-order effects of the static
deflection, which the project's linearisation about the undeformed rig leaves out by design.

Eigenvalues: ``ComputeODE2Eigenvalues(computeComplexEigenvalues=True, useAbsoluteValues=False)``
(null-space projection of the constraints by SVD) for the first two; for the third the same
projection and state-space eigenproblem on exudyn's M, K + K_g, D (``ComputeLinearizedSystem``).
Filtering as :func:`model.rig.modes.modes`: oscillatory, f >= f_min_hz, zeta < 1.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from core.errors import EvaluationFailure, InputError
from model.rig.crosscheck.build import ExudynRig, _exudyn

LINEARIZATIONS = ("small_motion", "static", "static+joints")


@dataclass(frozen=True, eq=False)
class ExudynStatic:
    """Nonlinear static equilibrium in exudyn. q : (n_ode2,) ODE2 coordinates (m, rad, modal);
    lam : (n_ae,) constraint multipliers; penetration, normal_force : per contact (m, N);
    wire_tension N; wire_length m (the wire's length in this configuration); wall_time_s."""
    q: np.ndarray
    lam: np.ndarray
    penetration: dict
    normal_force: dict
    wire_tension: float
    wire_length: float
    wall_time_s: float


@dataclass(frozen=True, eq=False)
class ExudynModes:
    """Oscillatory modes, ascending frequency. frequency_hz (n,) |lambda|/2pi; damping_ratio (n,);
    eigenvalue (n,) complex 1/s; shapes (n, n_channels) complex sensor shapes (unit norm, largest
    entry real); channels; linearization; wall_time_s of the eigenvalue computation."""
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    eigenvalue: np.ndarray
    shapes: np.ndarray
    channels: tuple[str, ...]
    linearization: str
    wall_time_s: float


def _settings():
    exu, _ = _exudyn()
    s = exu.SimulationSettings()
    s.solution.file.write = False
    s.solution.sensors.active = False
    s.staticSolver.newton.relativeTolerance = 1e-12
    s.staticSolver.newton.absoluteTolerance = 1e-9
    s.staticSolver.newton.maxIterations = 50
    s.staticSolver.verboseMode = 0
    s.linearSolver.solverType = exu.LinearSolverType.EXUdense
    return s


def _contact_delta(rig: ExudynRig, label: str) -> float:
    """Penetration (m) of a pad from exudyn's connector output (relative displacement, contact frame)."""
    exu, _ = _exudyn()
    _, normal = rig.contacts[label]
    d = rig.mbs.GetObjectOutput(normal, exu.OutputVariableType.DisplacementLocal)
    return float(-d[2])


def _set_state(rig: ExudynRig, q: np.ndarray, lam: np.ndarray | None = None):
    exu, _ = _exudyn()
    sd = rig.mbs.systemData
    for cfg in (exu.ConfigurationType.Initial, exu.ConfigurationType.Current):
        sd.SetODE2Coordinates(list(q), configuration=cfg)
        sd.SetODE2Coordinates_t([0.0] * len(q), configuration=cfg)
        if lam is not None:
            sd.SetAECoordinates(list(lam), configuration=cfg)


def _loads(rig: ExudynRig, on: bool):
    F = rig.chamber_vector if on else np.zeros(3)
    rig.mbs.SetLoadParameter(rig.chamber_loads[0], "loadVector", list(F))
    rig.mbs.SetLoadParameter(rig.chamber_loads[1], "loadVector", list(-F))


def _wire_length(rig: ExudynRig) -> float:
    exu, _ = _exudyn()
    return float(np.linalg.norm(rig.mbs.GetObjectOutput(rig.wire, exu.OutputVariableType.Distance)))


def solve_static(rig: ExudynRig) -> ExudynStatic:
    """Static equilibrium under the chamber force and the wire preload, pads stuck, eq. (5.1) normal law.

    As in the project's statics the preload is a force (the wire tension is ``wire.preload`` in the
    static configuration; the slider is held), so the wire's stiffness is off during the solve. A
    first solve with linear pad springs at the secant stiffness of the expected penetration gives the
    nonlinear Newton a start with contact (at zero penetration eq. (5.1) has zero stiffness).
    Leaves the system in that static state (initial = current), wire stiffness on.
    """
    exu, _ = _exudyn()
    spec = rig.spec
    mbs = rig.mbs
    t0 = time.perf_counter()
    s = _settings()
    _set_state(rig, np.zeros(mbs.systemData.ODE2Size()))
    _loads(rig, True)
    mbs.SetObjectParameter(rig.wire, "stiffness", 0.0)
    mbs.SetObjectParameter(rig.wire, "force", spec.wire.preload)
    law = spec.contact_law
    d_guess = (spec.chamber.force / law.k) ** (1 / law.exponent)
    for linear in ((spec.chamber.force / d_guess, 0.0), None):
        for law_c in rig.pad_laws.values():
            law_c.linear = linear
        if not mbs.SolveStatic(s):
            raise EvaluationFailure("exudyn static equilibrium: SolveStatic did not converge")
        _set_state(rig, np.array(mbs.systemData.GetODE2Coordinates()), np.array(mbs.systemData.GetAECoordinates()))
    q = np.array(mbs.systemData.GetODE2Coordinates())
    lam = np.array(mbs.systemData.GetAECoordinates())
    pen = {c: _contact_delta(rig, c) for c in rig.contacts}
    N = {c: law.k * max(d, 0.0) ** law.exponent for c, d in pen.items()}
    L = _wire_length(rig)
    mbs.SetObjectParameter(rig.wire, "stiffness", spec.wire.k)
    mbs.SetObjectParameter(rig.wire, "referenceLength", L)
    tension = float(np.linalg.norm(mbs.GetObjectOutput(rig.wire, exu.OutputVariableType.Force)))
    return ExudynStatic(q, lam, pen, N, tension, L, time.perf_counter() - t0)


def _set_small_motion(rig: ExudynRig, static: ExudynStatic):
    """Reference configuration, loads off, wire unloaded, pads as linear springs at the static tangent."""
    mbs = rig.mbs
    _set_state(rig, np.zeros(mbs.systemData.ODE2Size()), np.zeros(mbs.systemData.AEsize()))
    _loads(rig, False)
    mbs.SetObjectParameter(rig.wire, "force", 0.0)
    mbs.SetObjectParameter(rig.wire, "referenceLength", rig.wire_reference_length)
    for label, law_c in rig.pad_laws.items():
        law_c.linear = law_c.tangent(static.penetration[label])


def _set_static(rig: ExudynRig, static: ExudynStatic):
    mbs = rig.mbs
    _set_state(rig, static.q, static.lam)
    _loads(rig, True)
    mbs.SetObjectParameter(rig.wire, "force", rig.spec.wire.preload)
    mbs.SetObjectParameter(rig.wire, "referenceLength", static.wire_length)
    for law_c in rig.pad_laws.values():
        law_c.linear = None


def joint_geometric_stiffness(rig: ExudynRig, static: ExudynStatic, h: float = 1e-7) -> np.ndarray:
    """(n_ode2, n_ode2) joint reaction geometric stiffness of the rig at its static state."""
    _set_static(rig, static)
    Kg = constraint_geometric_stiffness(rig.mbs, static.q, static.lam, h)
    _set_static(rig, static)
    return Kg


def constraint_geometric_stiffness(mbs, q: np.ndarray, lam: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """(n_ode2, n_ode2) stiffness K_g = -d(C_q^T lambda)/dq to add to exudyn's tangent stiffness, at
    coordinates ``q`` (n_ode2,) with the multipliers ``lam`` (n_ae,) held fixed: central differences
    (step ``h``) of exudyn's constraint Jacobian. This is the term exudyn's linearisation leaves out
    (a hanging pendulum comes out at 0 Hz without it). The minus sign is exudyn's sign of lambda,
    fixed by the pendulum test (tests/model/rig/test_exudyn_crosscheck.py: m g l restored)."""
    exu, _ = _exudyn()
    n, nae = mbs.systemData.ODE2Size(), mbs.systemData.AEsize()
    solver = exu.MainSolverStatic()
    s = _settings()
    solver.InitializeSolver(mbs, s)

    def ct_lam(x):
        mbs.systemData.SetODE2Coordinates(list(x), configuration=exu.ConfigurationType.Current)
        # ComputeJacobianAE adds into the system Jacobian (measured: repeated calls accumulate, the
        # first one onto uninitialised memory); the ODE2 call with zero factors resets it
        solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=0.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=0.0)
        solver.ComputeJacobianAE(mbs, scalarFactor_ODE2=1.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=0.0, velocityLevel=False)
        J = solver.GetSystemJacobian()
        return J[:n, n:n + nae] @ lam

    Kg = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        Kg[:, i] = -(ct_lam(q + e) - ct_lam(q - e)) / (2 * h)
    solver.FinalizeSolver(mbs, s)
    mbs.systemData.SetODE2Coordinates(list(q), configuration=exu.ConfigurationType.Current)
    return Kg


def exudyn_modes(rig: ExudynRig, static: ExudynStatic, linearization: str = "small_motion", f_min_hz: float = 1.0,
                 f_max_hz: float | None = None) -> ExudynModes:
    """Stick-state complex modes of the exudyn system in one of :data:`LINEARIZATIONS`."""
    if linearization not in LINEARIZATIONS:
        raise InputError("exudyn linearization", f"must be one of {list(LINEARIZATIONS)}", linearization, "choose one of them")
    mbs = rig.mbs
    Kg = joint_geometric_stiffness(rig, static) if linearization == "static+joints" else None
    (_set_small_motion if linearization == "small_motion" else _set_static)(rig, static)
    t0 = time.perf_counter()
    if Kg is None:
        lam, X = mbs.ComputeODE2Eigenvalues(simulationSettings=_settings(), computeComplexEigenvalues=True,
                                            useAbsoluteValues=False)
        X = X[:mbs.systemData.ODE2Size()]
    else:
        M, K, D, C = mbs.ComputeLinearizedSystem(simulationSettings=_settings(), returnConstraintJacobian=True)
        lam, X = _projected_eig(M, K + Kg, D, C)
    wall = time.perf_counter() - t0
    lam = np.asarray(lam)
    f = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.maximum(np.abs(lam), 1e-300)
    keep = (np.abs(lam.imag) > 1e-9 * np.maximum(np.abs(lam), 1.0)) & (lam.imag > 0) & (f >= f_min_hz) & (zeta < 1.0)
    if f_max_hz is not None:
        keep &= f <= f_max_hz
    order = np.flatnonzero(keep)[np.argsort(f[keep])]
    Y = (rig.sensors @ X[:, order]).T
    for k in range(len(order)):
        nrm = np.linalg.norm(Y[k])
        if nrm > 0:
            Y[k] /= nrm
            Y[k] *= np.exp(-1j * np.angle(Y[k][np.argmax(np.abs(Y[k]))]))
    return ExudynModes(f[order], zeta[order], lam[order], Y, rig.channels, linearization, wall)


def _projected_eig(M, K, D, C, tol: float = 1e-12):
    """State-space eigenproblem of M x'' + D x' + K x = 0 on the null space of C^T (C: (n, n_ae))."""
    U, s, _ = sla.svd(C)
    N = U[:, int(np.sum(np.abs(s) > tol)):]
    Mn, Kn, Dn = N.T @ M @ N, N.T @ K @ N, N.T @ D @ N
    m = Mn.shape[0]
    Minv = np.linalg.inv(Mn)
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-Minv @ Kn, -Minv @ Dn]])
    lam, V = sla.eig(A)
    return lam, N @ V[:m]


@dataclass(frozen=True, eq=False)
class ModePairing:
    """Project modes against exudyn modes, paired by frequency order (both ascending).

    frequency_project_hz, frequency_exudyn_hz, relative_difference (f_exu/f_proj - 1), damping ratios,
    mac (MAC of the paired shapes at the sensor channels), best_mac_index (the exudyn mode with the
    highest MAC for each project mode): all (n,) for the n = min(count) paired modes; counts of both.
    """
    frequency_project_hz: np.ndarray
    frequency_exudyn_hz: np.ndarray
    relative_difference: np.ndarray
    damping_project: np.ndarray
    damping_exudyn: np.ndarray
    mac: np.ndarray
    best_mac_index: np.ndarray
    n_project: int
    n_exudyn: int


def pair_modes(project, exudyn: ExudynModes) -> ModePairing:
    """Pair a :class:`model.rig.modes.ModalResult` with :class:`ExudynModes` of the same channels."""
    from model.rig.modes import mac

    if tuple(project.channels) != tuple(exudyn.channels):
        raise InputError("mode pairing", "both results must have the same sensor channels", exudyn.channels,
                         "build both from the same rig spec")
    n = min(len(project.modes), len(exudyn.frequency_hz))
    fp = np.array([m.frequency_hz for m in project.modes[:n]])
    fe = exudyn.frequency_hz[:n]
    macs = np.array([[mac(m.shape, y) for y in exudyn.shapes] for m in project.modes[:n]]).reshape(n, -1)
    return ModePairing(fp, fe, fe / fp - 1, np.array([m.damping_ratio for m in project.modes[:n]]), exudyn.damping_ratio[:n],
                       np.array([macs[i, i] for i in range(n)]), np.argmax(macs, axis=1) if n else np.zeros(0, int),
                       len(project.modes), len(exudyn.frequency_hz))
