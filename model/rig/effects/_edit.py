"""Spec edits shared by the effects and the twins: every one returns a new spec (the input is frozen).

Names of what an effect adds (rigid bodies, bushings, springs) must be new to the rig; the effects
check that in their :meth:`~model.rig.effects.Effect.check` with :func:`require_new_name`.
"""
from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np

from core.errors import InputError
from model.rig.spec import types as S

IDENTITY_FRAME = tuple(np.eye(3).ravel())


def _mp(mapping, key, value):
    return MappingProxyType({**mapping, key: value})


def endpoint_exists(spec, endpoint: str) -> bool:
    """``endpoint`` is a rigid body or ``"<flex>.<node>"`` of ``spec``."""
    if endpoint in spec.rigid:
        return True
    body, _, node = endpoint.partition(".")
    return body in spec.flex and node in dict(spec.flex[body].nodes)


def endpoint_point(spec, endpoint: str) -> np.ndarray:
    """(3,) m: a flexible node's position or a rigid body's centre of mass."""
    if endpoint in spec.rigid:
        return np.array(spec.rigid[endpoint].com, float)
    return np.array(spec.endpoint_position(endpoint), float)


def grounded_fixed_joints(spec) -> list[str]:
    """Fixed joints with ``"ground"`` on one side (the consoles' mounts), sorted."""
    return sorted(n for n, j in spec.joints.items() if j.type == "fixed" and "ground" in (j.a, j.b))


def ground_attachments(spec):
    """Grounded fixed joints (not the drive's), bushings and springs to ground, and their points (n, 3) m."""
    joints = grounded_fixed_joints(spec)
    bushings = [n for n, b in spec.bushings.items() if "ground" in (b.a, b.b)]
    springs = [n for n, s in spec.springs.items() if "ground" in (s.a, s.b)]
    points = [spec.joints[n].at for n in joints] + [spec.bushings[n].at for n in bushings]
    points += [s.b_at if s.b == "ground" else s.a_at for s in (spec.springs[n] for n in springs)]
    return joints, bushings, springs, np.array(points, float).reshape(-1, 3)


def require_new_name(effect, spec, what: str = "an element") -> None:
    """InputError unless ``effect.name`` is free among the rig's bodies, bushings and springs and has
    no dot (a dot in an endpoint means ``<flex>.<node>``)."""
    if "." in effect.name:
        raise InputError(f"effect '{effect.name}' ({effect.kind})", f"its name becomes {what} and must not contain "
                         "'.'", effect.name, "use '@', '_' or '-' instead")
    taken = set(spec.rigid) | set(spec.flex) | set(spec.bushings) | set(spec.springs) | {"ground"}
    if effect.name in taken:
        raise InputError(f"effect '{effect.name}' ({effect.kind})", f"its name becomes {what} and must not be a body, "
                         "bushing or spring of the rig", effect.name, "rename the effect")


def require_flex_body(spec, body: str, element: str) -> None:
    """InputError (on ``element``) unless ``body`` is one of the rig's flexible bodies."""
    if body not in spec.flex:
        raise InputError(element, "must name a flexible body", body, f"use one of {sorted(spec.flex)}")


def with_rigid(spec, body: S.RigidBody):
    return dataclasses.replace(spec, rigid=_mp(spec.rigid, body.name, body))


def with_joints(spec, drop=(), add=()):
    """``spec`` without the joints named in ``drop`` and with the :class:`~model.rig.spec.types.Joint` s ``add``."""
    joints = {n: j for n, j in spec.joints.items() if n not in drop}
    joints.update({j.name: j for j in add})
    return dataclasses.replace(spec, joints=MappingProxyType(joints))


def with_bushing(spec, name: str, label: str, a: str, b: str, at, k, c, source: str, frame=IDENTITY_FRAME):
    """``spec`` with a bushing ``name`` between endpoints ``a`` and ``b`` at ``at`` (3,) m, its values
    ``k`` (6,) N/m x3, N*m/rad x3 and ``c`` (6,) N*s/m x3, N*m*s/rad x3 in the active bushing set;
    ``frame`` (9,) row-major 3x3 whose columns are the bushing's local axes (default: global)."""
    bushing = S.Bushing(name, label, a, b, tuple(float(x) for x in at), tuple(frame), source)
    values = S.BushingValues(tuple(float(x) for x in k), tuple(float(x) for x in c), source)
    sets = dict(spec.bushing_sets)
    sets[spec.bushing_set] = _mp(sets[spec.bushing_set], name, values)
    return dataclasses.replace(spec, bushings=_mp(spec.bushings, name, bushing), bushing_sets=MappingProxyType(sets))


def with_bushing_values(spec, name: str, values: S.BushingValues):
    sets = dict(spec.bushing_sets)
    sets[spec.bushing_set] = _mp(sets[spec.bushing_set], name, values)
    return dataclasses.replace(spec, bushing_sets=MappingProxyType(sets))


def with_flex(spec, name: str, **changes):
    return dataclasses.replace(spec, flex=_mp(spec.flex, name, dataclasses.replace(spec.flex[name], **changes)))


def ground_replaced(spec, new: str, joints=(), bushings=(), springs=()):
    """``spec`` with ``"ground"`` replaced by the endpoint ``new`` in the named joints, bushings and springs."""
    sub = lambda e: new if e == "ground" else e  # noqa: E731
    out = with_joints(spec, add=[dataclasses.replace(spec.joints[n], a=sub(spec.joints[n].a), b=sub(spec.joints[n].b))
                                 for n in joints])
    out = dataclasses.replace(out, bushings=MappingProxyType({
        n: dataclasses.replace(b, a=sub(b.a), b=sub(b.b)) if n in bushings else b for n, b in out.bushings.items()}))
    return dataclasses.replace(out, springs=MappingProxyType({
        n: dataclasses.replace(s, a=sub(s.a), b=sub(s.b)) if n in springs else s for n, s in out.springs.items()}))


def ring_inertia(mass: float, radius: float, axis) -> tuple[float, ...]:
    """(9,) kg*m^2: a thin ring of ``mass`` kg and ``radius`` m about ``axis`` (m r^2 about the axis,
    m r^2 / 2 about every diameter), row-major 3x3."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    J = mass * radius ** 2 * (0.5 * np.eye(3) + 0.5 * np.outer(a, a))
    return tuple(J.ravel())
