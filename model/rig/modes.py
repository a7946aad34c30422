"""Complex modal analysis of a compiled rig, mode A/B labels, and MAC tracking.

Frequencies are undamped natural frequencies |lambda|/(2 pi) and damping ratios -Re(lambda)/|lambda|,
the two columns ADAMS prints in Table 6.1. Filtered out, as the thesis does for its rows 1-15:
overdamped (real) eigenvalues and near-rigid modes below ``f_min_hz``.

Shares (Table 4.1, sec. 4.3.1): the shape at the corner sensors (caliper a1/a2, carrier a3/a4, knuckle
a5/a6) is fitted by an in-plane rigid motion (u_x, u_z, rotation about the axle y); the translation
score is the fraction of the corner motion explained by the translation along the wire (x), the
rotation score the fraction explained by the rotation about a pivot. Kinetic energy: each mode's
fraction per body (rigid group or flexible body) of the full coordinates, exact because the full
mass matrix is block-diagonal by body.

Labels (:mod:`model.rig.mode_labels`): by MAC against a :class:`~model.rig.mode_labels.ModeReference`
(the unmodified rig's labelled modes, ``reference=``) or, without one, by the shares; a mode whose
kinetic energy sits mostly in bodies the reference does not have never takes a label. (``mac`` lives
there and is imported here, where its callers have always found it.)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np
import scipy.linalg as sla

from core.errors import EvaluationFailure, InputError
from core.threads import one_blas_thread
from model.rig.mode_labels import LABEL_MAC_MIN, LabelDecision, ModeReference, known_bodies, label_modes, mac

CORNER_SENSORS = ("a1", "a2", "a3", "a4", "a5", "a6")


@dataclass(frozen=True, eq=False)
class Mode:
    """One oscillatory mode. shape : (n_channels,) complex sensor displacement, unit norm, largest
    entry real; pivot : (3,) m, the point the fitted in-plane rotation turns about (nan if none);
    kinetic_energy : {body: fraction} of the mode's kinetic energy per rigid group / flexible body
    (sums to 1, largest first); foreign_energy : the fraction in bodies the labels' reference does not
    know (:func:`model.rig.mode_labels.known_bodies`)."""
    number: int
    frequency_hz: float
    damped_frequency_hz: float
    damping_ratio: float
    eigenvalue: complex
    shape: np.ndarray
    translation_score: float
    rotation_score: float
    pivot: np.ndarray
    label: str
    kinetic_energy: Mapping[str, float] = field(default_factory=dict)
    foreign_energy: float = 0.0


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Modes of one state, ascending frequency; mode_a / mode_b index into ``modes`` (None: not found).
    n_overdamped, n_rigid count the filtered eigenvalue pairs/roots; labels : {"A"|"B": LabelDecision}
    how each label was given; reference : what the labels were given against."""
    state: str
    modes: tuple[Mode, ...]
    channels: tuple[str, ...]
    n_overdamped: int
    n_rigid: int
    mode_a: int | None
    mode_b: int | None
    labels: Mapping[str, LabelDecision] = field(default_factory=dict)
    reference: str = ""

    def labelled(self, label: str) -> Mode:
        """The mode labelled ``label`` (ambiguous or not); EvaluationFailure when no mode has it."""
        idx = {"A": self.mode_a, "B": self.mode_b}[label]
        if idx is None:
            note = self.labels[label].note if label in self.labels else ""
            raise EvaluationFailure(f"no mode {label} in the {self.state} state" + (f": {note}" if note else ""))
        return self.modes[idx]

    def unambiguous(self, label: str) -> Mode:
        """The mode labelled ``label``; EvaluationFailure with the reason when none has it or the label is
        ambiguous (what a calibration that fits the label's frequency needs)."""
        mode = self.labelled(label)
        decision = self.labels.get(label)
        if decision is not None and decision.ambiguous:
            raise EvaluationFailure(f"mode {label} is ambiguous in the {self.state} state: {decision.note}")
        return mode


@dataclass(frozen=True, eq=False)
class TrackResult:
    mode: Mode
    index: int
    mac: float
    second_mac: float


