"""Exponential collocation for a linear system driven by a few nonlinear scalar inputs (a Lur'e system).

The system (SI, ``nx`` states, ``np`` inputs, ``ny`` outputs)::

    x' = A x + b0 + b1 t + B psi(y),    y = C x + d0 + d1 t

is integrated in the modal coordinates of ``A`` (``x = Re(V z)``, ``A V = V diag(lam)``), where the linear
part has a closed form: over a step ``[t_n, t_n + h]`` with the inputs approximated by the polynomial
through their values at the Radau IIA nodes ``c_j h`` (``c = (4 -+ sqrt 6)/10, 1``),

    z(c h) = e^{lam c h} z_n + (integrals of the constant and ramp forcing) + sum_k W_k(c h) Bz Psi_k

with ``W_k`` the exact integral of ``e^{lam (c h - s)}`` against the k-th Lagrange polynomial (phi-functions
of ``lam c h``). The node values ``Psi`` solve the small nonlinear system ``Psi_j = psi(y(c_j h))``
(``S * np`` unknowns, damped Newton with the exact derivative of ``psi``): the stiff part of the problem
(the viscous stick of a regularised friction law) is implicit, the linear structure -- its lightly
damped high modes that hold an implicit BDF integrator to steps of ~1/(3 f_max) -- is exact, so the
step is set by how fast the inputs vary.

Step size: powers of two of the output interval ``dt``, at most ``2^LARGEST dt``, aligned so that every
output time is a step end or an interior point of a step (there the same closed form at that time:
the state of the step's own input polynomial, no separate interpolation). Each step is checked by step
doubling: one step of ``h`` against two of ``h/2`` (the two halves are kept, a rejected step's first
half is the retry); the error is the weighted RMS of their state difference with CVODES's weights
``rtol |x_i| + atol``. Newton starts from the previous step's polynomial (the halves from the full
step's). The weights of every level and output time are computed once per system and output interval
(:func:`level_weights`).

The kernel is C (``lure_exp.c`` beside this file), compiled with the machine's C compiler on first use
and cached: per process (loaded once) and on disk (``$CREEPGROAN_CACHE`` or the user cache directory,
keyed by the source, the compiler and its flags), so a pool worker or a later process only loads it. The
nonlinearity compiled in is the rig's: wire slack correction and eq. 5.2 (ADAMS STEP) pad friction, see
the C file's header for the input and output layout.
"""
from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from math import factorial
from pathlib import Path

import numpy as np

from core.errors import EvaluationFailure, InputError

SOURCE = Path(__file__).with_name("lure_exp.c")
NODES = np.array([(4 - np.sqrt(6)) / 10, (4 + np.sqrt(6)) / 10, 1.0])   # Radau IIA, 3 stages
LARGEST = 4            # the largest step is 2^LARGEST output intervals (1.28 ms at 12.5 kHz)
N_LEVELS = 40          # step levels: 2^(LARGEST+1) dt / 2^l (the smallest ~5e-15 s at 12.5 kHz output)
START_LEVEL = 18       # first step ~1e-8 s at 12.5 kHz; the controller grows it at once
GROW_BELOW = 1.0 / 32  # double the step when the doubling error is below this (order ~4: 2^5 x after doubling)
NEWTON_TOL = 1e-8      # Newton stops at |step of an input| <= NEWTON_TOL * (1 + max |input|) (N)
MAX_NEWTON = 25
MAX_CONDITION = 1e10   # of the modal basis V; beyond it the modal form is refused
_LONG = np.int64 if ctypes.sizeof(ctypes.c_long) == 8 else np.int32   # C long
COMPILER_FLAGS = ("-O2", "-fPIC", "-shared", "-std=c99")


@dataclass(frozen=True, eq=False)
class LureSystem:
    """``x' = A x + b0 + b1 t + B psi(C x + d0 + d1 t)`` with the rig's eq. 5.2 inputs (module docstring).

    A (nx, nx) 1/s and 1/s^2 blocks; b0 (nx,), b1 (nx,) per s; B (nx, np) with np = 1 + n_contacts (wire slack
    correction, then one friction force per pad, N); C (ny, nx), d0, d1 (ny,) with ny = 1 + 2 n_contacts (raw
    wire tension N, pad slip velocities m/s, raw pad normal forces N); law (4,): mu_s, mu_d, v_s m/s, v_d m/s."""
    A: np.ndarray
    b0: np.ndarray
    b1: np.ndarray
    B: np.ndarray
    C: np.ndarray
    d0: np.ndarray
    d1: np.ndarray
    law: np.ndarray

    @property
    def n_contacts(self) -> int:
        return self.B.shape[1] - 1


