"""Time simulation of the driven rig with stick-slip at the two pads (issue 3 item 5).

``simulate_rig(model, duration, law)`` integrates the compiled rig reduced by
:func:`model.rig.sim.reduce.reduce_rig` (free-state modes below ``cutoff_hz`` + static correction for
the pad and wire loads) with the nonlinear wire (clipped tension) and the nonlinear pad friction:

* eq. 5.2 (:class:`~model.friction.AdamsStepLaw`, the default from the rig file): exponential
  collocation (:mod:`model.rig.sim.expo`, ``solver="exponential"``, the default): the linear rig in
  closed form (modal), only the wire slack and the pad friction forces solved for, implicitly, step by
  step; 5-11x less CPU than CVODES and closer to a 100x tighter CVODES run (bench/bench_adams_law.py);
* every smooth law (eq. 5.2 with ``solver="cvodes"``, the reference path; :class:`~model.friction.ExponentialLaw`,
  ...; eq. 5.2 with ``radial_friction`` or ``energy``): one stiff ODE, integrated by casadi's CVODES (BDF,
  AD Jacobian; the default there, see bench/bench_rig_simulate.py) or by scipy (LSODA/Radau/BDF) with the
  exact analytic Jacobian of :mod:`model.rig.sim.smooth`;
* :class:`~model.friction.SwitchLaw`: event-driven. Without velocity decay (``delta = 0``) the
  default is the exact closed-form path (:mod:`model.rig.sim.exact`, ``solver="exact"``); the
  integrator path (:mod:`model.rig.sim.switch`, LSODA per phase, ``solver="integrator"``) handles a
  decaying slip friction and stays as the cross-check.

Output channels follow Table 3.1: a1x..a9z (sensor rows times the reduced acceleration), the rod
force F = wire tension (the load cell sits on the cylinder rod, in series with the wire), the rod
position x = drive speed * t (the prescribed contraction) and the pressure p the pipe transducer reads
(:meth:`model.rig.spec.types.Chamber.reading`: the rig file's ``pressure``, 8 bar for the thesis rig at
its 2200 N, scaled with ``chamber.force``; without one, force / (pi r_p^2), r_p from the file or 30 mm,
sec. 4.3.2). A pressure-calibration effect changes the force, not the reading.
"""
from __future__ import annotations

import time
import warnings

import numpy as np
from scipy.integrate import solve_ivp

from core.errors import EvaluationFailure, InputError
from core.threads import one_blas_thread
from model.friction import AdamsStepLaw, SwitchLaw
from model.rig.sim.reduce import ReducedRig, combine_pads, reduce_rig
from model.rig.sim.result import RigTrajectory, SolverOutput
from model.rig.sim.smooth import SmoothEquations, casadi_ode

PISTON_RADIUS = 0.030   # m, thesis sec. 4.3.2 (r_p = 30 mm): the p channel of a rig file without pressure or piston
SOLVERS = ("exponential", "cvodes", "LSODA", "Radau", "BDF")
SWITCH_SOLVERS = ("exact", "integrator")


def _check(duration, sample_rate):
    if not (np.isfinite(duration) and duration > 0):
        raise InputError("duration", "must be > 0 s", duration, "give e.g. 3 s")
    if not (np.isfinite(sample_rate) and sample_rate > 0):
        raise InputError("sample_rate", "must be > 0 Hz", sample_rate, "give e.g. 12500 Hz")
    n = int(np.floor(duration * sample_rate + 1e-9)) + 1
    if n < 16:
        raise InputError("duration", "must give at least 16 samples", duration, "simulate longer or sample faster")
    return np.arange(n) / sample_rate


def _smooth(rig, law, grid, solver, rtol, atol, max_step, radial, energy):
    eq = SmoothEquations(rig, law, radial)
    y0 = np.zeros(2 * rig.m + (3 if energy else 0))
    work = None
    start = time.perf_counter()
    if solver == "cvodes":
        import casadi as ca

        opts = {"abstol": atol, "reltol": rtol, "max_num_steps": 10 ** 8}
        if np.isfinite(max_step):
            opts["max_step_size"] = max_step
        F = ca.integrator("rig", "cvodes", casadi_ode(rig, law, radial, energy), 0.0, grid[1:], opts)
        try:
            out = F(x0=y0)
        except RuntimeError as exc:
            raise EvaluationFailure(f"CVODES failed: {str(exc).splitlines()[-1]}") from None
        Y = np.vstack([y0, np.array(out["xf"]).T])
        if energy:
            Y, work = Y[:, :2 * rig.m], Y[:, 2 * rig.m:]
        n_rhs = int(F.stats().get("nfevals", 0))
    else:
        if energy:
            raise InputError("energy", "is recorded by the cvodes solver only", solver, "use solver='cvodes'")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            sol = solve_ivp(eq.rhs, (0.0, grid[-1]), y0, method=solver, jac=eq.jac, t_eval=grid, rtol=rtol,
                            atol=atol, max_step=max_step)
        if sol.status != 0:
            raise EvaluationFailure(f"{solver} failed at t = {sol.t[-1]:.6g} s: {sol.message}")
        Y, n_rhs = sol.y.T, eq.calls
    wall = time.perf_counter() - start
    q, qd = Y[:, :rig.m], Y[:, rig.m:]
    qdd = eq.acceleration(grid, q, qd)
    F, _ = eq.friction(q, qd)
    return SolverOutput(q, qd, qdd, F[..., 0], eq.normal_forces(q, qd), eq.tension(grid, q, qd), solver, wall, n_rhs,
                        work=work)


