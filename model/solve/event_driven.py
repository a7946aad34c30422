"""Event-driven integration with the switch law of eq. (2.4) (Leine et al.'s switch model, exact form).

Between events the motion is smooth: in slip ``F = mu(v_rel) N`` with the sign of the slip; in stick
the contact is a constraint ``v_rel = 0`` whose force ``F`` follows from the equations of motion (a
Lagrange multiplier). Transitions are roots located by the integrator's event finder:

* slip -> stick when ``v_rel`` crosses zero and the constraint force needed to hold it there satisfies
  ``|F| <= mu_s N``; otherwise the slip reverses direction;
* stick -> slip when ``|F|`` reaches ``mu_s N``; the new slip has the sign of ``F``.

There is no regularization: the stick phase holds ``v_rel = 0`` exactly (the velocity is projected on
the constraint at every stick onset), and the only errors are the integrator's tolerances.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from core.errors import EvaluationFailure, InputError
from model.friction import SwitchLaw
from model.reference.system import LinearFrictionSystem, Trajectory

STICK, SLIP_POS, SLIP_NEG = 0, 1, -1


class _Equations:
    """Phase-wise right-hand sides of ``y = [x, v]`` for one system and one switch law."""

    def __init__(self, system: LinearFrictionSystem, law: SwitchLaw):
        self.s, self.law, self.n = system, law, system.n_dof
        Minv = np.linalg.inv(system.M)
        self.Minv, self.Minvw = Minv, Minv @ system.w
        self.wMw = float(system.w @ self.Minvw)
        if self.wMw <= 0:
            raise InputError("contact direction w", "must move at least one mass (w . M^-1 w > 0)",
                             system.w.tolist(), "check the contact's degrees of freedom")
        self.capacity = law.mu_s * system.normal_force
        self.calls = 0

    def free_acceleration(self, t, x, v):
        s = self.s
        return self.Minv @ (s.force(t) - s.C @ v - s.K @ x)

    def stick_force(self, t, x, v):
        """Constraint force keeping ``dv_rel/dt = 0`` (N)."""
        return (self.s.w @ self.free_acceleration(t, x, v) + self.s.surface_acceleration(t)) / self.wMw

    def v_rel(self, t, v):
        return float(self.s.w @ v + self.s.surface_velocity(t))

    def slip_force(self, t, v, sign):
        speed = max(abs(self.v_rel(t, v)), 1e-300)
        return sign * float(self.law.mu(speed)) * self.s.normal_force

    def rhs(self, mode):
        n = self.n

        def f(t, y):
            self.calls += 1
            x, v = y[:n], y[n:]
            a0 = self.free_acceleration(t, x, v)
            if mode == STICK:
                F = (self.s.w @ a0 + self.s.surface_acceleration(t)) / self.wMw
            else:
                F = self.slip_force(t, v, mode)
            return np.concatenate((v, a0 - self.Minvw * F))

        return f

    def relative_acceleration(self, t, y, mode):
        """d v_rel / dt in a slip phase (m/s^2)."""
        n = self.n
        return float(self.s.w @ self.rhs(mode)(t, y)[n:] + self.s.surface_acceleration(t))

    def events(self, mode, accel_sign=0.0):
        """Terminal events of a phase.

        In slip there are two: ``v_rel = 0`` (the end of the slip) and ``dv_rel/dt = 0`` (an extremum
        of ``v_rel``). Stopping at every extremum makes ``v_rel`` monotone inside each integration
        segment, so a shallow re-stick (``v_rel`` dipping through zero within one step) cannot be
        stepped over. ``accel_sign`` is the sign of ``dv_rel/dt`` just after the segment start.
        """
        n = self.n
        if mode == STICK:
            def upper(t, y):
                return self.stick_force(t, y[:n], y[n:]) - self.capacity

            def lower(t, y):
                return self.stick_force(t, y[:n], y[n:]) + self.capacity

            upper.terminal, upper.direction = True, 1
            lower.terminal, lower.direction = True, -1
            return [upper, lower]

        def crossing(t, y):
            return self.v_rel(t, y[n:])

        def extremum(t, y):
            return self.relative_acceleration(t, y, mode)

        crossing.terminal, crossing.direction = True, -mode
        extremum.terminal, extremum.direction = True, -accel_sign
        return [crossing, extremum]

    def project_on_stick(self, t, y):
        """Velocity closest (in the kinetic metric) to ``y``'s with ``v_rel = 0``."""
        y = y.copy()
        y[self.n:] -= self.Minvw * self.v_rel(t, y[self.n:]) / self.wMw
        return y

    def mode_at(self, t, y, prefer_stick=True):
        """Mode to enter at a point with ``v_rel`` ~ 0 (a stick onset or the start)."""
        F = self.stick_force(t, y[:self.n], y[self.n:])
        if prefer_stick and abs(F) <= self.capacity:
            return STICK
        return SLIP_POS if F > 0 else SLIP_NEG


def _shortest_period(system: LinearFrictionSystem) -> float:
    """Shortest undamped period (s) of the free and of the stuck system: a cap on the step size."""
    omega2 = np.linalg.eigvals(np.linalg.solve(system.M, system.K)).real
    omega_max = np.sqrt(max(omega2.max(), 1e-300))
    return 2 * np.pi / omega_max if omega_max > 0 else np.inf


