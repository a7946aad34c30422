"""Reduced coordinates for the time simulation of a compiled rig: modes + static correction.

The compiled model's free state (structure + pad normal springs + wire, no tangential pad coupling)
is reduced to ``x = z - z_static = P q`` with ``P`` (n_free, m) spanning

* its undamped modes below ``cutoff_hz`` (the dynamics the sensors see), and
* the static responses ``K_free^-1 b`` to unit loads ``b`` where the nonlinear forces act (both pad
  directions w, r, the pad normals g and the wire row). Without them a truncated basis is too stiff
  at exactly the points where stick locks the structure to the disc (a lock is a constraint on
  ``w @ z``; the modes below 400 Hz alone give wrong stick frequencies).

The basis is M-orthonormalised and re-diagonalised, so ``P^T M P = I`` and the reduced stiffness with
the wire is diagonal. The wire and the pad friction are then applied as nonlinear forces: the linear
part keeps ``K_lin = K_free - k_w g g^T`` (the wire spring is removed and replaced by the clipped
tension) and ``C_lin = C_free - c_w g g^T``.

Constant force: with ``f_ch`` the chamber force and ``K_struct = K_lin - sum k_n g g^T`` the
structure without the linearised pads, the deviation equations are
``M x'' + C_lin x' + K_lin x = f0 + T g + sum friction`` with
``f0 = f_ch - K_struct z_s - sum N_i g_i`` (= minus the wire preload minus the static pad
tangential forces: at t = 0 friction must build up to hold the preload).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from core.errors import InputError
from core.threads import one_blas_thread


@dataclass(frozen=True, eq=False)
class ReducedRig:
    """Reduced simulation model (all rows act on q, shape (m,), m = number of reduced coordinates).

    P : (n_free, m) x = z - z_static = P q; M, C, K : (m, m) (M = I; C, K without the wire);
    f0 : (m,) N constant force (chamber + static pad normal forces, see module docstring);
    w, r : (n_contacts, m) pad slip rows (sliding direction, radial), m/s per q';
    g : (n_contacts, m) pad normal rows (penetration change, m); normal_force (n_contacts,) N,
    k_n, c_n (n_contacts,) N/m, N*s/m; wire_g (m,), wire_k N/m, wire_c N*s/m, speed m/s,
    elongation0 m (static wire elongation s0 - g_wire @ z_static); sensors (n_channels, m);
    disc_spin, caliper_angle (m,) rad rows (relative to the knuckle hub);
    frequencies_hz (m,) undamped frequencies of the reduced free state (with the wire);
    k_t, c_t, anchor0 (n_contacts,): the pads' stick springs (see ``compliant_stick``; None = rigid lock)."""
    P: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    f0: np.ndarray
    w: np.ndarray
    r: np.ndarray
    g: np.ndarray
    normal_force: np.ndarray
    k_n: np.ndarray
    c_n: np.ndarray
    wire_g: np.ndarray
    wire_k: float
    wire_c: float
    speed: float
    elongation0: float
    sensors: np.ndarray
    disc_spin: np.ndarray
    caliper_angle: np.ndarray
    frequencies_hz: np.ndarray
    cutoff_hz: float | None
    contact_names: tuple[str, ...]
    k_t: np.ndarray | None = None
    c_t: np.ndarray | None = None
    anchor0: np.ndarray | None = None

    @property
    def compliant_stick(self) -> bool:
        """Pads stick through tangential springs ``k_t`` (N/m) and dampers ``c_t`` (N*s/m) along ``w``;
        the springs' static stretch is ``w @ q - anchor0`` at q = 0 (``anchor0 = -w_free @ z_static``)."""
        return self.k_t is not None and bool(np.all(np.isfinite(self.k_t)))

    @property
    def m(self) -> int:
        return self.P.shape[1]

    @property
    def n_contacts(self) -> int:
        return self.w.shape[0]


