"""Craig-Bampton reduction of a flexible body's FE model (Craig & Bampton 1968).

Coordinates of the reduced body: the 6 physical DOFs (global axes) of every interface node, then
``n_modes`` fixed-interface modal amplitudes (mass-normalised, so kg^0.5*m). With all interior modes
kept the reduction is exact (a change of basis); the interface constraint modes carry the rigid-body
motion, so no floating frame is needed for small motion.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from core.errors import InputError
from model.rig.compile.fe import FEModel


@dataclass(frozen=True, eq=False)
class CBBody:
    """Reduced body.

    T : (n_fe_dof, n_cb) FE DOFs from reduced coordinates (u_fe = T @ q_cb)
    K, M : (n_cb, n_cb) reduced stiffness and mass
    interface : names of the interface nodes, in coordinate order (6 coordinates each)
    n_modes : retained fixed-interface modes; fixed_frequencies_hz : (n_modes,) their frequencies
    """
    fe: FEModel
    interface: tuple[str, ...]
    n_modes: int
    T: np.ndarray
    K: np.ndarray
    M: np.ndarray
    fixed_frequencies_hz: np.ndarray

    @property
    def n(self) -> int:
        return self.T.shape[1]

    def coordinate_names(self) -> list[str]:
        names = [f"{self.fe.name}.{node}.{d}" for node in self.interface for d in ("ux", "uy", "uz", "rx", "ry", "rz")]
        return names + [f"{self.fe.name}.mode{i + 1}" for i in range(self.n_modes)]

    def node_rows(self, node: str) -> np.ndarray:
        """(6, n_cb): displacement and rotation of any FE node from the reduced coordinates."""
        return self.T[self.fe.dofs(node), :]


def reduce(fe: FEModel, interface: list[str] | tuple[str, ...], n_modes: int | str) -> CBBody:
    """Craig-Bampton reduction with the given interface nodes and ``n_modes`` fixed-interface modes
    (an int, or ``"all"`` for the exact change of basis)."""
    interface = tuple(interface)
    for node in interface:
        if node not in fe.node_names:
            raise InputError(f"flexible body '{fe.name}'", "interface node must exist", node, f"use one of {fe.node_names}")
    if not interface:
        raise InputError(f"flexible body '{fe.name}'", "needs at least one interface node", (), "connect it to something")
    b = np.concatenate([fe.dofs(n) for n in interface])
    i = np.setdiff1d(np.arange(fe.K.shape[0]), b)
    n_int = len(i)
    n_modes = n_int if n_modes == "all" else int(n_modes)
    if not 0 <= n_modes <= n_int:
        raise InputError(f"flexible body '{fe.name}'.modes", f"must be between 0 and {n_int} (interior DOFs)", n_modes,
                         "retain fewer modes or refine the mesh")
    Kii, Kib = fe.K[np.ix_(i, i)], fe.K[np.ix_(i, b)]
    Mii = fe.M[np.ix_(i, i)]
    psi = -np.linalg.solve(Kii, Kib) if n_int else np.zeros((0, len(b)))
    if n_modes:
        w2, phi = sla.eigh(Kii, Mii, subset_by_index=[0, n_modes - 1])
    else:
        w2, phi = np.zeros(0), np.zeros((n_int, 0))
    T = np.zeros((fe.K.shape[0], len(b) + n_modes))
    T[b, :len(b)] = np.eye(len(b))
    T[np.ix_(i, np.arange(len(b)))] = psi
    T[np.ix_(i, np.arange(len(b), len(b) + n_modes))] = phi
    K = T.T @ fe.K @ T
    M = T.T @ fe.M @ T
    return CBBody(fe, interface, n_modes, T, 0.5 * (K + K.T), 0.5 * (M + M.T), np.sqrt(np.maximum(w2, 0)) / (2 * np.pi))
