"""The modal search of a gap diagnosis: a candidate's stick modes over its whole physical range.

While the pads stick the rig is linear, so how a candidate effect moves the stick modes (the ERA
rows of a diagnosis, :mod:`calib.data.features`) follows from the compiled stick state's
eigen-analysis, ~0.1 s per amount instead of a ~1-2 s driven run per condition.

- :func:`stick_eigenmodes`: the complex modes of the stick state (M, C, K projected on its undamped
  modes below :data:`TRUNCATE_HZ`: 4e-5 of the full eigenvalues on the lightly damped modes,
  measured on the thesis rig; 5x faster), those in :data:`TRACK_BAND` with damping below
  :data:`MAX_DAMPING`, shapes at the sensors (for tracking) and at the 24 ODS channels in the
  measured sensing directions (for the MAC against ERA shapes).
- :func:`modal_curve`: the modes along one fit direction of a candidate (:mod:`calib.gap.candidates`)
  on a grid spanning its physical bounds, tracked by **continuation** in the amount: modes of
  neighbouring grid points are paired by MAC and frequency (a linear assignment), never by MAC
  against a measurement; a step whose pairs are poor (MAC < :data:`REFINE_MAC` or a frequency step
  beyond :data:`REFINE_STEP`) is halved (at most :data:`MAX_REFINE` times). A mode that enters or
  leaves the band starts or ends a track. Each track is a cubic spline of ln f and of the damping in
  the grid coordinate (:meth:`ModalCurve.predict`).
- The ERA-vs-eigen bias -- ERA on the stick windows of a driven run does not see the stuck state
  exactly (partial slip at one pad, windows of finite length): 31.4755 Hz at 6 bar where the
  eigenvalue is 31.500 Hz, 71.571 for 71.906 -- is taken from the baseline's own runs at each
  condition (:func:`bias_links`): predicted ERA frequency = eigen frequency x (ERA / eigen of the
  baseline), damping = eigen damping + (ERA - eigen of the baseline).

The curves do not depend on the measurement: they are cached per (rig, bushings, overrides,
candidate, direction) for the life of the process (a benchmark's cases share them). The stick
modes depend on the operating condition only through the pads' normal contact stiffness (6 -> 10
bar moves the thesis rig's modes by <= 1.6e-4, an added 3 kg or a knuckle at 0.6x changes that by
< 1e-5, measured): curves are computed at one reference pressure, the condition's own part coming
through the per-condition bias.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from scipy.interpolate import CubicSpline
from scipy.optimize import linear_sum_assignment

from calib.data.features import FRF_CHANNELS
from core.errors import CalibError
from model.rig.modes import mac

TRUNCATE_HZ = 2000.0      # undamped basis of the complex eigenproblem (module docstring)
TRACK_BAND = (8.0, 400.0)  # Hz: modes tracked (the ERA band 15-220 Hz with margin for modes moving in)
MAX_DAMPING = 0.2          # damping ratio of a tracked mode (ERA keeps < 0.1)
PAIR_MAC = 0.5             # a continuation pair needs at least this MAC and a frequency ratio within PAIR_RATIO
PAIR_RATIO = 1.25
REFINE_MAC = 0.8           # a grid step with a pair below this MAC, or a frequency step beyond REFINE_STEP, is halved
REFINE_STEP = 0.06
MAX_REFINE = 2
GRID_POINTS = 20           # points of a direction's grid over its physical range (before refinement)
_CACHE: dict = {}


@dataclass(frozen=True, eq=False)
class EigenModes:
    """Modes of one stick state: frequency (k,) Hz, damping (k,) ratio, sensor_shape (k, n_sensor_channels)
    and ods_shape (k, 24) complex (unit norm)."""

    frequency: np.ndarray
    damping: np.ndarray
    sensor_shape: np.ndarray
    ods_shape: np.ndarray


def ods_projection(spec, directions: dict | None = None) -> np.ndarray:
    """(24, n_sensor_channels): the acceleration along the measured sensing direction of each ODS
    channel (``directions`` {channel: (3,)} of the dataset; default the rig's own axes) from the
    rig's sensor channels (each sensor's three axes)."""
    names = [f"{s}.{a}" for s in spec.sensors for a in "xyz"]
    P = np.zeros((len(FRF_CHANNELS), len(names)))
    for i, ch in enumerate(FRF_CHANNELS):
        sensor, axis = ch[:-1], ch[-1]
        axes = np.array(spec.sensors[sensor].axes, float)          # rows: the sensor's measuring axes (global)
        d = np.asarray((directions or {}).get(ch, axes["xyz".index(axis)]), float)
        j0 = names.index(f"{sensor}.x")
        P[i, j0:j0 + 3] = axes @ d                                  # component along d of the axes' readings
    return P


def stick_eigenmodes(model, projection: np.ndarray) -> EigenModes:
    """The stick state's modes in :data:`TRACK_BAND` (module docstring)."""
    from threadpoolctl import threadpool_limits

    st = model.stick
    with threadpool_limits(1, user_api="blas"):
        w2, phi = sla.eigh(0.5 * (st.K + st.K.T), st.M)
        keep = np.sqrt(np.abs(w2)) / (2 * np.pi) < TRUNCATE_HZ
        P = phi[:, keep]
        n = P.shape[1]
        Mr, Cr, Kr = P.T @ st.M @ P, P.T @ st.C @ P, P.T @ st.K @ P
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(Mr, Kr), -np.linalg.solve(Mr, Cr)]])
        lam, V = sla.eig(A)
    f = np.abs(lam) / (2 * np.pi)
    zeta = -lam.real / np.maximum(np.abs(lam), 1e-300)
    ok = (lam.imag > 0) & (f >= TRACK_BAND[0]) & (f <= TRACK_BAND[1]) & (zeta < MAX_DAMPING)
    idx = np.flatnonzero(ok)[np.argsort(f[ok])]
    Y = st.sensors @ (P @ V[:n, idx])
    Y = Y / np.maximum(np.linalg.norm(Y, axis=0), 1e-300)
    O = projection @ Y
    O = O / np.maximum(np.linalg.norm(O, axis=0), 1e-300)
    return EigenModes(f[idx], zeta[idx], Y.T, O.T)