def complex_modes(state) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (2n,) 1/s and eigenvectors (n, 2n) of M x'' + C x' + K x = 0 (state-space, dense)."""
    n = state.n
    Minv = np.linalg.inv(state.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ state.K, -Minv @ state.C]])
    lam, V = sla.eig(A)
    return lam, V[:n]


def _planar_fit(shape: np.ndarray, channels, sensor_points: dict) -> tuple[float, float, np.ndarray]:
    """Fit u = t + theta * (dz, -dx) to the corner sensors' (x, z) motion; returns scores and pivot."""
    idx = {c: i for i, c in enumerate(channels)}
    pts, u = [], []
    for s in CORNER_SENSORS:
        if f"{s}.x" in idx:
            pts.append(sensor_points[s])
            u.append([shape[idx[f"{s}.x"]], shape[idx[f"{s}.z"]]])
    pts = np.array(pts)
    u = np.array(u)
    # rotate the complex shape to its most real phase, then use the real part
    flat = u.ravel()
    phase = 0.5 * np.angle(np.sum(flat ** 2))
    u = (u * np.exp(-1j * phase)).real
    c = pts.mean(axis=0)
    d = pts - c
    rows, rhs = [], []
    for k in range(len(pts)):
        rows += [[1, 0, d[k, 2]], [0, 1, -d[k, 0]]]
        rhs += [u[k, 0], u[k, 1]]
    A, b = np.array(rows), np.array(rhs)
    tx, tz, th = np.linalg.lstsq(A, b, rcond=None)[0]
    total = b @ b
    if total == 0:
        return 0.0, 0.0, np.full(3, np.nan)
    rho2 = np.mean(d[:, 0] ** 2 + d[:, 2] ** 2)
    trans = len(pts) * tx ** 2 / total
    rot = len(pts) * th ** 2 * rho2 / total
    pivot = np.full(3, np.nan) if abs(th) < 1e-12 else c + np.array([tz / th, 0.0, -tx / th])
    return float(trans), float(rot), pivot


