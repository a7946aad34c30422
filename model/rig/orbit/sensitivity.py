"""The rig's stick-slip orbit as a function of named parameters, with exact-through-the-orbit derivatives.

:func:`stick_slip_orbit` (front door): compile the rig spec with ``values``, reduce it, find the
limit cycle of the exact switch-law path (:func:`model.rig.orbit.limit_cycle.find_limit_cycle`) and, for
each path in ``derivatives``, d f_ss / d parameter.

Where the derivative comes from. The orbit is differentiated exactly (implicit function theorem on
the shooting equations, forward sensitivities through the closed forms) given the derivatives of
the reduced system's fields (K, C, f0, N0, k_n, c_n, e0, anchors, k_t, c_t, drive speed, mu_s, mu_d).
Those come from central differences of the compile step on a FIXED reduction basis (the nominal
point's ``P``, :func:`model.rig.sim.reduce.reduce_on_basis`):

* fixed basis, because the basis itself (eigenvectors, modes kept below the cut-off) is not a smooth
  function of the parameters (a mode crossing the cut-off switches it), while the projection of the
  compiled M, C, K on a fixed P is;
* the compile step is smooth in the supported parameters: K and C are linear in the bushing
  stiffness and in ``contact_law.tangential_stiffness``; the static state solves a smooth equation
  (Newton on eq. 5.1's power law at a penetration > 0, converged quadratically, so its residual
  does not move the differences); the pad damping is ``c_max`` on the saturated side of its STEP
  (constant); ``friction.*`` and ``drive.speed`` enter linearly. A relative step of 1e-4 leaves a
  truncation error ~1e-8 and a round-off error ~1e-12 of the fields.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from model.friction import SwitchLaw
from model.rig.orbit.limit_cycle import LimitCycle, find_limit_cycle
from model.rig.orbit.poincare import Point, _axpy, zero_direction
from model.rig.sim.exact import contact_system, friction_of
from model.solve.switch_exact import Friction
from model.rig.sim.reduce import ReducedRig, combine_pads, reduce_on_basis, reduce_rig

SUPPORTED = ("bushing.", "friction.mu_s", "friction.mu_d", "contact_law.tangential_stiffness", "drive.speed")


def disc_spin_direction(rig: ReducedRig) -> np.ndarray:
    """d (m,): the reduced coordinates of the pure disc spin (P d = the free coordinate z[0]; exact, the
    basis holds it as the static response to the wire load)."""
    e0 = np.zeros(rig.P.shape[0])
    e0[0] = 1.0
    return np.linalg.lstsq(rig.P, e0, rcond=None)[0]


def rig_point(rig: ReducedRig, law) -> Point:
    """The exact path's :class:`Point` of a reduced rig and a switch law (delta = 0)."""
    return Point(contact_system(rig), friction_of(law), disc_spin_direction(rig))


def _law(spec) -> SwitchLaw:
    return SwitchLaw(mu_s=spec.friction.mu_s, mu_k=spec.friction.mu_d)


def _point_at(spec, values, P, pads, cutoff_hz):
    from model.rig.compile import compile_rig
    from model.rig.spec.params import with_values

    s = with_values(spec, values)
    rig = reduce_on_basis(compile_rig(s), P, cutoff_hz)
    if pads == "combined":
        rig = combine_pads(rig)
    return rig_point(rig, _law(s))


def field_derivative(spec, path: str, P: np.ndarray, point: Point, *, pads: str = "separate", cutoff_hz=None,
                     rel_step: float = 1e-4) -> Point:
    """d(system fields, law)/d(path) at ``point`` (the reduced system of ``spec`` on the basis P), as a
    :class:`Point` holding derivatives. ``friction.mu_s|mu_d`` and ``drive.speed`` enter the reduced
    system linearly and nowhere else (the compiled matrices do not depend on them): exact directions.
    Other paths: central differences of the compile step on the basis P (see the module docstring)."""
    from core.errors import InputError
    from model.rig.spec.params import get_parameter

    if not any(path == p or (p.endswith(".") and path.startswith(p)) for p in SUPPORTED):
        raise InputError("derivative parameter", f"must be one of {SUPPORTED}", path,
                         "use a bushing stiffness, friction.mu_s/mu_d, contact_law.tangential_stiffness or drive.speed")
    zero = zero_direction(point)
    if path == "friction.mu_s":
        return replace(zero, law=Friction(1.0, 0.0))
    if path == "friction.mu_d":
        return replace(zero, law=Friction(0.0, 1.0))
    if path == "drive.speed":
        return replace(zero, system=replace(zero.system, wire_speed=1.0))
    p0, _ = get_parameter(spec, path)
    h = rel_step * abs(p0) if p0 != 0 else rel_step
    plus = _point_at(spec, {path: p0 + h}, P, pads, cutoff_hz)
    minus = _point_at(spec, {path: p0 - h}, P, pads, cutoff_hz)
    diff = _axpy(plus, -1.0, minus)                       # field by field: (plus - minus) / 2h
    return _axpy(zero_direction(diff), 1.0 / (2 * h), diff)


def stick_slip_orbit(spec, values: dict | None = None, *, derivatives=(), cutoff_hz: float | None = 400.0,
                     pads: str = "separate", basis: np.ndarray | None = None, transient: float = 3.0,
                     max_transient: float = 12.0, max_period: int = 4, start: LimitCycle | None = None) -> LimitCycle:
    """The stick-slip limit cycle of ``spec`` (+ ``values``) with the switch law of its friction block
    (mu_s, mu_d), and d f_ss / d p for each path in ``derivatives`` (Hz per SI unit).

    ``basis``: a fixed reduction basis (default: the reduction of this point); finite differences of
    the orbit must use one basis for all points to be comparable with the derivatives. ``start``: an
    orbit of a nearby point to continue from (Newton from its section state, no transient)."""
    from model.rig.compile import compile_rig
    from model.rig.spec.params import with_values

    s = with_values(spec, values or {})
    model = compile_rig(s)
    rig = reduce_rig(model, cutoff_hz) if basis is None else reduce_on_basis(model, basis, cutoff_hz)
    P = rig.P
    if pads == "combined":
        rig = combine_pads(rig)
    point = rig_point(rig, _law(s))
    directions = {path: field_derivative(s, path, P, point, pads=pads, cutoff_hz=cutoff_hz) for path in derivatives}
    return find_limit_cycle(point, transient=transient, max_transient=max_transient, max_period=max_period,
                            directions=directions, start=start)
