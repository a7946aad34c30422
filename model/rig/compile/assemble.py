"""Small-motion assembly helpers: the full coordinate layout and point operators.

Full coordinates ``q`` (before constraints): for every rigid group (rigid bodies joined by fixed
joints, merged) 6 coordinates (ux, uy, uz at its centre of mass, m; small rotation rx, ry, rz, rad;
global axes), then for every flexible body its Craig-Bampton coordinates. A point operator
``P (6, n_full)`` gives the displacement (m) and rotation (rad) of a point of a body: u(p) = u +
theta x (p - c).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from model.rig.spec import types as S
from model.rig.compile.craig_bampton import CBBody


def skew(v) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class RigidGroup:
    """Merged rigid bodies: mass kg, com (3,) m, inertia (3, 3) kg*m^2 about com, global axes."""
    name: str
    members: tuple[str, ...]
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def merge_rigid(spec: S.RigSpec) -> tuple[dict[str, RigidGroup], dict[str, str]]:
    """Union of rigid bodies joined by fixed joints. Returns groups by name and body -> group name."""
    parent = {n: n for n in spec.rigid}

    def find(n):
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    for j in spec.joints.values():
        if j.type == "fixed" and j.a in spec.rigid and j.b in spec.rigid:
            parent[find(j.a)] = find(j.b)
    groups: dict[str, list[str]] = {}
    for n in spec.rigid:
        groups.setdefault(find(n), []).append(n)
    out, owner = {}, {}
    for members in groups.values():
        bodies = [spec.rigid[n] for n in members]
        name = max(bodies, key=lambda b: b.mass).name
        m = sum(b.mass for b in bodies)
        c = sum(b.mass * np.array(b.com) for b in bodies) / m
        J = np.zeros((3, 3))
        for b in bodies:
            d = np.array(b.com) - c
            J += np.reshape(b.inertia, (3, 3)) + b.mass * (d @ d * np.eye(3) - np.outer(d, d))
        out[name] = RigidGroup(name, tuple(members), m, c, J)
        owner.update({n: name for n in members})
    return out, owner


class Layout:
    """Offsets of every rigid group and reduced flexible body in the full coordinate vector."""

    def __init__(self, groups: dict[str, RigidGroup], owner: dict[str, str], cb: dict[str, CBBody]):
        self.groups, self.owner, self.cb = groups, owner, cb
        self.offset, self.names = {}, []
        n = 0
        for g in groups:
            self.offset[g] = n
            self.names += [f"{g}.{d}" for d in ("ux", "uy", "uz", "rx", "ry", "rz")]
            n += 6
        for f, body in cb.items():
            self.offset[f] = n
            self.names += body.coordinate_names()
            n += body.n
        self.n = n

    def point(self, endpoint: str, p) -> np.ndarray:
        """(6, n): [u(p); theta] of the body named by ``endpoint`` at point ``p`` (m)."""
        P = np.zeros((6, self.n))
        if endpoint == "ground":
            return P
        p = np.asarray(p, float)
        if endpoint in self.owner:
            g = self.groups[self.owner[endpoint]]
            o = self.offset[g.name]
            P[:3, o:o + 3] = np.eye(3)
            P[:3, o + 3:o + 6] = -skew(p - g.com)
            P[3:, o + 3:o + 6] = np.eye(3)
            return P
        body, node = endpoint.split(".", 1)
        cb = self.cb[body]
        o = self.offset[body]
        rows = cb.node_rows(node)
        x = cb.fe.coords[cb.fe.node_names.index(node)]
        P[:3, o:o + cb.n] = rows[:3] - skew(p - x) @ rows[3:]
        P[3:, o:o + cb.n] = rows[3:]
        return P

    def body_of(self, endpoint: str) -> str:
        return self.owner.get(endpoint, endpoint.split(".", 1)[0])


def perpendicular_pair(axis) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``axis`` to a right-handed orthonormal frame."""
    a = np.asarray(axis, float)
    t = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = t - a * (t @ a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(a, e1)


def joint_rows(joint: S.Joint, layout: Layout) -> np.ndarray:
    """Constraint rows (n_c, n_full) of a joint, small motion: relative motion b - a at the joint."""
    D = layout.point(joint.b, joint.at) - layout.point(joint.a, joint.at)
    if joint.type == "fixed":
        return D
    if joint.type == "spherical":
        return D[:3]
    e1, e2 = perpendicular_pair(joint.axis)
    tr = np.vstack([e1 @ D[:3], e2 @ D[:3]])
    rot = np.vstack([e1 @ D[3:], e2 @ D[3:]])
    if joint.type == "revolute":
        return np.vstack([D[:3], rot])
    if joint.type == "cylindrical":
        return np.vstack([tr, rot])
    return np.vstack([tr, D[3:]])   # translational


def interface_nodes(spec: S.RigSpec, extra: list[str]) -> dict[str, list[str]]:
    """Nodes of each flexible body that a connection (or augmentation) touches, in file order."""
    ends = []
    for j in spec.joints.values():
        ends += [j.a, j.b]
    for b in spec.bushings.values():
        ends += [b.a, b.b]
    for s in spec.springs.values():
        ends += [s.a, s.b]
    ends += [spec.wire.a, spec.wire.b, spec.chamber.a, spec.chamber.b] + extra
    for c in spec.contacts.values():
        ends += [c.pad, c.disc]
    out = {f: [] for f in spec.flex}
    for e in ends:
        if "." in e:
            body, node = e.split(".", 1)
            if node not in out[body]:
                out[body].append(node)
    return out