def _caliper_angle_row(model) -> np.ndarray:
    """Free row (n_free,) of the caliper's rotation about the disc axle relative to the hub node."""
    names = model.full_names
    axis = None
    for j in model.spec.joints.values():
        if j.type == "revolute" and "disc" in (j.a, j.b):
            axis, hub = np.asarray(j.axis, float), (j.a if j.b == "disc" else j.b)
    e = np.zeros(len(names))
    for k, d in enumerate(("rx", "ry", "rz")):
        e[names.index(f"caliper.{d}")] += axis[k]
        if f"{hub}.{d}" in names:
            e[names.index(f"{hub}.{d}")] -= axis[k]
    return e @ model.free.T


@one_blas_thread
def reduce_rig(model, cutoff_hz: float | None = 400.0, static_correction: bool = True) -> ReducedRig:
    """Reduce a compiled (untruncated) rig for the time simulation (see the module docstring).

    Parameters
    ----------
    model : :class:`model.rig.compile.RigModel` compiled without ``truncate_hz``
    cutoff_hz : keep the free-state modes below this frequency (Hz); None keeps every coordinate
        (the exact model, for reference runs)
    static_correction : add the static responses to the nonlinear loads (recommended)
    """
    if model.truncated_hz is not None:
        raise InputError("compiled rig", "must be compiled without truncate_hz for the simulation",
                         model.truncated_hz, "compile_rig(spec) and pass cutoff_hz to the simulation instead")
    fr = model.free
    d = model.drive
    n = fr.n
    W = np.vstack([c.w for c in model.contacts])
    R = np.vstack([c.r for c in model.contacts])
    G = np.vstack([c.g for c in model.contacts])
    if cutoff_hz is None:
        basis = np.eye(n)
    else:
        if not cutoff_hz > 0:
            raise InputError("cutoff_hz", "must be > 0 Hz", cutoff_hz, "use e.g. 400 Hz")
        w2, phi = sla.eigh(0.5 * (fr.K + fr.K.T), fr.M)
        keep = np.sqrt(np.abs(w2)) / (2 * np.pi) < cutoff_hz
        basis = phi[:, keep]
        if static_correction:
            loads = np.vstack([W, R, G, d.g[None, :]]).T
            basis = np.column_stack([basis, np.linalg.solve(fr.K, loads)])
    # M-orthonormalise (drop dependent columns), then re-diagonalise with the free stiffness
    basis = basis / np.sqrt(np.einsum("ij,ij->j", basis, fr.M @ basis))
    Mb = basis.T @ fr.M @ basis
    lam, U = np.linalg.eigh(0.5 * (Mb + Mb.T))
    ok = lam > 1e-10 * lam.max()
    basis = basis @ (U[:, ok] / np.sqrt(lam[ok]))
    # with a high cut-off the static-correction columns are nearly dependent on the modes and one pass
    # leaves |M - I| above the exact path's 1e-6 (seen at 800 and 1000 Hz: "must have M = I"); a second
    # pass on what is left fixes it; at 400 Hz one pass already meets 1e-9 and the basis is untouched
    Mb = basis.T @ fr.M @ basis
    if not np.allclose(Mb, np.eye(Mb.shape[0]), rtol=0, atol=1e-9):
        lam, U = np.linalg.eigh(0.5 * (Mb + Mb.T))
        basis = basis @ (U / np.sqrt(lam))
    Kb = basis.T @ fr.K @ basis
    w2, V = np.linalg.eigh(0.5 * (Kb + Kb.T))
    return reduce_on_basis(model, basis @ V, cutoff_hz, np.sqrt(np.abs(w2)) / (2 * np.pi))


