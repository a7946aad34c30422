"""Right-hand side, exact Jacobian and force terms of the reduced rig with a smooth friction law.

State ``y = [q, q']`` (2m,) of :class:`model.rig.sim.reduce.ReducedRig` (``M = I``). Forces on q:

* linear structure: ``-K q - C q'`` (pads' normal springs included, wire excluded);
* constant ``f0`` (chamber force and static pad normal forces);
* wire: ``+T g_w`` with ``T = max(0, k_w (e0 + v t - g_w q) + c_w (v - g_w q'))`` (a wire cannot push);
* pad i: isotropic friction in the pad plane against the slip velocity ``u_i = (w_i q', r_i q')``,
  ``-mu(|u_i|) N_i [w_i; r_i]^T u_i / |u_i|`` with the normal force
  ``N_i = max(0, N0_i + k_n g_i q + c_n g_i q')``. The speed is floored, ``s = sqrt(|u|^2 + 1e-24)``
  m/s, so ``mu(s)/s`` tends to ``dmu_dv(0)`` (the viscous "stick" of a regularised law) and the
  expression is differentiable at u = 0 (needed by the AD Jacobian of the casadi integrator).
"""
from __future__ import annotations

import numpy as np


SPEED_FLOOR = 1e-12  # m/s, s = sqrt(|u|^2 + SPEED_FLOOR^2): keeps u/|u| differentiable at u = 0


def _phi(law, s):
    """mu(s)/s and (dmu/ds - mu/s)/s^2 at the floored speed s (n,) > 0."""
    s = np.asarray(s, float)
    mu = np.asarray(law.mu(s), float)
    dmu = np.asarray(law.dmu_dv(s), float)
    return mu / s, (dmu - mu / s) / s ** 2


def floored_speed(u):
    """|u| over the last axis with the floor SPEED_FLOOR (m/s)."""
    return np.sqrt(np.sum(u * u, axis=-1) + SPEED_FLOOR ** 2)


class SmoothEquations:
    """``rhs(t, y)``, ``jac(t, y)`` and the force terms of the reduced rig with ``law``."""

    def __init__(self, rig, law, radial: bool = False):
        self.rig, self.law, self.m = rig, law, rig.m
        self.A = np.stack([rig.w, rig.r], axis=1) if radial else rig.w[:, None, :]   # (n_c, 1|2, m)
        self.calls = 0
        m = self.m
        self._J = np.zeros((2 * m, 2 * m))
        self._J[:m, m:] = np.eye(m)

    # -- pieces (vectorised over time where noted) ---------------------------------------------
    def tension(self, t, q, qd):
        """Wire tension (N); q, qd : (m,) or (n_t, m), t scalar or (n_t,)."""
        r = self.rig
        raw = r.wire_k * (r.elongation0 + r.speed * np.asarray(t) - q @ r.wire_g) + r.wire_c * (r.speed - qd @ r.wire_g)
        return np.maximum(raw, 0.0)

    def normal_forces(self, q, qd):
        """(…, n_c) N."""
        r = self.rig
        return np.maximum(r.normal_force + (q @ r.g.T) * r.k_n + (qd @ r.g.T) * r.c_n, 0.0)

    def slip_velocities(self, qd):
        """(…, n_c, 2) m/s: (sliding direction, radial) relative velocity disc - pad."""
        return np.einsum("cjm,...m->...cj", self.A, qd)

    def friction(self, q, qd):
        """Friction force magnitudes along the sliding direction and radial, (…, n_c, 2) N on the
        system (negative of the slip velocity's direction), and the forces on q (…, m)."""
        u = self.slip_velocities(qd)
        s = floored_speed(u)
        phi, _ = _phi(self.law, s.ravel())
        phi = phi.reshape(s.shape)
        F = -(phi * self.normal_forces(q, qd))[..., None] * u
        return F, np.einsum("...cj,cjm->...m", F, self.A)

    def forces(self, t, q, qd):
        """Named generalized forces (…, m): structure (-Kq - Cq'), damping (-Cq'), wire, friction, f0."""
        r = self.rig
        T = self.tension(t, q, qd)
        _, Ff = self.friction(q, qd)
        return {"elastic": -(q @ r.K.T), "damping": -(qd @ r.C.T), "wire": T[..., None] * r.wire_g,
                "friction": Ff, "constant": np.broadcast_to(r.f0, np.shape(q))}

    def acceleration(self, t, q, qd):
        f = self.forces(t, q, qd)
        return f["elastic"] + f["damping"] + f["wire"] + f["friction"] + f["constant"]

    # -- integrator interface ------------------------------------------------------------------
    def rhs(self, t, y):
        self.calls += 1
        m, r = self.m, self.rig
        q, qd = y[:m], y[m:]
        raw = r.wire_k * (r.elongation0 + r.speed * t - r.wire_g @ q) + r.wire_c * (r.speed - r.wire_g @ qd)
        a = r.f0 - r.K @ q - r.C @ qd + max(raw, 0.0) * r.wire_g
        N = np.maximum(r.normal_force + r.g @ q * r.k_n + r.g @ qd * r.c_n, 0.0)
        u = self.A @ qd                                  # (n_c, 2)
        phi, _ = _phi(self.law, floored_speed(u))
        a -= np.einsum("c,cj,cjm->m", phi * N, u, self.A)
        return np.concatenate((qd, a))

    def jac(self, t, y):
        m, r = self.m, self.rig
        q, qd = y[:m], y[m:]
        J = self._J
        Jq = -r.K.copy()
        Jv = -r.C.copy()
        raw = r.wire_k * (r.elongation0 + r.speed * t - r.wire_g @ q) + r.wire_c * (r.speed - r.wire_g @ qd)
        if raw > 0:
            Jq -= r.wire_k * np.outer(r.wire_g, r.wire_g)
            Jv -= r.wire_c * np.outer(r.wire_g, r.wire_g)
        Nraw = r.normal_force + r.g @ q * r.k_n + r.g @ qd * r.c_n
        N = np.maximum(Nraw, 0.0)
        u = self.A @ qd
        phi, dphi = _phi(self.law, floored_speed(u))
        for i in range(r.n_contacts):
            Ai = self.A[i]
            local = phi[i] * np.eye(u.shape[1]) + dphi[i] * np.outer(u[i], u[i])
            Jv -= N[i] * Ai.T @ local @ Ai
            if Nraw[i] > 0:
                fdir = phi[i] * (Ai.T @ u[i])
                Jq -= r.k_n[i] * np.outer(fdir, r.g[i])
                Jv -= r.c_n[i] * np.outer(fdir, r.g[i])
        J[m:, :m] = Jq
        J[m:, m:] = Jv
        return J.copy()