def _pairs(a: EigenModes, b: EigenModes):
    """[(i, j, mac)] continuation pairs of modes of ``a`` with modes of ``b`` (module docstring)."""
    if not a.frequency.size or not b.frequency.size:
        return []
    M = np.array([[mac(x, y) for y in b.sensor_shape] for x in a.sensor_shape])
    R = np.abs(np.log(b.frequency[None, :] / a.frequency[:, None]))
    cost = (1.0 - M) + 2.0 * R
    cost = np.where((M >= PAIR_MAC) & (R <= math.log(PAIR_RATIO)), cost, 1e3)
    rows, cols = linear_sum_assignment(cost)
    return [(int(i), int(j), float(M[i, j])) for i, j in zip(rows, cols) if cost[i, j] < 1e3]


@dataclass
class Track:
    """One mode followed along a grid: u (m,) grid coordinates where it exists, frequency (m,) Hz,
    damping (m,), ods_shape (m, 24) complex."""

    u: list = field(default_factory=list)
    frequency: list = field(default_factory=list)
    damping: list = field(default_factory=list)
    ods_shape: list = field(default_factory=list)
    _splines: tuple | None = None

    def add(self, u, modes: EigenModes, i):
        self.u.append(float(u))
        self.frequency.append(float(modes.frequency[i]))
        self.damping.append(float(modes.damping[i]))
        self.ods_shape.append(modes.ods_shape[i])
        self._splines = None

    def splines(self):
        if self._splines is None:
            o = np.argsort(self.u)
            u = np.asarray(self.u)[o]
            lf = np.log(np.asarray(self.frequency)[o])
            z = np.asarray(self.damping)[o]
            if u.size >= 2:
                self._splines = (u, CubicSpline(u, lf, bc_type="natural"), CubicSpline(u, z, bc_type="natural"))
            else:
                self._splines = (u, None, None)
        return self._splines

    def at(self, u: float) -> tuple[float, float]:
        """(frequency Hz, damping) at grid coordinate ``u`` (nan outside the track)."""
        grid, sf, sz = self.splines()
        if grid.size == 1:
            return (self.frequency[0], self.damping[0]) if abs(u - grid[0]) < 1e-12 else (math.nan, math.nan)
        if u < grid[0] - 1e-12 or u > grid[-1] + 1e-12:
            return math.nan, math.nan
        return float(math.exp(sf(u))), float(sz(u))

    def shape_at(self, u: float) -> np.ndarray:
        """The ODS shape of the grid point nearest ``u``."""
        k = int(np.argmin(np.abs(np.asarray(self.u) - u)))
        return self.ods_shape[k]


@dataclass
class ModalCurve:
    """The stick modes of one candidate along direction ``k``: the grid maps a coordinate ``u`` (uniform
    over the physical range: ln s for an amount or compliance, s otherwise) to the direction
    coordinate ``s``; ``tracks``; ``null_tracks`` {track index: mode index at s = 0} (the baseline's
    modes); ``failures`` the amounts that could not be compiled, with the reason."""

    candidate: str
    direction: int
    log_grid: bool
    u_null: float
    tracks: list
    null_tracks: dict
    points: list
    failures: list = field(default_factory=list)

    def null_of(self, track: int):
        """The baseline mode a track continues (None: a mode that entered the band along the way)."""
        inv = self.__dict__.get("_inv")
        if inv is None:
            inv = {t: j for j, t in self.null_tracks.items()}
            self.__dict__["_inv"] = inv
        return inv.get(track)

    def u_of(self, s: float) -> float:
        if self.log_grid:
            return max(math.log(max(s, 1e-300)), self.u_null) if s > 0 else self.u_null
        return float(s)

    def predict(self, track: int, s: float) -> tuple[float, float]:
        return self.tracks[track].at(self.u_of(s))

    def modes_near(self, s: float):
        """[(track index, frequency, damping, ods shape)] of the tracks that exist at ``s``."""
        u = self.u_of(s)
        out = []
        for j, t in enumerate(self.tracks):
            f, z = t.at(u)
            if np.isfinite(f):
                out.append((j, f, z, t.shape_at(u)))
        return out


