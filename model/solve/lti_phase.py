"""Closed-form phases of a piecewise-linear system, and event location that cannot miss a crossing.

A phase is ``x' = A x + B u``, ``u' = N u`` with ``N`` nilpotent of index <= 2 (``u`` holds constants
and a ramp: ``u(tau) = u0 + tau N u0``). With ``A = V diag(lam) V^-1`` (diagonalisable, nonsingular)
and ``G`` the particular-solution map (``A G - G N = -B``)::

    x(tau) = G u(tau) + V exp(lam tau) eta0,      eta0 = V^-1 (x0 - G u0).

A linear functional ``h = c_x x + c_u u`` of the state is then
``h(tau) = p(tau) + sum_j a_j exp(lam_j tau)`` with ``p`` affine and ``a_j = (c_x V)_j eta0_j``: its
second derivative is bounded on ``[t1, t2]`` by

    B2 = sum_j |a_j| |lam_j|^2 exp(Re lam_j t1) max(1, exp(Re lam_j (t2 - t1)))

(the affine part has none). That bound gives a *certificate* that ``h`` has no root between two
samples (``h >= h1 + h1' s - B2 s^2 / 2`` from the left end, the same from the right end; the
interval is root-free when those two parabolas' positive reaches cover it), so a shallow crossing
(the slip velocity dipping through zero between samples) is found however fast the modes are: an
interval that cannot be certified is bisected until it can, or until a sign change is bracketed and
the derivative bound proves the root unique (then ``brentq`` to ~1e-14 s). Stiff, heavily damped
modes (pad normal dampers, ``|lam| ~ 2e5 /s``) only enlarge ``B2`` right after an event, where
their amplitude lives.

Conjugate pairs are kept once (weight 2, real part taken), real eigenvalues once (weight 1).
Derivatives of the flow with respect to ``A`` and ``B`` (for shooting and parameter sensitivities)
use the Frechet derivative of ``exp(A tau)`` in the eigenbasis (divided differences of
``exp(lam tau)``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from core.errors import EvaluationFailure

MAX_CONDITION = 1e8      # eigenvector condition above which the closed form is refused (accuracy ~ cond * eps)
ROOT_XTOL = 1e-14        # s, absolute tolerance of the located roots (the issue asks 1e-10 s)
MIN_INTERVAL = 1e-12     # s, bisection stops here: a tangency that is not resolved at this scale is skipped


@dataclass
class Rows:
    """Linear functionals of a phase's state ``[x; u]`` in closed-form pieces (k functionals).

    poly : (k, n_u) -- the part ``c_x G + c_u`` acting on ``u(tau)``; modal : (k, n_modes) complex --
    ``(c_x V) * weight``."""
    poly: np.ndarray
    modal: np.ndarray


class LTIPhase:
    """The closed form of one phase (see the module docstring).

    Parameters
    ----------
    A : (n, n) state matrix (nonsingular, diagonalisable); B : (n, n_u) input matrix;
    N : (n_u, n_u) nilpotent (N @ N = 0) input dynamics.

    Raises
    ------
    EvaluationFailure when ``A`` is singular or too close to defective for the closed form.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, N: np.ndarray, name: str = "phase"):
        A, B, N = (np.asarray(a, float) for a in (A, B, N))
        if np.any(N @ N):
            raise ValueError("LTIPhase: N must be nilpotent of index <= 2 (constants and a ramp)")
        self.A, self.B, self.N, self.name = A, B, N, name
        if A.shape[0] == 0:     # everything held (e.g. a 1-DOF system in stick): only the inputs move
            lam, V = np.zeros(0, complex), np.zeros((0, 0), complex)
            self.condition = 1.0
        else:
            lam, V = np.linalg.eig(A)
            self.condition = float(np.linalg.cond(V))
        if not np.isfinite(self.condition) or self.condition > MAX_CONDITION:
            raise EvaluationFailure(f"{name}: the phase matrix is (nearly) defective (eigenvector condition "
                                    f"{self.condition:.3g}); the closed form is not accurate there, use the integrator")
        if lam.size and np.min(np.abs(lam)) <= 1e-13 * np.max(np.abs(lam)):
            raise EvaluationFailure(f"{name}: the phase matrix is singular (a free rigid-body motion, e.g. a slack wire); "
                                    "the closed form needs a restrained phase, use the integrator")
        Vinv = np.linalg.inv(V)
        lu = np.linalg.inv(A)
        G1 = -lu @ B
        self.G = lu @ (G1 @ N - B)
        self.Ainv = lu
        keep = lam.imag >= 0
        self.lam_all, self.V_all, self.Vinv_all = lam, V, Vinv
        self.lam = lam[keep]
        self.weight = np.where(lam[keep].imag > 0, 2.0, 1.0)
        self.V = V[:, keep]
        self.Vinv = Vinv[keep, :]
        self.n, self.n_u = A.shape[0], N.shape[0]
        self.unresolved = 0
        # relative round-off of a closed-form value (the eigenbasis reconstructs x0 to ~cond(V) eps)
        self.noise_level = max(1e-13, 4 * self.condition * np.finfo(float).eps)

    # -- pieces -------------------------------------------------------------------------------
    def rows(self, C: np.ndarray) -> Rows:
        """Closed-form pieces of the functionals ``C @ [x; u]`` (C : (k, n + n_u))."""
        C = np.atleast_2d(np.asarray(C, float))
        Cx, Cu = C[:, :self.n], C[:, self.n:]
        return Rows(Cx @ self.G + Cu, (Cx @ self.V) * self.weight)

    def eta(self, z0: np.ndarray) -> np.ndarray:
        """Modal coordinates (n_modes,) complex of the start state ``z0 = [x0; u0]``."""
        x0, u0 = z0[:self.n], z0[self.n:]
        return self.Vinv @ (x0 - self.G @ u0)

    def u_at(self, u0: np.ndarray, tau) -> np.ndarray:
        """u(tau) : (..., n_u) for scalar or (n_t,) tau."""
        tau = np.asarray(tau, float)
        return u0 + tau[..., None] * (self.N @ u0) if tau.ndim else u0 + tau * (self.N @ u0)

    def exp(self, tau: np.ndarray) -> np.ndarray:
        """exp(lam tau) : (n_t, n_modes) complex."""
        return np.exp(np.multiply.outer(np.asarray(tau, float), self.lam))

    def states(self, z0: np.ndarray, tau: np.ndarray, E: np.ndarray | None = None) -> np.ndarray:
        """[x; u] at the times ``tau`` (n_t,) after the start: (n_t, n + n_u)."""
        eta = self.eta(z0)
        E = self.exp(tau) if E is None else E
        Y = (E * (eta * self.weight)).astype(complex)
        u = self.u_at(z0[self.n:], tau)
        # real part of V @ y without forming complex products twice: [Re y, Im y] @ [Re V^T; -Im V^T]
        x = np.hstack([Y.real, Y.imag]) @ np.vstack([self.V.real.T, -self.V.imag.T]) + u @ self.G.T
        return np.hstack([x, u])

    def transition(self, tau: float) -> np.ndarray:
        """exp(Z tau) : (n + n_u, n + n_u) of the whole phase, Z = [[A, B], [0, N]]."""
        n = self.n
        eA = self._expA(tau)
        eN = np.eye(self.n_u) + tau * self.N
        out = np.zeros((n + self.n_u, n + self.n_u))
        out[:n, :n] = eA
        out[:n, n:] = self.G @ eN - eA @ self.G
        out[n:, n:] = eN
        return out

    def _expA(self, tau: float) -> np.ndarray:
        return ((self.V * (self.weight * np.exp(self.lam * tau))) @ self.Vinv).real

    def generator(self) -> np.ndarray:
        """Z = [[A, B], [0, N]] (the phase's right-hand side on [x; u])."""
        n = self.n
        Z = np.zeros((n + self.n_u, n + self.n_u))
        Z[:n, :n], Z[:n, n:], Z[n:, n:] = self.A, self.B, self.N
        return Z

    def flow_derivative(self, dA: np.ndarray, dB: np.ndarray, tau: float, z0: np.ndarray) -> np.ndarray:
        """d[x(tau)] / d(A, B) in the direction (dA, dB) at a fixed start z0 (the u part does not move).

        Exact: ``dx = dG u(tau) + L(tau) (x0 - G u0) - exp(A tau) dG u0`` with ``A dG - dG N = -(dB + dA G)``
        and ``L`` the Frechet derivative of ``exp(A tau)`` (eigenbasis, divided differences)."""
        n = self.n
        x0, u0 = z0[:n], z0[n:]
        rhs = dB + dA @ self.G
        dG1 = -self.Ainv @ rhs
        dG = self.Ainv @ (dG1 @ self.N - rhs)
        lam, V, Vinv = self.lam_all, self.V_all, self.Vinv_all
        Ghat = Vinv @ dA @ V
        D = _exp_divided_differences(lam, tau)
        y = Vinv @ (x0 - self.G @ u0)
        L_y = (V @ ((Ghat * D) @ y)).real
        return dG @ self.u_at(u0, tau) + L_y - self._expA(tau) @ (dG @ u0)

    # -- events --------------------------------------------------------------------------------
    def amplitudes(self, rows: Rows, z0: np.ndarray):
        """(poly values at tau = 0 (k,), poly slope (k,), modal amplitudes (k, n_modes))."""
        u0 = z0[self.n:]
        return rows.poly @ u0, rows.poly @ (self.N @ u0), rows.modal * self.eta(z0)

    def values(self, amp, tau: np.ndarray, E: np.ndarray | None = None):
        """h (n_t, k) and dh/dtau (n_t, k) of functionals with ``amp = amplitudes(...)`` at ``tau`` (n_t,)."""
        p0, p1, a = amp
        E = self.exp(tau) if E is None else E
        k = a.shape[0]
        both = (E @ np.vstack([a, a * self.lam]).T).real
        return both[:, :k] + p0 + np.multiply.outer(tau, p1), both[:, k:] + p1

    def curvature_bound(self, amp, tau: np.ndarray, dtau: np.ndarray, absE: np.ndarray | None = None) -> np.ndarray:
        """Bound on |h''| over [tau_k, tau_k + dtau_k] : (n_t, k) (see the module docstring);
        ``absE`` = |exp(lam tau)| if at hand, ``dtau`` may be a scalar (the largest step)."""
        _, _, a = amp
        re = self.lam.real
        c = np.abs(a) * np.abs(self.lam) ** 2               # (k, n_modes)
        left = np.exp(np.multiply.outer(tau, re)) if absE is None else absE
        if np.ndim(dtau) == 0:
            return left @ (c * np.maximum(1.0, np.exp(re * dtau))).T
        return (left * np.maximum(1.0, np.exp(np.multiply.outer(dtau, re)))) @ c.T

    def sample(self, tau_a: float | None, tau_b: float, delta: float, n: int):
        """Sample times ``[tau_a,] tau_b + j delta`` (j < n) with exp(lam tau) and |exp(lam tau)| from a
        cached table of exp(lam j delta) (exact products, no recurrence): (taus, E, absE)."""
        tab, rtab = self._table(delta, n)
        re = self.lam.real
        j0 = 0 if tau_a is None else 1
        taus = np.empty(n + j0)
        E = np.empty((n + j0, self.lam.size), complex)
        absE = np.empty((n + j0, self.lam.size))
        taus[j0:] = tau_b + delta * np.arange(n)
        np.multiply(tab[:n], np.exp(self.lam * tau_b), out=E[j0:])
        np.multiply(rtab[:n], np.exp(re * tau_b), out=absE[j0:])
        if j0:
            taus[0], E[0], absE[0] = tau_a, np.exp(self.lam * tau_a), np.exp(re * tau_a)
        return taus, E, absE

    def _table(self, delta, n):
        cache = self.__dict__.setdefault("_tables", {})
        key = round(delta * 1e15)          # steps equal to 1 fs share a table (its own delta is used)
        tab = cache.get(key)
        if tab is None or tab[0].shape[0] < n:
            j = np.arange(max(n, 2 * (0 if tab is None else tab[0].shape[0]), 64))
            tab = (np.exp(np.multiply.outer(j * delta, self.lam)), np.exp(np.multiply.outer(j * delta, self.lam.real)))
            cache[key] = tab
        return tab

    def first_root(self, amp, taus: np.ndarray, zero_tol: np.ndarray, at_start: bool = True, E=None, absE=None):
        """First root (tau, k) of the functionals along the increasing sample times ``taus``, or None.

        Each functional is "safe" while > 0. With ``at_start`` (taus[0] = 0, the phase start) one that
        starts at ``|h| <= zero_tol`` counts as leaving the boundary if its slope is >= 0 and as an
        immediate event otherwise; without it taus[0] is a point already certified safe.
        ``E``, ``absE``: exp(lam taus) and its modulus if at hand (see :meth:`sample`)."""
        if taus.size < 2:
            return None
        # round-off of the closed form itself (~eps times the size of its terms): a functional counts as
        # crossed only below -noise, so a start on the boundary cannot produce a spurious root at tau ~ 0
        noise = self.noise_level * (np.abs(amp[0]) + np.abs(amp[2]).sum(axis=1)) + 1e-300
        amp = (amp[0] + noise, amp[1], amp[2])
        h, dh = self.values(amp, taus, E)
        if at_start:
            zero_tol = np.maximum(zero_tol, noise)
            h0 = h[0] - noise
            at_zero = h0 <= zero_tol
            now = at_zero & ((dh[0] < 0) | (h0 < -zero_tol))
            if np.any(now):
                k = int(np.flatnonzero(now)[np.argmin(h0[now])])
                return 0.0, k
            h[0] = np.where(at_zero, noise, h[0])
        else:
            h[0] = np.maximum(h[0], 0.0)
        dt = np.diff(taus)
        B = self.curvature_bound(amp, taus[:-1], float(dt.max()), None if absE is None else absE[:-1])
        ok = _certified(h[:-1], dh[:-1], h[1:], dh[1:], B, dt[:, None])
        bad = np.flatnonzero(~ok.all(axis=1))
        for i in bad:
            best = None
            for k in np.flatnonzero(~ok[i]):
                r = self._refine(amp, k, taus[i], taus[i + 1], h[i, k], dh[i, k], h[i + 1, k], dh[i + 1, k])
                if r is not None and (best is None or r < best[0]):
                    best = (r, int(k))
            if best is not None:
                return best
        return None

    def _one(self, amp, k, tau):
        p0, p1, a = amp
        e = np.exp(self.lam * tau)
        return float((a[k] @ e).real + p0[k] + p1[k] * tau), float(((a[k] * self.lam) @ e).real + p1[k])

    def _root(self, amp, k, lo, hi):
        """brentq on [lo, hi]; the vectorised and the scalar sums differ by round-off, so an end value
        of the wrong sign means the root is at that end within the noise."""
        f = lambda s: self._one(amp, k, s)[0]   # noqa: E731
        if f(lo) <= 0:
            return lo
        if f(hi) > 0:
            return hi
        return brentq(f, lo, hi, xtol=ROOT_XTOL, rtol=4 * np.finfo(float).eps)

    def _refine(self, amp, k, a, b, ha, da, hb, db, pieces: int = 16):
        """First root of functional k in [a, b] (ha >= 0), or None. The interval is cut into ``pieces``
        (vectorised); sub-intervals are certified or searched left to right, so the first root is found
        even when a root pair hides before a sign change."""
        p0, p1, amps = amp
        t = np.linspace(a, b, pieces + 1)
        E = np.exp(np.multiply.outer(t[1:-1], self.lam))
        H = np.r_[ha, (E @ amps[k]).real + p0[k] + p1[k] * t[1:-1], hb]
        D = np.r_[da, (E @ (amps[k] * self.lam)).real + p1[k], db]
        re = self.lam.real
        dt = (b - a) / pieces
        c = np.abs(amps[k]) * np.abs(self.lam) ** 2 * np.maximum(1.0, np.exp(re * dt))
        B = np.exp(np.multiply.outer(t[:-1], re)) @ c
        ok = _certified(H[:-1], D[:-1], H[1:], D[1:], B, dt)
        for i in range(pieces):
            lo, hi = t[i], t[i + 1]
            if H[i + 1] <= 0:                      # the first sign change: the root is in [lo, hi]
                if H[i] <= 0:
                    return lo
                if (D[i] + D[i + 1] + B[i] * dt) / 2 < 0 or dt <= MIN_INTERVAL:   # h' < 0 there: one root
                    return self._root(amp, k, lo, hi)
                return self._refine(amp, k, lo, hi, H[i], D[i], H[i + 1], D[i + 1], pieces)
            if ok[i]:
                continue
            if dt <= MIN_INTERVAL:
                self.unresolved += 1      # a tangency below the time resolution: not an event
                continue
            r = self._refine(amp, k, lo, hi, H[i], D[i], H[i + 1], D[i + 1], pieces)
            if r is not None:
                return r
        return None


