"""Geometry read off a rig spec (no compilation): the disc's bearing, the wire's direction, each pad's
in-plane directions. Used by the compiler and by effects that move contact points.
"""
from __future__ import annotations

import numpy as np

from core.errors import InputError
from model.rig.spec import types as S


def disc_joint(spec: S.RigSpec) -> S.Joint:
    """The revolute joint that carries the disc of the first contact (the hub bearing)."""
    disc = next(iter(spec.contacts.values())).disc
    for j in spec.joints.values():
        if j.type == "revolute" and disc in (j.a, j.b):
            return j
    raise InputError(f"disc '{disc}'", "must be carried by a revolute joint", None, "add the hub bearing joint", spec.path)


def wire_direction(spec: S.RigSpec) -> np.ndarray:
    """(3,) unit vector from the wire's disc attachment towards the slider (the pull)."""
    b = spec.wire.b
    slider_at = np.array(spec.rigid[b].com) if b in spec.rigid else np.array(spec.endpoint_position(b))
    e_w = slider_at - np.array(spec.wire.a_at)
    return e_w / np.linalg.norm(e_w)


def contact_directions(spec: S.RigSpec, contact: S.Contact) -> tuple[np.ndarray, np.ndarray]:
    """(radial, sliding) unit vectors (3,) at the contact point: ``radial`` from the disc axle outwards
    in the disc plane, ``sliding`` the direction the disc surface moves there under the wire's pull."""
    rev = disc_joint(spec)
    axis, centre = np.array(rev.axis), np.array(rev.at)
    rad = np.array(contact.at) - centre
    rad -= axis * (rad @ axis)
    rhat = rad / np.linalg.norm(rad)
    torque_sign = np.sign(axis @ np.cross(np.array(spec.wire.a_at) - centre, wire_direction(spec)))
    return rhat, torque_sign * np.cross(axis, rhat)
