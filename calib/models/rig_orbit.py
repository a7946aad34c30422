"""Stick-slip features of the rig from its limit cycle (exact switch-law path), with their derivatives.

With ``options = { time_domain = true, friction = "switch", stick_slip = "limit_cycle" }`` the rig
adapter (:mod:`calib.models.rig`) takes its stick-slip features from the periodic orbit of the exact
switch-law rig (:mod:`model.rig.orbit`) instead of counting the cycles of one driven run:

- the run: rest at the static state, the exact event-driven path (:mod:`model.solve.switch_exact`)
  for ``transient`` s, extended to ``max_transient`` s before a case is called irregular (a run can
  hover near an unstable orbit before it settles); study options ``duration`` / ``max_duration``;
- shooting on the Poincare map at the gross slip onset for a period-k orbit (k <= ``max_period``),
  Floquet multipliers; the orbit counts only if it is stable and the run, continued for up to
  ``settle_cycles`` cycles, comes onto it (:func:`model.rig.orbit.limit_cycle.find_limit_cycle`);
- features of a counted orbit: ``stick_slip_frequency`` = k / period (Hz), ``stick_slip_ratio`` = time
  with both pads stuck / time with a pad slipping over the orbit (the pads' own flags),
  ``stick_fraction`` = ratio / (1 + ratio), ``peak_rod_force`` = the largest wire tension on the orbit.

An irregular run (unstable orbit, none near the run, a stable one the run does not reach within
``settle_cycles``) has no orbit frequency, and none is made up. Its ``stick_slip_frequency`` is the
run's own mean rate of gross slip onsets over the window the search judged (the long-run average an
irregular rig shows, as the rig's own 3.49 Hz is), ``stick_slip_frequency_uncertainty`` the standard
error of that mean (:func:`rate_uncertainty`), ``stick_slip_periodic`` 0 (1 on a stable orbit, whose
uncertainty is 0). The objective combines that uncertainty with the target's and charges for it
(:func:`calib.problem.objective.target_residuals`). The other stick-slip features exist only on a counted
orbit (an irregular run has no orbit to read them off). No sustained stick-slip is an
:class:`~core.errors.EvaluationFailure` with the search's reason.

Derivatives (:func:`orbit_frequency_gradient`, used by :mod:`calib.models.rig_jacobian`): a stable
orbit's f_ss is a smooth function of the parameters while its event pattern does not change; its
gradient is the implicit function theorem on the shooting equations
(:func:`model.rig.orbit.limit_cycle.frequency_gradient`), given the derivatives of the reduced system's
fields (:func:`point_difference` of two compiles on the orbit's FIXED reduction basis, as in
:mod:`model.rig.orbit.sensitivity`, here through the adapter's cached structure so that a direction
may move several paths at once (a tie) and any path the compile step is smooth in).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from calib.common.baseline import BASELINE
from core.errors import EvaluationFailure, InputError

PADS = ("separate", "combined")


@dataclass(frozen=True)
class OrbitSearch:
    """How the adapter looks for the orbit (module docstring). Times in s, cut-off in Hz."""

    pads: str = "separate"
    cutoff_hz: float = BASELINE.cutoff_hz
    transient: float = 6.0
    max_transient: float = 6.0
    max_period: int = 1
    # a stable orbit with |multiplier| <= 0.9 is reached from 0.1 to 1e-3 (APPROACH_TOL) in <= 44 cycles;
    # a run that takes longer counts as irregular (its rate with its uncertainty, not a failure)
    settle_cycles: int = 50

    def __post_init__(self):
        if self.pads not in PADS:
            raise InputError("model.options.pads", f"must be one of {PADS}", self.pads, 'write pads = "separate"')
        if not 0 < self.transient <= self.max_transient:
            raise InputError("model.options.max_duration", "must be >= the duration (the orbit search's first run)",
                             (self.transient, self.max_transient), "give max_duration >= duration")
        if not (isinstance(self.max_period, int) and 1 <= self.max_period <= 8):
            raise InputError("model.options.max_period", "must be an integer 1 .. 8", self.max_period,
                             "write max_period = 2")


@dataclass(frozen=True, eq=False)
class Orbit:
    """The orbit search at one parameter point: ``cycle`` the :class:`~model.rig.orbit.limit_cycle.LimitCycle`,
    ``point`` the exact path's system there, ``basis`` P (n_free, m) its reduction basis."""

    cycle: object
    point: object
    basis: np.ndarray


def orbit_point(compiled, law, search: OrbitSearch, basis: np.ndarray | None = None):
    """(Point, basis P) of the compiled rig with the switch ``law``: reduced on its own basis (default)
    or on ``basis``; pads combined if the search says so."""
    from model.rig.orbit.sensitivity import reduce_on_basis, rig_point
    from model.rig.sim.reduce import combine_pads, reduce_rig

    rig = (reduce_rig(compiled, search.cutoff_hz) if basis is None
           else reduce_on_basis(compiled, basis, search.cutoff_hz))
    P = rig.P
    if search.pads == "combined":
        rig = combine_pads(rig)
    return rig_point(rig, law), P


def find_orbit(compiled, law, search: OrbitSearch) -> Orbit:
    """The orbit search (module docstring) on the compiled rig with the switch ``law``."""
    from model.rig.orbit.limit_cycle import find_limit_cycle

    point, P = orbit_point(compiled, law, search)
    cycle = find_limit_cycle(point, transient=search.transient, max_transient=search.max_transient,
                             max_period=search.max_period, settle_cycles=search.settle_cycles)
    return Orbit(cycle, point, P)


