"""Small finite-element models of the flexible parts: 3D Euler-Bernoulli beam frames.

Each member of a :class:`~model.rig.spec.FlexBody` is meshed with ``elements`` two-node beam
elements (6 DOF per node: ux, uy, uz, rx, ry, rz in global axes, m and rad). Element matrices are
the textbook ones (Przemieniecki 1968; consistent mass without rotary inertia of the section,
torsional mass rho*Ip). The density is scaled so the model has the part's ``mass``: the bosses,
bolts and housings a beam frame leaves out are smeared along the members.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError
from model.rig.spec.types import FlexBody, Material, Member


@dataclass(frozen=True)
class Section:
    """Area A (m^2), second moments Iy (about local y, bending in x-z), Iz (m^4), torsion constant J (m^4)."""
    A: float
    Iy: float
    Iz: float
    J: float


def section_properties(member: Member) -> Section:
    d = dict(member.dims)
    if member.section == "round":
        r = d["d"] / 2
        I = np.pi * r ** 4 / 4
        return Section(np.pi * r ** 2, I, I, 2 * I)
    if member.section == "tube":
        do, di = d["d"], d["d"] - 2 * d["t"]
        if di <= 0:
            raise InputError(f"member {member.a}-{member.b}", "tube wall t must be < d/2", d["t"], "use a thinner wall or 'round'")
        I = np.pi * (do ** 4 - di ** 4) / 64
        return Section(np.pi * (do ** 2 - di ** 2) / 4, I, I, 2 * I)
    if member.section == "rect":
        b, h = d["b"], d["h"]     # b along local y, h along local z ("up")
        a, c = max(b, h), min(b, h)
        J = a * c ** 3 * (1 / 3 - 0.21 * c / a * (1 - c ** 4 / (12 * a ** 4)))   # Roark, solid rectangle
        return Section(b * h, b * h ** 3 / 12, h * b ** 3 / 12, J)
    if member.section == "box":
        b, h, t = d["b"], d["h"], d["t"]
        if 2 * t >= min(b, h):
            raise InputError(f"member {member.a}-{member.b}", "box wall t must be < min(b, h)/2", t, "use a thinner wall or 'rect'")
        bi, hi = b - 2 * t, h - 2 * t
        J = 2 * t * (b - t) ** 2 * (h - t) ** 2 / (b + h - 2 * t)   # Bredt, thin-walled closed section
        return Section(b * h - bi * hi, (b * h ** 3 - bi * hi ** 3) / 12, (h * b ** 3 - hi * bi ** 3) / 12, J)
    raise InputError(f"member {member.a}-{member.b}", "unknown section kind", member.section, "use round, tube, rect or box")


def beam_element(L: float, E: float, G: float, rho: float, s: Section) -> tuple[np.ndarray, np.ndarray]:
    """Local stiffness and consistent mass (12x12; DOF order u1 v1 w1 rx1 ry1 rz1 u2 ... ; N/m, kg)."""
    k = np.zeros((12, 12))
    m = np.zeros((12, 12))
    ax = np.array([[1, -1], [-1, 1]])
    for (i, j), val in (((0, 6), E * s.A / L), ((3, 9), G * s.J / L)):
        k[np.ix_([i, j], [i, j])] += val * ax
    mass = rho * s.A * L
    m[np.ix_([0, 6], [0, 6])] += mass / 6 * np.array([[2, 1], [1, 2]])
    m[np.ix_([3, 9], [3, 9])] += rho * (s.Iy + s.Iz) * L / 6 * np.array([[2, 1], [1, 2]])
    kb = np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                   [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]]) / L ** 3
    mb = mass / 420 * np.array([[156, 22 * L, 54, -13 * L], [22 * L, 4 * L * L, 13 * L, -3 * L * L],
                                [54, 13 * L, 156, -22 * L], [-13 * L, -3 * L * L, -22 * L, 4 * L * L]])
    flip = np.diag([1, -1, 1, -1])   # x-z plane: positive ry turns +x towards -z
    k[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] += E * s.Iz * kb
    m[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] += mb
    k[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] += E * s.Iy * flip @ kb @ flip
    m[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] += flip @ mb @ flip
    return k, m


def _rotation(p1: np.ndarray, p2: np.ndarray, up: np.ndarray | None) -> np.ndarray:
    """Rows = local x (along the member), y, z (section 'up', h direction) in global coordinates."""
    ex = (p2 - p1) / np.linalg.norm(p2 - p1)
    cand = [up] if up is not None else []
    cand += [np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])]
    for c in cand:
        ez = c - ex * (c @ ex)
        if np.linalg.norm(ez) > 1e-3:
            ez /= np.linalg.norm(ez)
            return np.vstack([ex, np.cross(ez, ex), ez])
    raise AssertionError("unreachable: two orthogonal candidates cannot both be parallel to ex")


@dataclass(frozen=True, eq=False)
class FEModel:
    """Assembled beam model of one flexible body.

    node_names : (n_nodes,) names; named nodes first, then generated interior nodes ``"<a>-<b>:<i>"``
    coords : (n_nodes, 3) m;  K, M : (6 n_nodes, 6 n_nodes) N/m (N*m/rad), kg (kg*m^2)
    """
    name: str
    node_names: tuple[str, ...]
    coords: np.ndarray
    K: np.ndarray
    M: np.ndarray

    def dofs(self, node: str) -> np.ndarray:
        i = self.node_names.index(node)
        return np.arange(6 * i, 6 * i + 6)

    @property
    def mass(self) -> float:
        """Total translational mass (kg), from the mass matrix and a rigid x-translation."""
        u = np.zeros(self.M.shape[0])
        u[0::6] = 1.0
        return float(u @ self.M @ u)


def build_fe(body: FlexBody, material: Material) -> FEModel:
    """Mesh and assemble the body's members; density scaled so the model's mass equals ``body.mass``."""
    names = [n for n, _ in body.nodes]
    coords = [np.array(p) for _, p in body.nodes]
    elems = []   # (i, j, member)
    for mem in body.members:
        ia, ib = names.index(mem.a), names.index(mem.b)
        if np.linalg.norm(coords[ib] - coords[ia]) < 1e-6:
            raise InputError(f"flexible body '{body.name}'", f"member {mem.a}-{mem.b} must have length > 0", 0.0,
                             "move one of its nodes", body.source)
        chain = [ia]
        for e in range(1, mem.elements):
            names.append(f"{mem.a}-{mem.b}:{e}")
            coords.append(coords[ia] + (coords[ib] - coords[ia]) * e / mem.elements)
            chain.append(len(names) - 1)
        chain.append(ib)
        elems += [(chain[e], chain[e + 1], mem) for e in range(mem.elements)]
    n = len(names)
    X = np.array(coords)
    G = material.E / (2 * (1 + material.nu))
    K = np.zeros((6 * n, 6 * n))
    M = np.zeros((6 * n, 6 * n))
    for i, j, mem in elems:
        s = section_properties(mem)
        L = float(np.linalg.norm(X[j] - X[i]))
        ke, me = beam_element(L, material.E, G, material.density, s)
        if mem.stiffness_scale != 1.0:
            ke = ke * mem.stiffness_scale
        R = _rotation(X[i], X[j], None if mem.up is None else np.array(mem.up))
        T = np.kron(np.eye(4), R)
        idx = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
        K[np.ix_(idx, idx)] += T.T @ ke @ T
        M[np.ix_(idx, idx)] += T.T @ me @ T
    connected = np.zeros(n, bool)
    for i, j, _ in elems:
        connected[[i, j]] = True
    if not connected.all():
        lone = [names[i] for i in np.flatnonzero(~connected)]
        raise InputError(f"flexible body '{body.name}'", "every node must belong to a member", lone,
                         "add a member to the node or remove it", body.source)
    model = FEModel(body.name, tuple(names), X, K, M)
    return FEModel(body.name, tuple(names), X, K * body.stiffness_scale, M * (body.mass / model.mass))