@one_blas_thread
def simulate_rig(model, duration: float, law=None, *, sample_rate: float = 12_500.0, cutoff_hz: float | None = 400.0,
                 solver: str | None = None, rtol: float = 1e-6, atol: float = 1e-9, max_step: float = np.inf,
                 stick_tolerance: float = 1e-4, reduced: ReducedRig | None = None,
                 radial_friction: bool = False, energy: bool = False, pads: str = "separate") -> RigTrajectory:
    """Simulate the driven rig for ``duration`` s from its static state (see the module docstring).

    Parameters
    ----------
    model : compiled rig (:func:`model.rig.compile.compile_rig`, not truncated)
    law : friction law; default the rig file's (``model.friction_law``, eq. 5.2). A
        :class:`~model.friction.SwitchLaw` selects the event-driven solver.
    sample_rate : Hz, output grid (the dataset rate of Appendix C is 12.5 kHz)
    cutoff_hz : modal truncation of the free state (None: all coordinates, slow)
    solver : eq. 5.2: "exponential" (default; :mod:`model.rig.sim.expo`) or any of the integrators;
        smooth laws: "cvodes" (casadi, AD Jacobian; default for the other laws and for eq. 5.2 with
        ``radial_friction`` or ``energy``) or a scipy method with the analytic Jacobian; switch law:
        "exact" (closed form, default when ``law.delta == 0``) or "integrator"
    rtol, atol : integrator tolerances (atol on q ~ sqrt(kg)*m; the exponential solver applies them to
        its step-doubling estimate in the same weighted norm)
    max_step : s, the integrators' largest step (the exponential solver's steps are at most 16 output
        intervals and ignore it)
    stick_tolerance : m/s, ``|u| <`` this counts as stick for a smooth law
    reduced : a ready :class:`ReducedRig` (skips the reduction; ``cutoff_hz`` is then ignored)
    radial_friction : friction against the in-plane slip (sliding + radial) instead of the sliding
        direction only (smooth laws; the switch law is along the sliding direction)
    energy : record the work integrals of wire, friction and damping (cvodes), see ``work``
    pads : "separate" (each pad its own contact, default) or "combined" (one equivalent contact,
        :func:`model.rig.sim.reduce.combine_pads`)

    Raises
    ------
    EvaluationFailure when the integrator gives up; InputError for bad arguments.
    """
    grid = _check(duration, sample_rate)
    law = model.friction_law if law is None else law
    rig = reduce_rig(model, cutoff_hz) if reduced is None else reduced
    if pads not in ("separate", "combined"):
        raise InputError("pads", 'must be "separate" or "combined"', pads, 'use "separate"')
    if pads == "combined":
        rig = combine_pads(rig)
    if isinstance(law, SwitchLaw):
        choice = solver if solver is not None else ("exact" if law.delta == 0 else "integrator")
        if choice not in SWITCH_SOLVERS:
            raise InputError("solver", f"must be one of {SWITCH_SOLVERS} for the switch law", solver,
                             'use "exact" (delta = 0) or "integrator"')
        if choice == "exact":
            from model.rig.sim.exact import simulate_exact_rig

            out = simulate_exact_rig(rig, law, grid)
        else:
            from model.rig.sim.switch import simulate_switch_rig

            out = simulate_switch_rig(rig, law, grid, rtol=rtol, atol=atol)
    else:
        exponential_fits = isinstance(law, AdamsStepLaw) and not radial_friction and not energy
        solver = ("exponential" if exponential_fits else "cvodes") if solver is None else solver
        if solver not in SOLVERS:
            raise InputError("solver", f"must be one of {SOLVERS}", solver, "use cvodes")
        if solver == "exponential":
            if not exponential_fits:
                raise InputError("solver", "exponential needs eq. 5.2 (AdamsStepLaw) along the sliding direction "
                                 "without the work integrals", solver, "use solver='cvodes'")
            from model.rig.sim.expo import simulate_exponential_rig

            out = simulate_exponential_rig(rig, law, grid, rtol, atol)
        else:
            out = _smooth(rig, law, grid, solver, rtol, atol, max_step, radial_friction, energy)
    return trajectory(model, rig, law, grid, sample_rate, out, stick_tolerance)


def trajectory(model, rig: ReducedRig, law, grid: np.ndarray, sample_rate: float, out: SolverOutput,
               stick_tolerance: float = 1e-4) -> RigTrajectory:
    """The :class:`RigTrajectory` (channels of Table 3.1) of a solver's output ``out`` on ``grid`` (s),
    sampled at ``sample_rate`` Hz."""
    q, qd = out.q, out.qd
    u = qd @ rig.w.T
    ur = qd @ rig.r.T
    stick = np.sqrt(u ** 2 + ur ** 2) < stick_tolerance if out.stick is None else out.stick
    acc = out.qdd @ rig.sensors.T
    reading = model.spec.chamber.reading()
    pressure = float(model.spec.chamber.force / (np.pi * PISTON_RADIUS ** 2) if reading is None else reading)
    names = tuple(c.replace(".", "") for c in model.sensor_channels) + ("p", "F", "x")
    signals = np.column_stack([acc, np.full(grid.size, pressure), out.wire_tension, rig.speed * grid])
    return RigTrajectory(t=grid, q=q, qd=qd, channels=names, signals=signals, wire_tension=out.wire_tension,
                         disc_speed=qd @ rig.disc_spin, caliper_speed=qd @ rig.caliper_angle,
                         caliper_angle=q @ rig.caliper_angle, slip_velocity=u, radial_velocity=ur,
                         friction_force=out.friction_force, normal_force=out.normal_force, stick=stick,
                         contact_names=rig.contact_names, sample_rate=float(sample_rate),
                         law=type(law).__name__, solver=out.solver, wall_time_s=out.wall_time_s, n_rhs=out.n_rhs,
                         stick_tolerance=stick_tolerance, pressure=pressure, rig=rig, events=list(out.events),
                         work=out.work)
