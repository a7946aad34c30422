"""A linear mechanical system with one frictional contact: the form of the thesis's reference models.

``M x'' + C x' + K x = f(t) - w * F``, with the relative velocity at the contact
``v_rel = w . x' + v_surface(t)`` and, in slip, ``F = mu(v_rel) * N``. In stick (switch law) ``F`` is
the constraint force that keeps ``v_rel = 0`` while ``|F| <= mu_s * N``.

SDOF mass on belt (eq. 2.6): ``w = [-1]``, ``v_surface = v`` (so ``v_rel = v - x'``).
3-DOF drivetrain (eq. 2.8): ``w = [0, 1, -1]`` (``v_rel = x2' - x3'``), ``f = [F_e(t), 0, 0]``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class LinearFrictionSystem:
    """M, C, K : (n, n) kg, N s/m, N/m; w : (n,) -; normal_force N; x0, v0 : (n,) m, m/s.

    ``force(t) -> (n,) N`` and ``surface_velocity(t) -> m/s`` (with its time derivative
    ``surface_acceleration``) describe the drive. ``dof_names`` label the coordinates. Written with
    :func:`model.friction._ops.ops_for` (as the thesis's models are), ``force`` and
    ``surface_velocity`` also accept a casadi symbol, which lets the regularized solver use CVODES;
    a drive that does not is integrated by scipy.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    w: np.ndarray
    normal_force: float
    force: Callable[[float], np.ndarray]
    surface_velocity: Callable[[float], float]
    surface_acceleration: Callable[[float], float]
    x0: np.ndarray
    v0: np.ndarray
    dof_names: tuple[str, ...]
    name: str = "system"

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    def relative_velocity(self, t, v):
        """v_rel for velocities ``v`` : (n,) or (n_steps, n) m/s at times ``t``."""
        v = np.asarray(v)
        vs = np.vectorize(self.surface_velocity)(t) if np.ndim(t) else self.surface_velocity(t)
        return v @ self.w + vs


@dataclass(frozen=True)
class SolverRun:
    """One integration a solver made: ``method``, tolerances, right-hand-side calls, wall time s, and
    ``failure`` (the integrator's reason, "" when it reached the end)."""

    method: str
    rtol: float
    atol: float
    n_rhs: int = 0
    wall_time_s: float = float("nan")
    failure: str = ""


@dataclass(frozen=True)
class SolverCheck:
    """What was checked before a trajectory was returned, and the estimated error.

    quantity : what the runs were compared on (e.g. the state on the output grid, each coordinate's
        difference over its range); runs : every :class:`SolverRun` made, in order (escalations
        included); compared : indices into ``runs`` of the pair whose difference is ``error``;
    error : the estimated error (dimensionless, in the units of ``quantity``), nan if no pair could
        be compared; error_by_coordinate : (2 n_dof,) the same per state ``[x..., v...]``;
    bound : the accepted largest ``error``; passed : ``error <= bound``.
    """

    quantity: str
    runs: tuple[SolverRun, ...]
    compared: tuple[int, int] | None
    error: float
    error_by_coordinate: np.ndarray
    bound: float
    passed: bool

    def summary(self) -> str:
        """One line: what was compared, the estimate, the bound and the verdict."""
        if self.compared is None:
            runs = "; ".join(f"{r.method} rtol {r.rtol:.0e}: {r.failure or 'finished'}" for r in self.runs)
            return f"not checked: {runs}"
        a, b = (self.runs[i] for i in self.compared)
        verdict = "passed" if self.passed else "FAILED"
        return (f"{a.method} rtol {a.rtol:.0e} vs {b.method} rtol {b.rtol:.0e}: {self.quantity} {self.error:.1e} "
                f"(bound {self.bound:.0e}) {verdict} after {len(self.runs)} runs")


@dataclass(frozen=True)
class Trajectory:
    """A solved time history.

    t : (n_steps,) s; x, v : (n_steps, n_dof) m, m/s; v_rel : (n_steps,) m/s;
    friction_force : (n_steps,) N (F in the system's equation, sign of v_rel in slip);
    stick : (n_steps,) bool, True where the contact sticks (exact for the switch law; for a
    regularized law, ``|v_rel| < stick_tolerance``); events : list of (t s, kind) with kind
    ``"stick"`` or ``"slip"`` (transitions located by root finding for the switch law).
    ``wall_time_s`` and ``n_rhs`` count every run the solver made (checks included); ``check`` says
    what was checked and the estimated error (None: not checked).
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    v_rel: np.ndarray
    friction_force: np.ndarray
    stick: np.ndarray
    dof_names: tuple[str, ...]
    events: list = field(default_factory=list)
    solver: str = ""
    wall_time_s: float = float("nan")
    n_rhs: int = 0
    stick_tolerance: float = 0.0
    check: SolverCheck | None = None