def reduce_on_basis(model, P: np.ndarray, cutoff_hz: float | None = None,
                    frequencies_hz: np.ndarray | None = None) -> ReducedRig:
    """The :class:`ReducedRig` of a compiled model on a given basis ``P`` (n_free, m): the fields
    :func:`reduce_rig` computes after choosing its basis (so ``reduce_on_basis(model, reduce_rig(model).P)``
    reproduces ``reduce_rig(model)``'s matrices; on a basis fixed at other parameter values K is then
    not diagonal, as the limit-cycle derivatives need). ``frequencies_hz`` (m,) Hz: the undamped
    frequencies of the reduced free state, computed from ``P^T K P`` when not given."""
    fr = model.free
    d = model.drive
    W = np.vstack([c.w for c in model.contacts])
    R = np.vstack([c.r for c in model.contacts])
    G = np.vstack([c.g for c in model.contacts])
    if frequencies_hz is None:
        Kb = P.T @ fr.K @ P
        frequencies_hz = np.sqrt(np.abs(np.linalg.eigvalsh(0.5 * (Kb + Kb.T)))) / (2 * np.pi)
    Kl = fr.K - d.k * np.outer(d.g, d.g)
    Cl = fr.C - d.c * np.outer(d.g, d.g)
    N0 = np.array([c.normal_force for c in model.contacts])
    kn = np.array([c.k_n for c in model.contacts])
    cn = np.array([c.c_n for c in model.contacts])
    zs = model.static.z
    f_ch = model.static.f - model.static.wire_tension * d.g
    K_struct = Kl - (G.T * kn) @ G
    f0 = f_ch - K_struct @ zs - G.T @ N0
    return ReducedRig(P=P, M=P.T @ fr.M @ P, C=P.T @ Cl @ P, K=P.T @ Kl @ P, f0=P.T @ f0,
                      w=W @ P, r=R @ P, g=G @ P, normal_force=N0, k_n=kn, c_n=cn,
                      wire_g=d.g @ P, wire_k=float(d.k), wire_c=float(d.c), speed=float(d.speed),
                      elongation0=float(d.s0 - d.g @ zs), sensors=fr.sensors @ P,
                      disc_spin=model.disc_spin @ P, caliper_angle=_caliper_angle_row(model) @ P,
                      frequencies_hz=frequencies_hz, cutoff_hz=cutoff_hz,
                      contact_names=tuple(c.name for c in model.contacts), **_stick_springs(model, W, zs))


def _stick_springs(model, W, zs) -> dict:
    law = model.spec.contact_law
    if not law.compliant_stick:
        return {}
    n = W.shape[0]
    return {"k_t": np.full(n, law.tangential_stiffness), "c_t": np.full(n, law.tangential_damping), "anchor0": -W @ zs}


def combine_pads(rig: ReducedRig) -> ReducedRig:
    """One equivalent contact for both pads (the single brake contact at r_e that eq. 4.10 assumes).

    Slip velocity = mean of the pads' rows, normal force = sum, normal rows = mean (exact for equal
    pad normal stiffnesses). In stick this leaves the differential pad motion (caliper twisting
    against the disc) free, i.e. the limit where the moment between the pads relaxes completely;
    with separate pads and an exact (rigid) stick the whole moment stays locked in the pad couple.
    With stick springs the combined spring is their sum on the mean slip: the differential spring
    (pad couple) is dropped too, so a combined run starts with the static couple released (a transient
    at t = 0; measured at 600 N preload: 23 m/s^2 at the sensors, 0.01 m/s^2 with separate pads).
    """
    from dataclasses import replace

    if not np.allclose(rig.k_n, rig.k_n[0], rtol=1e-6):
        raise InputError("pad normal stiffnesses", "must be equal to combine the pads", rig.k_n.tolist(),
                         "simulate the pads separately")
    mean = lambda a: a.mean(axis=0, keepdims=True)  # noqa: E731
    springs = {} if not rig.compliant_stick else {   # the pads' springs in parallel on the mean slip
        "k_t": np.array([rig.k_t.sum()]), "c_t": np.array([rig.c_t.sum()]),
        "anchor0": np.array([rig.k_t @ rig.anchor0 / rig.k_t.sum()])}
    return replace(rig, w=mean(rig.w), r=mean(rig.r), g=mean(rig.g), normal_force=np.array([rig.normal_force.sum()]),
                   k_n=np.array([rig.k_n.sum()]), c_n=np.array([rig.c_n.sum()]), contact_names=("pads combined",),
                   **springs)
