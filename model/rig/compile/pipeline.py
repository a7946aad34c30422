"""Compile a rig spec into a frozen linear(ised) numeric model: M, C, K for stick and slip.

Steps: parameter overrides -> rigid bodies joined by fixed joints merged -> flexible bodies reduced
by Craig-Bampton -> joints and the prescribed drive eliminated as linear constraints (null space,
SVD) -> the *free* coordinates ``z`` (disc spin relative to the knuckle is ``z[0]``) -> static
equilibrium under the chamber (brake) force and the wire preload (Newton on the pad normal law eq.
5.1, pads locked tangentially) -> tangent matrices.

States (all :class:`LinearState`, ``M z'' + C z' + K z = f``):

- ``free``: structure + pad normal contact springs; no tangential coupling at the pads.
- ``stick``: ``free`` with both pads locked to the disc tangentially (circumferential and radial),
  coordinates ``z_stick`` with ``z = T_from_free @ z_stick``. This is the ADAMS stick linearisation
  of Table 6.1 in the limit the regularised friction (eq. 5.2: slope ~1.5*mu_s/v_s at v = 0, a
  viscous coupling of ~1.9e7 N*s/m per pad here) acts as a lock at the structural frequencies.
- ``slip``: ``free`` plus friction linearised about steady sliding at ``friction.slip_speed`` as in
  eq. (2.9): C += N mu'(v0) w w^T + (mu0 N / v0) r r^T + mu0 c_n w g^T, K += mu0 k_n w g^T.

Descriptors (all rows in ``free`` coordinates): contacts (w: slip velocity = w @ z', disc surface
relative to the pad along the sliding direction of the drive; the disc spin is a coordinate, so the
"surface speed" term is zero), the drive (wire elongation = s(t) - g @ z, s(t) = s0 + speed*t),
sensors (acceleration = S @ z'').
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from core.errors import EvaluationFailure, InputError
from core.threads import one_blas_thread
from model.friction.laws import adams_step
from model.rig import effects as E
from model.rig.friction import rig_friction_law
from model.rig.spec import types as S
from model.rig.compile.assemble import Layout, interface_nodes, joint_rows, merge_rigid
from model.rig.compile.craig_bampton import CBBody, reduce
from model.rig.compile.fe import build_fe
from model.rig.spec.geometry import contact_directions, disc_joint, wire_direction
from model.rig.spec.params import with_values


LOCK_STIFFNESS = 1e10   # N/m, tangential pad springs used only to split the static pad forces


@dataclass(frozen=True, eq=False)
class LinearState:
    """One linear model. M, C, K : (n, n) kg, N*s/m, N/m (SI, mixed with rad and modal units);
    T : (n_full, n) full coordinates from these; sensors : (n_channels, n) acceleration rows (m/s^2);
    names : labels of the coordinates (generic ``z<i>`` where a coordinate is a combination)."""
    name: str
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    T: np.ndarray
    sensors: np.ndarray
    names: tuple[str, ...]

    @property
    def n(self) -> int:
        return self.M.shape[0]


@dataclass(frozen=True, eq=False)
class ContactDescriptor:
    """Pad-disc contact. Rows (n_free,): w (slip velocity = w @ z', m/s), r (radial relative velocity),
    g (penetration change = g @ z, m). normal_force N, tangent normal stiffness k_n (N/m), c_n (N*s/m),
    penetration (m) at the static configuration; direction (3,) global sliding direction of the disc."""
    name: str
    point: np.ndarray
    normal: np.ndarray
    direction: np.ndarray
    w: np.ndarray
    r: np.ndarray
    g: np.ndarray
    normal_force: float
    k_n: float
    c_n: float
    penetration: float


@dataclass(frozen=True, eq=False)
class DriveDescriptor:
    """Wire from the disc to the slider moving at ``speed`` (m/s) along ``direction``.

    Wire tension = k*(s - g @ z) + c*(speed - g @ z') with s(t) = s0 + speed*t (m); g (n_free,) maps
    z to the displacement of the disc attachment point along the wire; tension >= 0 (a wire cannot
    push; the simulation must clip it). s0 gives the static preload."""
    point: np.ndarray
    direction: np.ndarray
    g: np.ndarray
    k: float
    c: float
    speed: float
    s0: float
    preload: float


@dataclass(frozen=True, eq=False)
class StaticState:
    """Static configuration: z (n_free,), q (n_full,), forces on the free coordinates f (n_free,),
    pad tangential (circumferential, radial) forces on the pads (n_contacts, 2) N, wire tension N.

    The pads' SUM is exact (disc moment balance: T r_d / r_e); the split between them is set by the
    loop disc - hub - knuckle - guide pins - caliper/piston - pads and the pads' stick stiffness
    (``contact_law.tangential_stiffness``): +0.86 / +0.45 x T with the rig file's 1.14e7 N/m, about
    +2.65 / -1.34 x T with a rigid lock (the pad couple then carries the moment that would tilt the
    caliper against the disc). The inner pad reaches mu_s N first
    (:func:`model.rig.compile.statics.breakaway_wire_force`).
    """
    z: np.ndarray
    q: np.ndarray
    f: np.ndarray
    pad_tangential_force: np.ndarray
    wire_tension: float


@dataclass(frozen=True, eq=False)
class RigModel:
    """Compiled rig (frozen). ``full_names`` (n_full,) label the full coordinates; ``disc_spin`` is the
    row (n_free,) giving the disc spin about its axle relative to the knuckle (rad) = z[0];
    ``rigid_groups`` maps each merged rigid group (named after its heaviest member) to its members;
    ``cb`` holds the Craig-Bampton bodies (their FE models and reduction bases); ``spec`` is the rig
    with the ``effects`` applied (:mod:`model.rig.effects`); ``friction_law`` the eq. 5.2 law of
    :func:`model.rig.friction.rig_friction_law` with the effects; ``mass_full`` (n_full, n_full) kg the
    mass matrix of the full coordinates, block-diagonal by body (a rigid group's 6 coordinates, a
    flexible body's Craig-Bampton ones; an effect's added mass lies in its body's block), the body of a
    coordinate being the part of its ``full_names`` entry before the first dot."""
    spec: S.RigSpec
    full_names: tuple[str, ...]
    free: LinearState
    stick: LinearState
    slip: LinearState
    stick_from_free: np.ndarray
    lock_rows: np.ndarray
    contacts: tuple[ContactDescriptor, ...]
    drive: DriveDescriptor
    static: StaticState
    disc_spin: np.ndarray
    sensor_channels: tuple[str, ...]
    friction_law: object
    cb: dict
    rigid_groups: dict
    truncated_hz: float | None = None
    effects: tuple = ()
    mass_full: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ContactGeometry:
    """A pad-disc contact's geometry in free coordinates: the spec contact, point (3,) m, normal (3,),
    sliding direction (3,) of the disc; rows (n_free,) w (slip velocity = w @ z'), r (radial), g
    (penetration change = g @ z, m)."""
    contact: S.Contact
    point: np.ndarray
    normal: np.ndarray
    direction: np.ndarray
    w: np.ndarray
    r: np.ndarray
    g: np.ndarray


def _null(A: np.ndarray, n: int) -> np.ndarray:
    if A.shape[0] == 0:
        return np.eye(n)
    return sla.null_space(A, rcond=1e-10)


@dataclass(frozen=True, eq=False)
class Structure:
    """What :func:`compile_rig` computes that does not depend on bushing, contact-law or friction values.

    Mf : (n_free, n_free) free-coordinate mass; K_pre, C_pre : (n_full, n_full) stiffness and damping
    before the bushings (flexible bodies), bushing_B : {bushing: (6, n_full)} relative motion of the
    bushing's two ends in its own frame (K += B^T diag(k) B), after : [(K, C) (n_full, n_full)] the
    terms added after the bushings, in order (springs, wire, compliant joints) - replayed in
    :func:`finish` in the same order so a compiled model is bitwise the same however it is made;
    contact_geometry : per contact, :class:`ContactGeometry`; lock : (2 n_contacts, n_free) tangential pad
    rows; Ts : (n_free, n_stick) stick coordinates; f : (n_free,) N chamber force + wire preload;
    g_wire : (n_free,), e_w : (3,) wire direction; sensors_full : (n_channels, n_full); M_full :
    (n_full, n_full) kg the mass before the constraints (:class:`RigModel` ``mass_full``).
    """
    spec: S.RigSpec
    effects: tuple
    full_names: tuple
    T: np.ndarray
    Mf: np.ndarray
    K_pre: np.ndarray
    C_pre: np.ndarray
    bushing_B: dict
    after: tuple
    contact_geometry: tuple
    lock: np.ndarray
    Ts: np.ndarray
    f: np.ndarray
    g_wire: np.ndarray
    e_w: np.ndarray
    sensors_full: np.ndarray
    cb: dict
    rigid_groups: dict
    M_full: np.ndarray


def structure_paths() -> tuple[str, ...]:
    """Path prefixes whose values :func:`finish` takes from its spec (all others live in the Structure)."""
    return ("bushing.", "contact_law.", "friction.")


@one_blas_thread
def compile_rig(spec: S.RigSpec, overrides: dict | None = None, effects=(), truncate_hz: float | None = None,
                modes: int | str | None = None) -> RigModel:
    """Compile ``spec`` (+ ``overrides`` {path: value}, + ``effects``) into a :class:`RigModel`.

    ``overrides`` may address the rig (:mod:`model.rig.spec.params`) and the effects
    (``effect.<name>.<parameter>``, :mod:`model.rig.effects`). ``modes`` overrides every flexible body's
    retained mode count (``"all"``: exact, unreduced FE); ``truncate_hz`` keeps, per state, only the
    undamped modes below that frequency.
    """
    rig_values, effect_values = E.split_values(overrides or {})
    spec = with_values(spec, rig_values)
    effects = E.with_effect_values(effects, effect_values)
    return finish(compile_structure(spec, effects, modes), spec, truncate_hz)


@one_blas_thread
def compile_structure(spec: S.RigSpec, effects=(), modes: int | str | None = None) -> Structure:
    """The value-independent part of :func:`compile_rig` (reused while only :func:`structure_paths` change).

    ``spec`` is the rig without its effects; the structure keeps the effects and the spec with their
    transforms applied (:func:`model.rig.effects.apply_transforms`)."""
    effects = E.check_effects(spec, effects)
    spec = E.apply_transforms(spec, effects)
    groups, owner = merge_rigid(spec)
    extra = [end for e in effects for end in e.attachments(spec)]
    iface = interface_nodes(spec, extra)
    cb: dict[str, CBBody] = {}
    for name, body in spec.flex.items():
        if not iface[name]:
            raise InputError(f"flexible body '{name}'", "must be connected to something", None, "add a joint or bushing", body.source)
        cb[name] = _reduced(body, spec.materials[body.material], tuple(iface[name]), body.modes if modes is None else modes)
    L = Layout(groups, owner, cb)
    n = L.n
    M, K, C = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for g in groups.values():
        o = L.offset[g.name]
        M[o:o + 3, o:o + 3] = g.mass * np.eye(3)
        M[o + 3:o + 6, o + 3:o + 6] = g.inertia
    for name, body in cb.items():
        sl = slice(L.offset[name], L.offset[name] + body.n)
        M[sl, sl] += body.M
        K[sl, sl] += body.K
        C[sl, sl] += spec.flex[name].stiffness_damping * body.K
    for e in effects:
        added = e.mass_matrix(spec, L)
        if added is not None:
            M += added
    K_pre, C_pre = K, C
    bushing_B = {}
    for b in spec.bushings.values():
        R = np.reshape(b.frame, (3, 3))
        D = L.point(b.b, b.at) - L.point(b.a, b.at)
        bushing_B[b.name] = np.vstack([R.T @ D[:3], R.T @ D[3:]])
    after = []
    for s in spec.springs.values():
        e = np.array(s.b_at) - np.array(s.a_at)
        e /= np.linalg.norm(e)
        g = e @ (L.point(s.b, s.b_at)[:3] - L.point(s.a, s.a_at)[:3])
        after.append((s.k * np.outer(g, g), s.c * np.outer(g, g)))
    # wire: elongation = s - e_w . u_disc(a_at); e_w from the attachment towards the slider
    e_w = wire_direction(spec)
    g_wire = e_w @ L.point(spec.wire.a, spec.wire.a_at)[:3]
    after.append((spec.wire.k * np.outer(g_wire, g_wire), spec.wire.c * np.outer(g_wire, g_wire)))
    # constraints: the joints and the drive motion
    rows = [joint_rows(j, L) for j in spec.joints.values()]
    dj = spec.joints[spec.drive.joint]
    rows.append((np.array(dj.axis) @ (L.point(dj.b, dj.at) - L.point(dj.a, dj.at))[:3])[None, :])
    T = _null(np.vstack(rows), n)
    # disc spin (relative to the knuckle, about the revolute axis) as the first free coordinate: its
    # column is the pure spin of the disc (everything else at rest); the other columns span the
    # motions with zero relative spin
    rev = disc_joint(spec)
    disc = spec.contacts[next(iter(spec.contacts))].disc
    axis = np.array(rev.axis)
    spin_full = axis @ (L.point(rev.b, rev.at) - L.point(rev.a, rev.at))[3:]
    if rev.a == disc:
        spin_full = -spin_full
    g = groups[owner[disc]]
    e_spin = np.zeros(n)
    o = L.offset[g.name]
    e_spin[o:o + 3] = np.cross(axis, g.com - np.array(rev.at))
    e_spin[o + 3:o + 6] = axis
    t = T.T @ e_spin
    if np.linalg.norm(T @ t - e_spin) > 1e-9 or abs(spin_full @ e_spin - 1) > 1e-9:
        raise InputError(f"joint '{rev.name}'", "the disc must be free to spin about the revolute axis", rev.axis,
                         "check the joints that hold the disc", rev.source)
    T = T @ np.column_stack([t, sla.null_space((spin_full @ T)[None, :])])
    nf = T.shape[1]
    Mf = T.T @ M @ T
    g_wire_f = g_wire @ T
    # contacts: geometry rows in free coordinates
    cgeo = []
    for c in spec.contacts.values():
        p, nrm = np.array(c.at), np.array(c.normal)
        rhat, direction = contact_directions(spec, c)
        Drel = (L.point(c.disc, p) - L.point(c.pad, p))[:3] @ T
        cgeo.append(ContactGeometry(c, p, nrm, direction, direction @ Drel, rhat @ Drel, -(nrm @ Drel)))
    lock = np.vstack([np.vstack([geo.w, geo.r]) for geo in cgeo])
    Ts = _null(lock, nf)
    f = _chamber_force(spec, L) @ T + spec.wire.preload * g_wire_f
    return Structure(spec, effects, tuple(L.names), T, Mf, K_pre, C_pre, bushing_B, tuple(after),
                     tuple(cgeo), lock, Ts, f, g_wire_f, e_w, _sensor_rows(spec, L), cb,
                     {k: v.members for k, v in groups.items()}, M)


@functools.lru_cache(maxsize=256)
def _reduced(body: S.FlexBody, material, interface: tuple, modes) -> CBBody:
    """The Craig-Bampton body of ``body`` (FE build + reduction), memoized: the two are ~70 % of a
    compile and depend only on the body, its material, interface nodes and mode count (frozen specs),
    so the many compiles of a diagnosis's modal search that leave a body alone reuse it. The arrays
    are shared: nothing downstream writes into them."""
    return reduce(build_fe(body, material), interface, modes)


@one_blas_thread
def finish(st: Structure, spec: S.RigSpec, truncate_hz: float | None = None) -> RigModel:
    """Complete ``st`` with the bushing, contact-law and friction values of ``spec`` into a :class:`RigModel`.

    ``spec`` is the rig without its effects (the structure's effects are applied to it here) and must
    differ from the spec the structure was compiled from only in :func:`structure_paths` (not checked
    here: the callers, :func:`compile_rig` and the calibration adapter, guarantee it).
    """
    spec = E.apply_transforms(spec, st.effects)
    T, Ts, lock, f, g_wire_f, e_w = st.T, st.Ts, st.lock, st.f, st.g_wire, st.e_w
    nf = T.shape[1]
    K, C = st.K_pre.copy(), st.C_pre.copy()
    for name, B in st.bushing_B.items():
        vals = spec.bushing_values(name)
        K += B.T @ np.diag(vals.k) @ B
        C += B.T @ np.diag(vals.c) @ B
    for k_term, c_term in st.after:
        K += k_term
        C += c_term
    Mf, Kf, Cf = st.Mf, T.T @ K @ T, T.T @ C @ T
    law = rig_friction_law(spec, "adams", st.effects)
    cgeo = st.contact_geometry
    # static equilibrium (stick): chamber force + wire preload, Newton on the power-law contacts
    Kst = Kf - spec.wire.k * np.outer(g_wire_f, g_wire_f)   # preload applied as a force (slider free to settle)
    law_c = spec.contact_law
    k_t = law_c.tangential_stiffness if law_c.compliant_stick else LOCK_STIFFNESS
    if law_c.compliant_stick:
        z, pen = _static(spec, np.eye(nf), Kst + k_t * lock.T @ lock, f, [geo.g for geo in cgeo])
    else:
        z, pen = _static(spec, Ts, Kst, f, [geo.g for geo in cgeo])
    contacts, Kc, Cc = [], np.zeros((nf, nf)), np.zeros((nf, nf))
    for geo, d in zip(cgeo, pen):
        g = geo.g
        N = law_c.k * d ** law_c.exponent
        kn = law_c.exponent * law_c.k * d ** (law_c.exponent - 1)
        cn = law_c.c_max * float(adams_step(d, 0.0, 0.0, law_c.penetration_depth, 1.0)[0])
        Kc += kn * np.outer(g, g)
        Cc += cn * np.outer(g, g)
        contacts.append(ContactDescriptor(geo.contact.label, geo.point, geo.normal, geo.direction, geo.w, geo.r, g,
                                          float(N), float(kn), float(cn), float(d)))
    Kf, Cf = Kf + Kc, Cf + Cc
    # pad tangential forces: the split between the two pads is statically indeterminate (both pads
    # hang on the caliper assembly): it is set by the pads' tangential (stick) stiffness, or with a
    # rigid lock by stiff springs (LOCK_STIFFNESS, ~300x the stiffest bushing) instead of multipliers.
    z_pen = z if law_c.compliant_stick else _static(spec, np.eye(nf), Kst + k_t * lock.T @ lock, f,
                                                    [geo.g for geo in cgeo])[0]
    pad_force = k_t * (lock @ z_pen).reshape(-1, 2)
    s0 = spec.wire.preload / spec.wire.k + g_wire_f @ z
    static = StaticState(z, T @ z, f, pad_force, spec.wire.preload)
    # slip linearisation, eq. (2.9)
    Cs, Ks = Cf.copy(), Kf.copy()
    v0 = spec.friction.slip_speed
    mu0, dmu = float(law.mu(v0)), float(law.dmu_dv(v0))
    for cd in contacts:
        Cs += cd.normal_force * dmu * np.outer(cd.w, cd.w) + mu0 * cd.normal_force / v0 * np.outer(cd.r, cd.r)
        Cs += mu0 * cd.c_n * np.outer(cd.w, cd.g)
        Ks += mu0 * cd.k_n * np.outer(cd.w, cd.g)
    S_full = st.sensors_full
    channels = tuple(f"{sn}.{ax}" for sn in spec.sensors for ax in ("x", "y", "z"))
    names_f = ("disc.spin",) + tuple(f"z{i}" for i in range(1, nf))
    free = LinearState("free", Mf, Cf, Kf, T, S_full @ T, names_f)
    slip = LinearState("slip", Mf, Cs, Ks, T, S_full @ T, names_f)
    if law_c.compliant_stick:
        # pads held by their tangential springs: stick = free + k_t, c_t on both in-plane directions
        Ts = np.eye(nf)
        stick = LinearState("stick", Mf, Cf + law_c.tangential_damping * lock.T @ lock, Kf + k_t * lock.T @ lock, T,
                            S_full @ T, names_f)
    else:
        stick = LinearState("stick", Ts.T @ Mf @ Ts, Ts.T @ Cf @ Ts, Ts.T @ Kf @ Ts, T @ Ts, S_full @ T @ Ts,
                            tuple(f"zs{i}" for i in range(Ts.shape[1])))
    if truncate_hz is not None:
        free, stick, slip = (_truncate(st_, truncate_hz) for st_ in (free, stick, slip))
    drive = DriveDescriptor(np.array(spec.wire.a_at), e_w, g_wire_f, spec.wire.k, spec.wire.c, spec.drive.speed, float(s0),
                            spec.wire.preload)
    return RigModel(spec, st.full_names, free, stick, slip, Ts, lock, tuple(contacts), drive, static,
                    np.eye(nf)[0], channels, law, st.cb, st.rigid_groups, truncate_hz, st.effects, st.M_full)


def _chamber_force(spec: S.RigSpec, L: Layout) -> np.ndarray:
    """Pressure force pair on one line of action (the piston axis through ``a``'s centre of mass)."""
    ch = spec.chamber
    F = np.r_[ch.force * np.array(ch.direction), 0, 0, 0]
    at = spec.rigid[ch.a].com if ch.a in spec.rigid else spec.endpoint_position(ch.a)
    return (L.point(ch.a, at) - L.point(ch.b, at)).T @ F


def _static(spec, Ts, K0, f, g_rows):
    """Newton on  K0 z + sum_c N(delta_c) g_c = f  in stick coordinates; delta_c = g_c @ z."""
    law = spec.contact_law
    K0s, fs = Ts.T @ K0 @ Ts, Ts.T @ f
    G = np.vstack(g_rows) @ Ts
    d_guess = (spec.chamber.force / law.k) ** (1 / law.exponent)
    k_sec = spec.chamber.force / d_guess
    y = np.linalg.solve(K0s + k_sec * G.T @ G, fs)
    for _ in range(50):
        d = G @ y
        if np.any(d <= 0):
            raise EvaluationFailure(f"static equilibrium: a pad lost contact (penetration {d.min():.3g} m); check the chamber force direction")
        N = law.k * d ** law.exponent
        kt = law.exponent * law.k * d ** (law.exponent - 1)
        res = K0s @ y + G.T @ N - fs
        step = np.linalg.solve(K0s + G.T @ np.diag(kt) @ G, res)
        y = y - step
        if np.linalg.norm(step) <= 1e-10 * max(np.linalg.norm(y), 1e-12):
            break
    else:
        # very stiff elements (>= 1e11 N/m, e.g. an effect's stiff limit) make the tangent's condition
        # number ~1e9: the steps then stall at round-off above 1e-10 while the force balance holds;
        # accept that, and only that
        d = G @ y
        res = K0s @ y + G.T @ (law.k * d ** law.exponent) - fs
        if not (np.all(d > 0) and np.linalg.norm(res) <= 1e-8 * np.linalg.norm(fs)):
            raise EvaluationFailure("static equilibrium: Newton did not converge in 50 iterations")
    d = G @ y
    if np.any(d <= 0):   # the last step is not checked inside the loop (measured: a diagnosis job crashed on d ** 1.5)
        raise EvaluationFailure(f"static equilibrium: a pad lost contact (penetration {d.min():.3g} m); check the "
                                "chamber force direction")
    z = Ts @ y
    return z, d


def _sensor_rows(spec: S.RigSpec, L: Layout) -> np.ndarray:
    rows = []
    for s in spec.sensors.values():
        P = L.point(s.body, s.at)[:3]
        rows += [np.array(ax) @ P for ax in s.axes]
    return np.vstack(rows)


def _truncate(st: LinearState, f_cut: float) -> LinearState:
    Ksym = 0.5 * (st.K + st.K.T)
    w2, phi = sla.eigh(Ksym, st.M)
    keep = np.sqrt(np.abs(w2)) / (2 * np.pi) < f_cut
    if not keep.any():
        raise InputError("truncate_hz", "must keep at least one mode", f_cut, "raise the cut-off frequency")
    P = phi[:, keep]
    return LinearState(st.name, P.T @ st.M @ P, P.T @ st.C @ P, P.T @ st.K @ P, st.T @ P, st.sensors @ P,
                       tuple(f"eta{i}" for i in range(P.shape[1])))