def counted(orbit: Orbit) -> bool:
    """True when the run settles on a stable orbit (its frequency is the model's f_ss)."""
    return orbit.cycle.periodic and orbit.cycle.frequency_hz is not None


def orbit_features(orbit: Orbit, search: OrbitSearch) -> dict:
    """The stick-slip features at ``orbit`` (module docstring); EvaluationFailure without sustained
    stick-slip."""
    lc = orbit.cycle
    if counted(orbit):
        ratio = float(lc.stick_slip_ratio)
        return {"stick_slip_frequency": float(lc.frequency_hz), "stick_slip_frequency_uncertainty": 0.0,
                "stick_slip_periodic": 1.0, "stick_slip_ratio": ratio, "stick_fraction": ratio / (1.0 + ratio),
                "peak_rod_force": float(lc.rod_force_peak)}
    if lc.status == "failed" or lc.run_frequency_hz is None:
        raise EvaluationFailure(f"no stick-slip orbit ({lc.status}): {lc.reason}")
    rate = float(lc.run_frequency_hz)
    return {"stick_slip_frequency": rate, "stick_slip_frequency_uncertainty": rate_uncertainty(lc, search),
            "stick_slip_periodic": 0.0}


# an irregular sequence's intervals are correlated: the scatter of 3 s windows' rates of 24 s runs was
# measured at 0.14 .. 3.9 x (median 1.0) the naive standard error of their intervals (13 irregular
# points of the main study's box); the naive error is inflated by this factor
CORRELATION_INFLATION = 2.0


def rate_uncertainty(lc, search: OrbitSearch) -> float:
    """Standard error (Hz) of an irregular run's mean rate over the window the search judged it on
    (the last 2/3 of a run that was not extended, the last 1/2 of an extended one): rate x cycle spread
    / sqrt(n intervals) x CORRELATION_INFLATION."""
    rate, spread = float(lc.run_frequency_hz), float(lc.run_period_spread)
    window = search.max_transient * (2 / 3 if search.max_transient == search.transient else 1 / 2)
    n = max(1.0, window * rate - 1.0)
    return CORRELATION_INFLATION * rate * spread / math.sqrt(n)


def point_difference(plus, minus, step: float):
    """(plus - minus) / (2 step), field by field, of two exact-path Points with the same structure: the
    derivative of the system fields and of the friction coefficients along a parameter direction."""
    from model.rig.orbit.poincare import Point
    from model.solve.switch_exact import ContactSystem, Friction

    def diff(a, b):
        if a is None or b is None:
            return a
        if isinstance(a, np.ndarray):
            return (np.asarray(a, float) - np.asarray(b, float)) / (2 * step)
        return (a - b) / (2 * step)

    fields = {f.name: diff(getattr(plus.system, f.name), getattr(minus.system, f.name))
              for f in dataclasses.fields(ContactSystem)}
    law = Friction((plus.law.mu_s - minus.law.mu_s) / (2 * step), (plus.law.mu_k - minus.law.mu_k) / (2 * step))
    return Point(ContactSystem(**fields), law, plus.d)


EXACT = "exact: implicit function theorem on the stable orbit's shooting equations"
SKELETON = ("model: an irregular run's rate differentiated as the unstable period-k orbit it moves around "
            "(implicit function theorem on that orbit)")


def orbit_frequency_gradient(orbit: Orbit, directions: dict) -> tuple[dict, str]:
    """({name: d f_ss / d t}, how) along each direction ({name: Point of field derivatives per unit t}).

    A counted orbit: exact, the implicit function theorem at the orbit (Newton on P^k from its own
    fixed point: one return map, then the sensitivities). An irregular run: its rate is not a smooth
    function of the parameters; the derivative given is that of the unstable period-k orbit the search
    found near the run (the skeleton the irregular motion moves around, the leading term of a cycle
    expansion of the mean rate), labelled as a model. EvaluationFailure when there is no orbit."""
    from model.rig.orbit.limit_cycle import frequency_gradient, newton_orbit
    from model.solve.switch_exact import Engine

    lc = orbit.cycle
    if lc.state is None or lc.section is None or lc.k < 1:
        raise EvaluationFailure(f"no gradient of f_ss: {lc.status} without a periodic orbit ({lc.reason})")
    point = orbit.point
    eng = Engine(point.system, point.law)
    Y, T, _, DP, dT, _, _ = newton_orbit(point, lc.state, lc.section, lc.k, _newton_scale(point, lc.state), engine=eng)
    grad = frequency_gradient(point, Y, lc.section, lc.k, list(directions.values()), DP, dT, T, engine=eng,
                              names=list(directions))
    return grad, (EXACT if counted(orbit) else SKELETON)


def _newton_scale(point, Y: np.ndarray) -> np.ndarray:
    """Per-entry scale of a section state's free entries for Newton's residual: block-wise (q, q', anchors)
    by the block's norm, as the orbit search scales its own Newton (model.rig.orbit.limit_cycle)."""
    s = point.system
    m, nc = s.m, s.n_contacts
    blocks = [slice(0, m), slice(m, 2 * m)] + ([slice(2 * m, 2 * m + nc)] if s.compliant else [])
    scale = np.ones(blocks[-1].stop)
    for b in blocks:
        scale[b] = max(float(np.linalg.norm(Y[b])), 1e-300)
    return scale