class _Problem(ctypes.Structure):
    """The C ``Problem`` (lure_exp.c), field for field."""
    _fields_ = ([(name, ctypes.c_int) for name in ("n", "nx", "ny", "np", "nc", "S", "n_levels", "K")]
                + [("n_out", ctypes.c_long)]
                + [(name, ctypes.c_void_p) for name in ("nodes", "h", "CE", "yc0", "yc1", "G", "Ee", "c0", "c1", "WB",
                                                        "Eo", "co0", "co1", "WBo", "o_off", "Cz", "Vre", "Vim",
                                                        "d0", "d1", "law")]
                + [("newton_tol", ctypes.c_double), ("max_newton", ctypes.c_int)])


def _cache_dir() -> Path:
    env = os.environ.get("CREEPGROAN_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "creepgroan-calib"
    return base / "kernels"


def _compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise EvaluationFailure("no C compiler found (cc/gcc) for the eq. 5.2 exponential solver; "
                                "install gcc or use solver='cvodes'")
    return cc


@functools.lru_cache(maxsize=1)
def kernel() -> ctypes.CDLL:
    """The compiled kernel (compiled on first use into the disk cache, loaded once per process)."""
    cc = _compiler()
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        raise EvaluationFailure(f"C compiler {cc!r} does not run: {exc}") from None
    key = hashlib.sha256(SOURCE.read_bytes() + version.encode() + " ".join(COMPILER_FLAGS).encode()
                         + sys.platform.encode()).hexdigest()[:16]
    target = _cache_dir() / f"lure_exp_{key}.so"
    if not target.exists():
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(suffix=".so", dir=target.parent)
        except OSError:   # no writable cache: compile into a per-process temporary directory
            target = Path(tempfile.mkdtemp(prefix="creepgroan-kernels-")) / target.name
            fd, tmp = tempfile.mkstemp(suffix=".so", dir=target.parent)
        os.close(fd)
        try:
            done = subprocess.run([cc, *COMPILER_FLAGS, "-o", tmp, str(SOURCE), "-lm"], capture_output=True,
                                  text=True, timeout=300)
            if done.returncode != 0:
                raise EvaluationFailure(f"compiling {SOURCE.name} with {cc} failed ({done.stderr.strip()[-300:]}); "
                                        "use solver='cvodes'")
            os.replace(tmp, target)   # atomic: concurrent processes see a whole file or none
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    lib = ctypes.CDLL(str(target))
    lib.lure_exp_run.restype = ctypes.c_int
    lib.lure_exp_run.argtypes = [ctypes.POINTER(_Problem), ctypes.c_void_p, ctypes.c_int,
                                 ctypes.c_double, ctypes.c_double, ctypes.c_double] + [ctypes.c_void_p] * 5
    lib.adams_mu.restype = None
    lib.adams_mu.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.POINTER(ctypes.c_double),
                             ctypes.POINTER(ctypes.c_double)]
    return lib


def phi_functions(w: np.ndarray, k_max: int) -> np.ndarray:
    """``phi_0 .. phi_kmax`` (k_max + 1, n) at complex ``w`` (n,): ``phi_0 = e^w``,
    ``phi_k(w) = int_0^1 e^{w (1 - s)} s^{k-1} / (k-1)! ds``; the recurrence ``(phi_{k-1} - 1/(k-1)!)/w``
    for |w| >= 1, the Taylor series ``sum_j w^j / (j + k)!`` below (no cancellation)."""
    w = np.asarray(w, complex)
    out = np.empty((k_max + 1, w.size), complex)
    out[0] = np.exp(w)
    small = np.abs(w) < 1.0
    safe = np.where(small, 1.0, w)
    for k in range(1, k_max + 1):
        out[k] = (out[k - 1] - 1.0 / factorial(k - 1)) / safe
    if small.any():
        ws = w[small]
        for k in range(1, k_max + 1):
            total, term = np.zeros(ws.size, complex), np.full(ws.size, 1.0 / factorial(k), complex)
            for j in range(30):
                total += term
                term = term * ws / (j + k + 1)
            out[k, small] = total
    return out


@dataclass(frozen=True, eq=False)
class ModalForm:
    """``A V = V diag(lam)`` kept for one eigenvalue of each complex-conjugate pair (Im > 0) and the real
    ones, so that ``x = Re(V z)`` with the pair's column doubled (V (nx, n)); the system's vectors in
    these coordinates: to_modal (n, nx) the kept rows of V_full^-1 (``z = to_modal x``), Cz (ny, n) = C V,
    Bz (n, np), beta0/beta1 (n,) = to_modal B, b0, b1; condition = cond of the full eigenvector matrix."""
    lam: np.ndarray
    V: np.ndarray
    to_modal: np.ndarray
    Cz: np.ndarray
    Bz: np.ndarray
    beta0: np.ndarray
    beta1: np.ndarray
    condition: float


