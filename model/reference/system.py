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
    ``surface_acceleration``) describe the drive. ``dof_names`` label the coordinates.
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
class Trajectory:
    """A solved time history.

    t : (n_steps,) s; x, v : (n_steps, n_dof) m, m/s; v_rel : (n_steps,) m/s;
    friction_force : (n_steps,) N (F in the system's equation, sign of v_rel in slip);
    stick : (n_steps,) bool, True where the contact sticks (exact for the switch law; for a
    regularized law, ``|v_rel| < stick_tolerance``); events : list of (t s, kind) with kind
    ``"stick"`` or ``"slip"`` (transitions located by root finding for the switch law).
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