@one_blas_thread
def modes(model, state: str = "stick", f_min_hz: float = 1.0, f_max_hz: float | None = None,
          label_band_hz: tuple[float, float] = (10.0, 150.0), reference: ModeReference | None = None,
          min_mac: float = LABEL_MAC_MIN) -> ModalResult:
    """Complex modes of ``model``'s ``state`` ('stick', 'slip' or 'free'), filtered and labelled.

    ``reference``: the labels are given by MAC (at least ``min_mac``) against its shapes, else by the
    corner shares; in both cases only to modes in ``label_band_hz`` whose kinetic energy is not mostly
    in bodies the reference does not know (:func:`model.rig.mode_labels.label_modes`).
    """
    if state not in ("stick", "slip", "free"):
        raise InputError("modes state", "must be 'stick', 'slip' or 'free'", state, "choose one of them")
    if reference is not None and tuple(reference.channels) != tuple(model.sensor_channels):
        raise InputError("mode reference", f"must have the rig's sensor channels {len(model.sensor_channels)}",
                         len(reference.channels), f"build the reference from a rig with the same sensors "
                         f"({reference.source} has others)")
    st = getattr(model, state)
    lam, X = complex_modes(st)
    f = np.abs(lam) / (2 * np.pi)
    zeta = np.where(np.abs(lam) > 0, -lam.real / np.maximum(np.abs(lam), 1e-300), 1.0)
    osc = np.abs(lam.imag) > 1e-9 * np.maximum(np.abs(lam), 1.0)
    n_over = int(np.sum(~osc & (f >= f_min_hz)))
    n_rigid = int(np.sum(f < f_min_hz) // 1)
    keep = osc & (lam.imag > 0) & (f >= f_min_hz) & (zeta < 1.0)
    if f_max_hz is not None:
        keep &= f <= f_max_hz
    order = np.flatnonzero(keep)[np.argsort(f[keep])]
    points = {s.name: np.array(s.at) for s in model.spec.sensors.values()}
    energies = body_energies(model, st, X[:, order])
    known = known_bodies(model, reference)
    out = []
    Y = st.sensors @ X[:, order]
    for k, i in enumerate(order):
        y = Y[:, k]
        nrm = np.linalg.norm(y)
        y = y / nrm if nrm > 0 else y
        j = int(np.argmax(np.abs(y)))
        y = y * np.exp(-1j * np.angle(y[j])) if nrm > 0 else y
        tr, rot, piv = _planar_fit(y, model.sensor_channels, points)
        e = energies[k]
        out.append(Mode(k + 1, float(f[i]), float(abs(lam[i].imag) / (2 * np.pi)), float(zeta[i]), complex(lam[i]), y,
                        tr, rot, piv, "", e, float(sum(v for b, v in e.items() if b not in known))))
    band = [k for k, m in enumerate(out) if label_band_hz[0] <= m.frequency_hz <= label_band_hz[1]]
    decisions = label_modes(out, band, reference, known, min_mac)
    for name, d in decisions.items():
        if d.index is not None:
            m = out[d.index]
            out[d.index] = Mode(m.number, m.frequency_hz, m.damped_frequency_hz, m.damping_ratio, m.eigenvalue, m.shape,
                                m.translation_score, m.rotation_score, m.pivot, name, m.kinetic_energy, m.foreign_energy)
    index = {lab: d.index for lab, d in decisions.items()}
    source = reference.source if reference is not None else "the corner shares (no reference rig)"
    return ModalResult(state, tuple(out), tuple(model.sensor_channels), n_over, n_rigid, index.get("A"), index.get("B"),
                       MappingProxyType(decisions), source)


def body_energies(model, state, vectors: np.ndarray) -> list[dict]:
    """Kinetic energy fractions per body of the modes ``vectors`` (n_state, n_modes) complex of ``state``.

    Returns one {body: fraction} per mode, largest first; a body is a rigid group or a flexible body
    (the prefix of ``model.full_names``). The fraction is ``Re(q_b^H M_bb q_b) / Re(q^H M q)`` with ``q =
    state.T @ x`` the full coordinates and M the full mass (``model.mass_full``, block-diagonal by body).
    """
    if model.mass_full is None:
        raise InputError("compiled rig", "must carry its full mass matrix (mass_full)", None,
                         "compile it with model.rig.compile.compile_rig")
    bodies = [n.partition(".")[0] for n in model.full_names]
    names = list(dict.fromkeys(bodies))
    member = np.zeros((len(names), len(bodies)))
    member[[names.index(b) for b in bodies], np.arange(len(bodies))] = 1.0
    Q = state.T @ vectors
    per_coordinate = np.real(np.conj(Q) * (model.mass_full @ Q))
    per_body = member @ per_coordinate
    total = per_body.sum(axis=0)
    out = []
    for k in range(Q.shape[1]):
        frac = per_body[:, k] / total[k] if total[k] > 0 else np.zeros(len(names))
        ranked = np.argsort(-frac)
        out.append(MappingProxyType({names[i]: float(frac[i]) for i in ranked}))
    return out


def track(result: ModalResult, reference_shape: np.ndarray, threshold: float = 0.8) -> TrackResult:
    """The mode of ``result`` best matching ``reference_shape`` (n_channels,) by MAC.

    Raises :class:`~core.errors.EvaluationFailure` when no mode reaches ``threshold``, so that a
    calibration never silently follows a different mode.
    """
    if len(reference_shape) != len(result.channels):
        raise InputError("reference shape", f"must have {len(result.channels)} channels", len(reference_shape),
                         "use a shape from a ModalResult of the same rig")
    if not result.modes:
        raise EvaluationFailure(f"no oscillatory modes in the {result.state} state to track")
    macs = np.array([mac(reference_shape, m.shape) for m in result.modes])
    order = np.argsort(macs)[::-1]
    best = int(order[0])
    second = float(macs[order[1]]) if len(order) > 1 else 0.0
    if macs[best] < threshold:
        raise EvaluationFailure(f"mode tracking: best MAC {macs[best]:.3f} (mode at {result.modes[best].frequency_hz:.2f} Hz) "
                                f"is below the threshold {threshold}; the reference mode is lost")
    return TrackResult(result.modes[best], best, float(macs[best]), second)