def modal_form(system: LureSystem) -> ModalForm:
    """The eigen-decomposition of ``A`` (refused when ``A`` is not safely diagonalisable)."""
    lam, V = np.linalg.eig(system.A)
    V = V / np.linalg.norm(V, axis=0)
    condition = float(np.linalg.cond(V))
    scale = np.abs(system.A).max()
    residual = np.abs(system.A @ V - V * lam).max() / scale if scale > 0 else 0.0
    pairs, real = lam.imag > 0, lam.imag == 0
    if not (condition < MAX_CONDITION and residual < 1e-10 and 2 * pairs.sum() + real.sum() == lam.size):
        raise EvaluationFailure(f"the linear part has no well-conditioned modal basis (cond {condition:.1e}, "
                                f"residual {residual:.1e}); use solver='cvodes'")
    keep = pairs | real
    Vi = np.linalg.inv(V)[keep]
    Vk = V[:, keep] * np.where(pairs[keep], 2.0, 1.0)
    return ModalForm(lam[keep], Vk, Vi, system.C @ Vk, Vi @ system.B, Vi @ system.b0, Vi @ system.b1, condition)


def _weights_at(lam: np.ndarray, tau: np.ndarray, step: np.ndarray, coef: np.ndarray):
    """At the times ``tau`` (T,) s into steps of length ``step`` (T,) s: e^{lam tau}, the integrals of the
    constant and the ramp forcing (T, n) and the Lagrange weights W (T, S, n) (module docstring)."""
    S = coef.shape[0]
    ph = phi_functions((tau[:, None] * lam[None, :]).ravel(), S).reshape(S + 1, tau.size, lam.size)
    ratio = (tau / step)[:, None] ** np.arange(S)[None, :]                               # (T, p)
    scale = tau[:, None, None] * ratio[:, :, None] * np.array([factorial(p) for p in range(S)])[None, :, None]
    W = np.einsum("kp,tpn->tkn", coef, scale * np.moveaxis(ph[1:], 0, 1))
    return ph[0], tau[:, None] * ph[1], tau[:, None] ** 2 * ph[2], W


def _state_weights(form: ModalForm, E, P1, P2, W):
    """The state at a time tau into a step, ``z = E z0 + c0 + t0 c1 + WB Psi``, from the weights at tau
    (E, P1, P2 (T, n), W (T, S, n)): E, c0, c1 (T, n), WB (T, S, np, n)."""
    c0 = form.beta0 * P1 + form.beta1 * P2
    c1 = form.beta1 * P1
    WB = W[:, :, None, :] * form.Bz.T[None, None, :, :]
    return E, c0, c1, WB


def level_weights(form: ModalForm, system: LureSystem, h: np.ndarray, dt: float) -> dict:
    """The kernel's precomputed arrays (C ``Problem``), per step level (h (L,) s): the outputs at the nodes,
    ``y_j = Re(CE_j z0) + yc0_j + t0 yc1_j + G_j Psi`` (CE (L, S, ny, n), yc0/yc1 (L, S, ny), G (L, S, S, ny, np)
    the response to the inputs' Lagrange basis), the state at the end of a step (Ee, c0, c1 (L, n),
    WB (L, S, np, n)) and at the interior output times ``i dt`` of the levels longer than ``dt`` (Eo, co0,
    co1, WBo from row ``o_off[l]``)."""
    S, lam, L = NODES.size, form.lam, h.size
    coef = np.linalg.inv(np.vander(NODES, S, increasing=True)).T     # l_k(s) = sum_p coef[k, p] s^p
    steps = np.repeat(h, S)
    E, P1, P2, W = _weights_at(lam, steps * np.tile(NODES, L), steps, coef)
    G = np.einsum("yn,tkn,ni->tkyi", form.Cz, W, form.Bz).real.reshape(L, S, S, system.C.shape[0], -1)
    tn = (steps * np.tile(NODES, L)).reshape(L, S)
    yc0 = ((form.beta0 * P1 + form.beta1 * P2) @ form.Cz.T).real.reshape(L, S, -1) + system.d0 \
        + system.d1 * tn[:, :, None]
    yc1 = ((form.beta1 * P1) @ form.Cz.T).real.reshape(L, S, -1) + system.d1
    CE = (form.Cz[None, :, :] * E[:, None, :]).reshape(L, S, *form.Cz.shape)
    end = np.arange(L) * S + S - 1
    Ee, c0, c1, WB = _state_weights(form, E[end], P1[end], P2[end], W[end])
    counts = [int(round(h[a] / dt)) - 1 for a in range(LARGEST + 1)]
    tau = np.concatenate([dt * np.arange(1, c + 1) for c in counts])
    within = np.concatenate([np.full(c, h[a]) for a, c in enumerate(counts)])
    Eo, co0, co1, WBo = _state_weights(form, *_weights_at(lam, tau, within, coef))
    arrays = dict(CE=CE, yc0=yc0, yc1=yc1, G=G, Ee=Ee, c0=c0, c1=c1, WB=WB, Eo=Eo, co0=co0, co1=co1, WBo=WBo)
    arrays = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
    arrays["o_off"] = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(_LONG)
    return arrays