def _grid(candidate, k: int) -> tuple[bool, np.ndarray, float]:
    """(log grid?, u values (m,), u of the null) of direction ``k`` over its physical bounds: ln s from
    the physical end nearest "absent" (1 g of mass, the stiffest mount) to the far bound for an
    amount or a compliance, s across both bounds (through 0) otherwise."""
    lo, hi = candidate.s_bounds()[k]
    if candidate.one_sided(k):
        s_lo = 0.0
        for ax in candidate.directions[k]:
            s_lo = max(s_lo, ax.lower / ax.step if ax.rule == "amount" else ax.step / ax.upper)
        s_lo = max(s_lo, hi * 1e-12)
        u = np.linspace(math.log(s_lo), math.log(hi), GRID_POINTS)
        return True, u, float(u[0])
    m = GRID_POINTS // 2
    u = np.unique(np.r_[np.linspace(lo, 0.0, m + 1), np.linspace(0.0, hi, m + 1)])
    return False, u, 0.0


def modal_curve(spec, candidate, k: int, projection: np.ndarray, key=None, progress=None) -> ModalCurve:
    """The modal curve of ``candidate`` along direction ``k`` on ``spec`` (module docstring); cached under
    ``key`` (hashable: what ``spec`` and ``projection`` were made from) when given."""
    ck = None if key is None else (key, candidate.name, repr(candidate.effect), k)
    if ck is not None and ck in _CACHE:
        return _CACHE[ck]
    log_grid, u_grid, u_null = _grid(candidate, k)

    def s_of(u):
        return math.exp(u) if log_grid else u

    def evaluate(u):
        s = np.zeros(candidate.n_directions)
        s[k] = s_of(u)
        try:
            return exact_modes(spec, candidate, s, projection), None
        except (CalibError, ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            return None, f"{type(exc).__name__}: {exc}"

    base = null_modes(spec, projection, key)
    tracks: list[Track] = []
    null_tracks: dict = {}
    failures, points = [], []
    if log_grid:
        # the grid's first point is the physical end nearest "absent" (1 g, 1e12 N/m): the walk starts
        # there, paired with the baseline's modes
        sides = [list(u_grid)]
    else:
        for j in range(base.frequency.size):
            tracks.append(Track())
            tracks[j].add(0.0, base, j)
            null_tracks[j] = j
        points.append((0.0, base))
        sides = [[u for u in u_grid if u > 0], [u for u in u_grid[::-1] if u < 0]]
    for side in sides:
        prev_u, prev = (side[0] if log_grid else 0.0), base
        prev_ids = [null_tracks.get(j) for j in range(base.frequency.size)] if not log_grid else \
            [None] * base.frequency.size
        first = log_grid
        for u in side:
            todo = [(u, 0)]
            while todo:
                uu, depth = todo.pop(0)
                modes, why = evaluate(uu)
                if modes is None:
                    failures.append((s_of(uu), why))
                    todo = []
                    continue
                pairs = _pairs(prev, modes)
                poor = any(m < REFINE_MAC or abs(math.log(modes.frequency[j] / prev.frequency[i])) > REFINE_STEP
                           for i, j, m in pairs) or len(pairs) < min(prev.frequency.size, modes.frequency.size) - 1
                if poor and depth < MAX_REFINE and not first:
                    todo = [(0.5 * (prev_u + uu), depth + 1), (uu, depth + 1)] + todo
                    continue
                ids = [None] * modes.frequency.size
                for i, j, _ in pairs:
                    if prev_ids[i] is not None:
                        ids[j] = prev_ids[i]
                for j in range(modes.frequency.size):
                    if ids[j] is None:
                        tracks.append(Track())
                        ids[j] = len(tracks) - 1
                    tracks[ids[j]].add(uu, modes, j)
                if first:      # the baseline's modes continue into the tracks of the first grid point
                    null_tracks = {i: ids[j] for i, j, _ in pairs}
                    first = False
                points.append((uu, modes))
                prev_u, prev, prev_ids = uu, modes, ids
                if progress is not None:
                    progress()
    out = ModalCurve(candidate.name, k, log_grid, u_null, tracks, null_tracks, points, failures)
    if ck is not None:
        _CACHE[ck] = out
    return out


def null_modes(spec, projection, key=None) -> EigenModes:
    """The baseline's stick modes (no effect), cached under ``key``."""
    from model.rig.compile import compile_rig

    ck = None if key is None else (key, "__null__")
    if ck is not None and ck in _CACHE:
        return _CACHE[ck]
    modes = stick_eigenmodes(compile_rig(spec), projection)
    if ck is not None:
        _CACHE[ck] = modes
    return modes


def exact_modes(spec, candidate, s, projection) -> EigenModes:
    """The stick modes of ``candidate`` at direction coordinates ``s`` (one compile)."""
    from model.rig.compile import compile_rig

    eff = candidate.at(np.asarray(s, float))
    return stick_eigenmodes(compile_rig(spec, effects=() if eff is None else (eff,)), projection)