def casadi_ode(rig, law, radial: bool = False, energy: bool = False):
    """The same right-hand side as :meth:`SmoothEquations.rhs` as a casadi SX ODE dict (x, t, ode).

    ``energy``: append three integrals (J) of the power of the wire on the system, of the pad
    friction and of the linear damping (``-q'^T C q'``), so an energy balance is checked within the
    integrator's own tolerance (they do not feed back into the motion)."""
    import casadi as ca

    m = rig.m
    q, qd, t = ca.SX.sym("q", m), ca.SX.sym("qd", m), ca.SX.sym("t")
    D = ca.DM
    g = D(rig.wire_g)
    raw = rig.wire_k * (rig.elongation0 + rig.speed * t - ca.dot(g, q)) + rig.wire_c * (rig.speed - ca.dot(g, qd))
    a = D(rig.f0) - ca.mtimes(D(rig.K), q) - ca.mtimes(D(rig.C), qd) + ca.fmax(raw, 0) * g
    p_wire = ca.fmax(raw, 0) * ca.dot(g, qd)
    p_damp = -ca.dot(qd, ca.mtimes(D(rig.C), qd))
    p_fric = 0
    for i in range(rig.n_contacts):
        gi, wi, ri = D(rig.g[i]), D(rig.w[i]), D(rig.r[i])
        N = ca.fmax(rig.normal_force[i] + rig.k_n[i] * ca.dot(gi, q) + rig.c_n[i] * ca.dot(gi, qd), 0)
        uw, ur = ca.dot(wi, qd), (ca.dot(ri, qd) if radial else 0)
        s = ca.sqrt(uw * uw + ur * ur + SPEED_FLOOR ** 2)
        a -= law.mu(s) / s * N * (uw * wi + ur * ri)
        p_fric -= law.mu(s) / s * N * (uw * uw + ur * ur)
    if energy:
        work = ca.SX.sym("work", 3)
        return {"x": ca.vertcat(q, qd, work), "t": t, "ode": ca.vertcat(qd, a, p_wire, p_fric, p_damp)}
    return {"x": ca.vertcat(q, qd), "t": t, "ode": ca.vertcat(qd, a)}
