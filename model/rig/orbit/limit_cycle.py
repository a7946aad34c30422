"""Periodic stick-slip orbits of the exact switch-law rig: shooting, Floquet multipliers, derivatives.

The Poincare map ``P`` (section: a pad's break-away, default the gross slip onset; periodicity
modulo the drive advance, the disc spin being a cyclic coordinate) and its exact Jacobian are in
:mod:`model.rig.orbit.poincare`. A fixed point of ``P^k`` is found by Newton on ``P^k(Y) - Y`` from the
run's last section state (the section event fixes the phase, so ``DP - I`` is regular: the flow
direction is a zero multiplier of DP, there is no multiplier 1).

Floquet multipliers: the eigenvalues of ``DP`` at the fixed point (the flow direction and the
state a re-stick forgets give exact zeros). Stable if all ``|mu| < 1``.

Derivatives (implicit function theorem): ``dY*/dp = (I - DP)^-1 dP/dp``, ``dT/dp = dT/dY dY*/dp +
dT/dp|_Y``, ``f_ss = k / T``. ``dP/dp`` is forward sensitivity through the same closed forms: the
Frechet derivative of ``exp(A tau)`` in the eigenbasis (:meth:`LTIPhase.flow_derivative`), the
event-row and reset-row derivatives, the drive's shift (:mod:`model.rig.orbit.poincare`); the fields' own
derivatives come from :mod:`model.rig.orbit.sensitivity`.

Classification is data: ``"periodic"``, ``"period-k"``, ``"irregular"`` (with the reason: the orbit
found is unstable, Newton did not converge near the run, or a stable orbit the run does not
approach), ``"failed"`` (no stick-slip). A run may hover near an unstable orbit for seconds before
it settles, so the run is extended (3 -> 6 -> 12 s by default) before a case is called irregular.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.errors import EvaluationFailure
from model.rig.orbit.poincare import Point, Section, free_indices, return_map, shifted, zero_direction
from model.solve.event_driven import STICK
from model.solve.switch_exact import Engine, simulate_exact

__all__ = ["LimitCycle", "Point", "Section", "choose_section", "find_limit_cycle", "free_indices", "frequency_gradient",
           "newton_orbit", "return_map", "shifted", "zero_direction"]


@dataclass(frozen=True, eq=False)
class LimitCycle:
    """A stick-slip orbit (or why there is none).

    status : "periodic" | "period-k" (k = 2, 3, ...) | "irregular" | "failed"; reason : text;
    k : section returns (stick-slip cycles) per orbit period; period_s : s (k cycles);
    frequency_hz : k / period_s, the stick-slip frequency, only for a stable orbit (None otherwise);
    stick_slip_ratio : time with every pad stuck / time with a pad slipping, over the orbit;
    rod_force_peak, rod_force_trough : N (wire tension extremes over the orbit);
    multipliers : (n,) complex, Floquet multipliers of the k-fold Poincare map, by |mu| descending;
    stable : all |mu| < 1; pattern : ((t s from the section, contact, kind), ...) over the orbit;
    state : (nX,) the section state Y* at t = 0; section; residual : scaled |P(Y*) - Y*|;
    newton_iterations; run_frequency_hz / run_period_spread : from the transient's gross slip onsets
    (any pad breaking away while all stick: mean rate, relative std of their intervals; the honest
    numbers for an irregular run);
    frequency_gradient : {parameter: d f_ss / d parameter (Hz per SI unit)} when asked for."""
    status: str
    reason: str
    k: int = 0
    period_s: float | None = None
    frequency_hz: float | None = None
    stick_slip_ratio: float | None = None
    rod_force_peak: float | None = None
    rod_force_trough: float | None = None
    multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    stable: bool | None = None
    pattern: tuple = ()
    state: np.ndarray | None = None
    section: Section | None = None
    residual: float = np.inf
    newton_iterations: int = 0
    run_frequency_hz: float | None = None
    run_period_spread: float | None = None
    frequency_gradient: dict = field(default_factory=dict)

    @property
    def periodic(self) -> bool:
        return self.status == "periodic" or self.status.startswith("period-")


def _scale(point: Point, states: np.ndarray) -> np.ndarray:
    """Per-entry scale of section states (block-wise: q, q', s by their largest norm in the run)."""
    s = point.system
    m, nc = s.m, s.n_contacts
    free = free_indices(s)
    sc = np.ones(free.size)
    blocks = [slice(0, m), slice(m, 2 * m)] + ([slice(2 * m, 2 * m + nc)] if s.compliant else [])
    for b in blocks:
        sc[b] = max(float(np.max(np.linalg.norm(states[:, b], axis=1))), 1e-300)
    return sc


def newton_orbit(point: Point, Y0: np.ndarray, section: Section, k: int, scale: np.ndarray, *, engine=None,
                 tol: float = 1e-11, max_iter: int = 25, t_max: float = 10.0):
    """Newton on P^k(Y) - Y from Y0: (Y*, T, events, DP, dT_dY, residual, iterations) or raises EvaluationFailure."""
    eng = Engine(point.system, point.law) if engine is None else engine
    free = free_indices(point.system)
    Y = np.asarray(Y0, float).copy()
    Y[-1] = 0.0
    res_prev = np.inf
    for it in range(1, max_iter + 1):
        Yn, T, evs, DP, dT, _ = return_map(point, Y, section, k, engine=eng, t_max=t_max)
        F = Yn[free] - Y[free]
        res = float(np.max(np.abs(F) / scale))
        if res <= tol:
            return Y, T, evs, DP, dT, res, it
        if res > 10 * res_prev and it > 3:
            raise EvaluationFailure(f"Newton on the period-{k} map diverged (residual {res:.3g} after {res_prev:.3g})")
        step = np.linalg.solve(DP - np.eye(free.size), -F)
        Y = Y.copy()
        Y[free] += step
        res_prev = res
    raise EvaluationFailure(f"Newton on the period-{k} map did not converge in {max_iter} iterations (residual {res:.3g})")


def _orbit_summary(point: Point, Y: np.ndarray, section: Section, T: float, events, engine, rate: float = 50_000.0):
    """stick:slip ratio (pads' flags), rod force extremes (sampled at ``rate`` Hz plus the events), pattern."""
    eng = engine
    n = int(np.ceil(T * rate))
    grid = np.linspace(0.0, T, n + 1)
    count = [0]
    k = sum(1 for ev in events if section.matches(ev))

    def stop(ev):
        count[0] += section.matches(ev)
        return count[0] >= k

    run = simulate_exact(eng.system, eng.law, grid, X0=Y, modes0=section.modes_plus, engine=eng, stop=stop)
    tension = run.outputs[:, -1]
    ev_T = [eng.phase(ev.modes_minus).output_rows()[-1] @ ev.X_minus for ev in events]
    all_T = np.r_[tension, ev_T]
    stuck_time, t_prev, modes = 0.0, 0.0, section.modes_plus
    for ev in events:
        if all(md == STICK for md in modes):
            stuck_time += ev.t - t_prev
        t_prev, modes = ev.t, ev.modes_plus
    slip_time = T - stuck_time
    ratio = stuck_time / slip_time if slip_time > 0 else np.inf
    has_wire = point.system.wire_g is not None
    return (ratio, float(all_T.max()) if has_wire else None, float(all_T.min()) if has_wire else None,
            tuple((float(ev.t), ev.contact, ev.kind) for ev in events))


def choose_section(events, t_from: float = 0.0) -> Section | None:
    """The section the run crosses most often after ``t_from``: gross slip onsets if there are any."""
    late = [ev for ev in events if ev.t >= t_from and ev.kind == "slip"]
    for gross in (True, False):
        cands = {}
        for ev in late:
            if gross and not all(md == STICK for md in ev.modes_minus):
                continue
            key = (ev.contact, tuple(ev.modes_plus))
            cands[key] = cands.get(key, 0) + 1
        if cands:
            (c, mp), _ = max(cands.items(), key=lambda kv: kv[1])
            return Section(c, mp, gross)
    return None


APPROACH_TOL = 1e-3     # scaled distance at which a run counts as on its orbit


def _approach(point, eng, Y_run, Y_orbit, section, scale, period, cycles) -> float:
    """Scaled distance to the orbit's section state after continuing the run (the orbit's section
    crossings only) for up to ``cycles`` more cycles; stops as soon as it is within APPROACH_TOL."""
    free = free_indices(point.system)
    dist = [float(np.max(np.abs(Y_run[free] - Y_orbit[free]) / scale))]
    if dist[0] <= APPROACH_TOL:
        return dist[0]

    def stop(ev):
        if section.matches(ev):
            dist.append(float(np.max(np.abs(shifted(point, ev.X_plus)[free] - Y_orbit[free]) / scale)))
            return dist[-1] <= APPROACH_TOL
        return False

    try:
        simulate_exact(eng.system, eng.law, np.array([0.0, 1.5 * cycles * period]), X0=Y_run, modes0=section.modes_plus,
                       stop=stop, engine=eng)
    except EvaluationFailure:
        pass
    return dist[-1]


def find_limit_cycle(point: Point, *, transient: float = 3.0, max_transient: float = 12.0, max_period: int = 4,
                     tol: float = 1e-11, directions: dict | None = None, t_max: float = 10.0,
                     settle_cycles: int = 200, start: LimitCycle | None = None,
                     X0: np.ndarray | None = None) -> LimitCycle:
    """Run the exact path for ``transient`` s from rest at the static state, pick the section, and
    shoot for a period-k orbit (k = 1..max_period) from the run's last section state (see the module
    docstring). Without a stable orbit the run is continued (its length doubled, up to
    ``max_transient`` s) and the search repeated: a run may hover near an unstable orbit for seconds
    before it settles. A stable orbit counts for the run if the run, continued for up to
    ``settle_cycles`` cycles, comes within APPROACH_TOL of it. ``directions`` {name: Point of field
    derivatives}: d f_ss / d name for a stable orbit. ``start``: a periodic orbit of a nearby point
    (same section and k) to shoot from instead of a transient (continuation; the run is then not
    looked at). ``X0``: the transient's start state (default: rest at the static state)."""
    eng = Engine(point.system, point.law)
    if start is not None and start.periodic:
        return _continue(point, eng, start, tol, directions, t_max)
    events, X, modes, t_run, t_from = [], X0, None, 0.0, 0.0
    while True:
        t_next = transient if t_run == 0.0 else min(2 * t_run, max_transient)
        try:
            run = simulate_exact(eng.system, eng.law, np.array([t_run, t_next]), X0=X, modes0=modes, engine=eng)
        except EvaluationFailure as exc:
            return LimitCycle("failed", f"transient run failed: {exc.reason}")
        events += run.events
        X, modes, t_run = run.X_end, run.modes_end, t_next
        t_from = t_run / 3 if t_run <= transient else t_run / 2      # the window the run is judged on
        result = _search(point, eng, events, t_from, t_run, max_period, tol, directions, t_max, settle_cycles)
        if result.status in ("periodic", "failed") or result.status.startswith("period-") or t_run >= max_transient:
            return result


def _search(point, eng, events, t_from, t_run, max_period, tol, directions, t_max, settle_cycles) -> LimitCycle:
    """One shooting attempt on the run's events after ``t_from`` (see :func:`find_limit_cycle`)."""
    section = choose_section(events, t_from)
    if section is None:
        return LimitCycle("failed", f"no stick-slip: no break-away after {t_from:.3g} s of a {t_run:g} s run")
    hits = [ev for ev in events if ev.t >= t_from and section.matches(ev)]
    if len(hits) < 3:
        return LimitCycle("failed", f"no sustained stick-slip: {len(hits)} break-aways of pad {section.contact} in "
                          f"{t_run - t_from:.3g} s", section=section)
    # the run's own cycle rate: every gross slip onset (any pad breaking away while all stick), else the section's
    onsets = [ev for ev in events if ev.t >= t_from and ev.kind == "slip" and all(md == STICK for md in ev.modes_minus)]
    times = np.array([ev.t for ev in (onsets if len(onsets) >= 3 else hits)])
    intervals = np.diff(times)
    run_f = float(1.0 / intervals.mean())
    spread = float(intervals.std() / intervals.mean())
    states = np.array([shifted(point, ev.X_plus) for ev in hits])
    free = free_indices(point.system)
    scale = _scale(point, states[:, free])
    base = dict(section=section, run_frequency_hz=run_f, run_period_spread=spread)
    unstable = []
    failures = []
    for k in range(1, max_period + 1):
        if len(hits) <= k:
            break
        try:
            Y, T, evs, DP, dT, res, it = newton_orbit(point, states[-1], section, k, scale, engine=eng, tol=tol,
                                                      t_max=t_max)
        except EvaluationFailure as exc:
            failures.append(f"k={k}: {exc.reason}")
            continue
        inner = [shifted(point, ev.X_plus)[free] for ev in evs if section.matches(ev)][:-1]
        if any(np.max(np.abs(Z - Y[free]) / scale) < 1e-6 for Z in inner):
            failures.append(f"k={k}: converged to an orbit of a shorter period")
            continue
        mu = np.linalg.eigvals(DP)
        mu = mu[np.argsort(-np.abs(mu))]
        stable = bool(np.abs(mu).max() < 1.0)
        ratio, peak, trough, pattern = _orbit_summary(point, Y, section, T, evs, eng)
        orbit = dict(k=k, period_s=T, stick_slip_ratio=ratio, rod_force_peak=peak, rod_force_trough=trough,
                     multipliers=mu, stable=stable, pattern=pattern, state=Y, residual=res, newton_iterations=it, **base)
        if not stable:
            unstable.append((k, float(np.abs(mu).max()), orbit))
            continue
        distance = _approach(point, eng, states[-1], Y, section, scale, T / k, settle_cycles)
        if distance > APPROACH_TOL:
            return LimitCycle("irregular", f"a stable period-{k} orbit exists but the run does not approach it "
                              f"(scaled distance {distance:.2g} after {settle_cycles} more cycles)", **orbit)
        status = "periodic" if k == 1 else f"period-{k}"
        grad = {}
        if directions:
            grad = frequency_gradient(point, Y, section, k, list(directions.values()), DP, dT, T, engine=eng,
                                      names=list(directions), t_max=t_max)
        return LimitCycle(status, f"stable period-{k} orbit (max |multiplier| {np.abs(mu).max():.3g}), "
                          f"Newton residual {res:.2g} in {it} iterations", frequency_hz=k / T,
                          frequency_gradient=grad, **orbit)
    window = f"{t_from:.3g}..{t_run:.3g} s"
    if unstable:
        k, mu_max, orbit = min(unstable, key=lambda u: u[1])
        return LimitCycle("irregular", f"the period-{k} orbit is unstable (max |multiplier| {mu_max:.3g}); "
                          f"the run does not settle over {window} (cycle spread {spread:.2g})", **orbit)
    return LimitCycle("irregular", f"no periodic orbit near the run over {window} (" + "; ".join(failures) + ")", **base)


def _continue(point, eng, start, tol, directions, t_max) -> LimitCycle:
    sc = _scale(point, start.state[None, free_indices(point.system)])
    section, k = start.section, start.k
    try:
        Y, T, evs, DP, dT, res, it = newton_orbit(point, start.state, section, k, sc, engine=eng, tol=tol, t_max=t_max)
    except EvaluationFailure as exc:
        return LimitCycle("failed", f"continuation from the given orbit: {exc.reason}", section=section)
    mu = np.linalg.eigvals(DP)
    mu = mu[np.argsort(-np.abs(mu))]
    stable = bool(np.abs(mu).max() < 1.0)
    ratio, peak, trough, pattern = _orbit_summary(point, Y, section, T, evs, eng)
    grad = {}
    if directions and stable:
        grad = frequency_gradient(point, Y, section, k, list(directions.values()), DP, dT, T, engine=eng,
                                  names=list(directions), t_max=t_max)
    status = ("periodic" if k == 1 else f"period-{k}") if stable else "irregular"
    reason = (f"{'stable' if stable else 'unstable'} period-{k} orbit continued from a nearby point "
              f"(max |multiplier| {np.abs(mu).max():.3g}), Newton residual {res:.2g} in {it} iterations")
    return LimitCycle(status, reason, k=k, period_s=T, frequency_hz=k / T if stable else None, stick_slip_ratio=ratio,
                      rod_force_peak=peak, rod_force_trough=trough, multipliers=mu, stable=stable, pattern=pattern,
                      state=Y, section=section, residual=res, newton_iterations=it, frequency_gradient=grad)


def frequency_gradient(point: Point, Y: np.ndarray, section: Section, k: int, directions, DP, dT_dY, T, *,
                       engine=None, names=None, t_max: float = 10.0) -> dict:
    """d f_ss / d parameter at a fixed point Y* of P^k (implicit function theorem, see module docstring)."""
    _, T2, _, _, _, sens = return_map(point, Y, section, k, engine=engine, directions=directions, t_max=t_max)
    A = np.eye(DP.shape[0]) - DP
    out = {}
    for name, (dP, dTp) in zip(names or range(len(directions)), sens):
        dY = np.linalg.solve(A, dP)
        dT = float(dT_dY @ dY + dTp)
        out[name] = -k / T ** 2 * dT
    return out