@dataclass(frozen=True)
class LureRun:
    """X (n_out, nx) states, Y (n_out, ny) outputs, U (n_out, np) inputs on the output grid; steps accepted /
    rejected (error) / failed (Newton), Newton iterations, smallest accepted step (s); steps_by_size
    {step s: accepted steps}."""
    X: np.ndarray
    Y: np.ndarray
    U: np.ndarray
    steps: int
    rejected: int
    newton_failures: int
    newton_iterations: int
    smallest_step: float
    steps_by_size: dict


class LureSolver:
    """A :class:`LureSystem` prepared for the output interval ``dt`` (s): modal form and the weights of
    every step level (computed once; :meth:`run` may be called for many initial states)."""

    def __init__(self, system: LureSystem, dt: float):
        nx, n_in, ny = system.A.shape[0], system.B.shape[1], system.C.shape[0]
        if not (system.A.shape == (nx, nx) and system.B.shape[0] == nx and system.C.shape[1] == nx and n_in >= 1
                and ny == 2 * n_in - 1 and system.law.shape == (4,)):
            raise InputError("Lur'e system", "must have A (nx, nx), B (nx, 1 + nc), C (1 + 2 nc, nx), law (4,)",
                             (system.A.shape, system.B.shape, system.C.shape, system.law.shape),
                             "build it with model.rig.sim.expo.rig_lure_system")
        if not (np.isfinite(dt) and dt > 0):
            raise InputError("output interval", "must be > 0 s", dt, "give the sample interval, e.g. 8e-5 s")
        self.system, self.dt = system, float(dt)
        self.form = modal_form(system)
        self.h = 2.0 ** (LARGEST + 1) * self.dt / 2.0 ** np.arange(N_LEVELS)
        self._arrays = level_weights(self.form, system, self.h, self.dt)

    def run(self, x0: np.ndarray, n_out: int, rtol: float, atol: float) -> LureRun:
        """From the state ``x0`` (nx,) at t = 0 over ``n_out`` output times ``0, dt, ...``."""
        if not (rtol > 0 and atol > 0):
            raise InputError("tolerances", "must be > 0 (rtol and atol)", (rtol, atol), "use e.g. rtol 1e-6, atol 1e-9")
        lib = kernel()
        f, s = self.form, self.system
        keep = dict(self._arrays, nodes=np.ascontiguousarray(NODES), h=np.ascontiguousarray(self.h),
                    Cz=np.ascontiguousarray(f.Cz), Vre=np.ascontiguousarray(f.V.real),
                    Vim=np.ascontiguousarray(f.V.imag), d0=np.ascontiguousarray(s.d0, float),
                    d1=np.ascontiguousarray(s.d1, float), law=np.ascontiguousarray(s.law, float))
        nx, ny, n_in = s.A.shape[0], s.C.shape[0], s.B.shape[1]
        prob = _Problem(n=f.lam.size, nx=nx, ny=ny, np=n_in, nc=s.n_contacts, S=NODES.size, n_levels=N_LEVELS,
                        K=LARGEST, n_out=n_out, newton_tol=NEWTON_TOL, max_newton=MAX_NEWTON,
                        **{k: v.ctypes.data for k, v in keep.items()})
        z = np.ascontiguousarray(f.to_modal @ np.asarray(x0, float))
        Z, Y, U = np.zeros((n_out, f.lam.size), complex), np.zeros((n_out, ny)), np.zeros((n_out, n_in))
        stats, by_level = np.zeros(5, dtype=_LONG), np.zeros(N_LEVELS, dtype=_LONG)
        code = lib.lure_exp_run(ctypes.byref(prob), z.ctypes.data, START_LEVEL, rtol, atol, GROW_BELOW,
                                Z.ctypes.data, Y.ctypes.data, U.ctypes.data, stats.ctypes.data,
                                by_level.ctypes.data)
        if code == -1:
            raise EvaluationFailure("the exponential solver's kernel refused the problem size")
        if code == -2:
            raise EvaluationFailure("the exponential solver's kernel missed output times (a bug)")
        if code > 0:
            raise EvaluationFailure(f"exponential solver: step below {self.h[-1]:.1e} s at t = "
                                    f"{(code - 1) * self.dt:.6g} s (Newton or error test)")
        X = Z.real @ f.V.real.T - Z.imag @ f.V.imag.T
        sizes = {float(self.h[k]): int(c) for k, c in enumerate(by_level) if c}
        return LureRun(X, Y, U, int(stats[0]), int(stats[1]), int(stats[2]), int(stats[3]),
                       min(sizes) if sizes else float("nan"), sizes)