def _reach(h, d, B):
    """Length over which ``h + d s - B s^2 / 2`` stays > 0 from s = 0 (h >= 0), elementwise."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s = np.sqrt(d * d + 2 * B * h)
        r = np.where(d >= 0, (d + s) / B, 2 * h / (s - d))
        lin = np.where(d >= 0, np.inf, h / -d)
        r = np.where(B > 0, r, lin)
    return np.where(np.isnan(r), 0.0, r)


def _certified(ha, da, hb, db, B, dt):
    """True where h cannot vanish on the interval (both ends > 0, or the start at 0 and leaving)."""
    with np.errstate(invalid="ignore"):
        good = (ha >= 0) & (hb > 0)
        # cheap sufficient test first (linear interpolation error <= B dt^2 / 8), the reaches where it fails
        easy = good & (np.minimum(ha, hb) > B * np.square(dt) / 8)
        if np.all(easy | ~good):
            return easy
        out = easy.copy() if np.ndim(easy) else easy
        hard = good & ~easy
        if np.ndim(hard) == 0:
            return bool(_reach(ha, da, B) + _reach(hb, -db, B) >= dt)
        dtb = np.broadcast_to(dt, hard.shape)
        out[hard] = _reach(ha[hard], da[hard], B[hard]) + _reach(hb[hard], -db[hard], B[hard]) >= dtb[hard]
        return out


def _exp_divided_differences(lam: np.ndarray, tau: float) -> np.ndarray:
    """D_jk = (exp(lam_j tau) - exp(lam_k tau)) / (lam_j - lam_k), tau exp(lam tau) on the diagonal.

    Written as ``tau exp(c tau) phi(x)`` with c the one of (lam_j, lam_k) with the larger real part,
    x = (other - c) tau (Re x <= 0) and phi(x) = expm1(x) / x: no overflow for stiff decaying modes."""
    a = lam[:, None] * np.ones((1, lam.size))
    b = a.T
    first = a.real >= b.real
    c = np.where(first, a, b)
    x = (np.where(first, b, a) - c) * tau
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(np.abs(x) < 1e-5, 1.0 + x / 2 + x * x / 6, np.expm1(x) / x)
    return tau * np.exp(c * tau) * phi