def simulate_switch(system: LinearFrictionSystem, law: SwitchLaw, t_end: float, t_eval=None,
                    rtol: float = 1e-10, atol: float = 1e-12, method: str = "DOP853",
                    max_events: int = 200_000, event_samples: bool = True) -> Trajectory:
    """Integrate ``system`` with the switch ``law`` from 0 to ``t_end`` s, event by event.

    Parameters
    ----------
    t_eval : (n_steps,) s output times (default 20 001 evenly spaced)
    rtol, atol : tolerances of the explicit integrator used inside each smooth phase
    event_samples : also output a sample at every transition (so that a later analysis of the
        sampled ``v_rel`` sees the exact stick/slip instants); False keeps exactly ``t_eval``

    Returns
    -------
    Trajectory with ``stick`` exact per output time and ``events`` the located transition times.

    Raises
    ------
    EvaluationFailure
        when a phase fails to integrate or transitions accumulate (more than ``max_events``).
    """
    if not isinstance(law, SwitchLaw):
        raise InputError("friction law", "event-driven integration needs the switch law", type(law).__name__,
                         "use SwitchLaw or simulate_regularized for a smooth law")
    if not t_end > 0:
        raise InputError("duration", "must be > 0 s", t_end, "give a positive end time")
    eq = _Equations(system, law)
    t_eval = np.linspace(0.0, t_end, 20_001) if t_eval is None else np.asarray(t_eval, dtype=float)
    y = np.concatenate((system.x0, system.v0)).astype(float)
    t = 0.0
    v_rel0 = eq.v_rel(0.0, y[system.n_dof:])
    mode = eq.mode_at(t, y) if abs(v_rel0) < 1e-12 else (SLIP_POS if v_rel0 > 0 else SLIP_NEG)
    if mode == STICK:
        y = eq.project_on_stick(t, y)
    ts, ys, modes, events, at_event = [], [], [], [], []
    n = system.n_dof
    max_step = _shortest_period(system) / 8
    accel_sign = float(mode)
    start = time.perf_counter()
    while t < t_end:
        if len(events) > max_events:
            raise EvaluationFailure(f"more than {max_events} stick/slip transitions before t = {t:.6g} s "
                                    "(chattering contact)")
        chunk = t_eval[(t_eval >= t) & (t_eval <= t_end)]
        sol = solve_ivp(eq.rhs(mode), (t, t_end), y, method=method, rtol=rtol, atol=atol,
                        events=eq.events(mode, accel_sign), dense_output=True, max_step=max_step)
        if sol.status == -1:
            raise EvaluationFailure(f"{method} failed in a {'stick' if mode == STICK else 'slip'} phase at "
                                    f"t = {sol.t[-1]:.6g} s: {sol.message}")
        t_next = float(sol.t[-1])
        crossed = mode != STICK and sol.status == 1 and sol.t_events[0].size == 0 \
            and mode * eq.v_rel(t_next, sol.y[n:, -1]) < 0
        if crossed:  # v_rel went through zero inside the step that ended at the extremum: v_rel is
            # monotone between the segment start and that extremum, so the root is unique there
            t_next = brentq(lambda s: eq.v_rel(s, sol.sol(s)[n:]), t, t_next, xtol=1e-15, rtol=1e-15)
        inside = chunk[chunk < t_next] if sol.status == 1 else chunk
        transition = sol.status == 1 and (crossed or sol.t_events[0].size > 0 or mode == STICK)
        if event_samples and transition:
            inside = np.append(inside, t_next)  # the transition itself, exactly located
        if inside.size:
            ts.append(inside)
            ys.append(sol.sol(inside).T)
            modes.append(np.full(inside.size, mode))
            at_event.append(np.zeros(inside.size, bool))
            at_event[-1][-1] = event_samples and transition
        if sol.status != 1:
            break
        t, y = t_next, (sol.sol(t_next) if crossed else sol.y[:, -1]).copy()
        if mode != STICK and sol.t_events[0].size == 0 and not crossed:   # an extremum of v_rel: same phase goes on
            accel_sign = -accel_sign if accel_sign else -np.sign(eq.relative_acceleration(t - 1e-9, y, mode))
            continue
        if mode == STICK:
            F = eq.stick_force(t, y[:system.n_dof], y[system.n_dof:])
            mode = SLIP_POS if F > 0 else SLIP_NEG
            events.append((t, "slip"))
        else:
            y = eq.project_on_stick(t, y)
            mode = eq.mode_at(t, y)
            events.append((t, "stick" if mode == STICK else "reversal"))
        if mode != STICK:
            a = eq.relative_acceleration(t, y, mode)
            accel_sign = np.sign(a) if abs(a) > 1e-12 * max(1.0, abs(eq.capacity)) else float(mode)
    wall = time.perf_counter() - start
    T = np.concatenate(ts)
    Y = np.concatenate(ys)
    M = np.concatenate(modes)
    x, v = Y[:, :n], Y[:, n:]
    v_rel = system.relative_velocity(T, v)
    F = np.empty(T.size)
    for i, (ti, xi, vi, mi) in enumerate(zip(T, x, v, M)):
        F[i] = eq.stick_force(ti, xi, vi) if mi == STICK else eq.slip_force(ti, vi, mi)
    v_rel = np.where((M == STICK) | np.concatenate(at_event), 0.0, v_rel)  # exact 0 at stick and transitions
    return Trajectory(t=T, x=x, v=v, v_rel=v_rel, friction_force=F, stick=M == STICK, dof_names=system.dof_names,
                      events=events, solver=f"event-driven/{method}", wall_time_s=wall, n_rhs=eq.calls)
