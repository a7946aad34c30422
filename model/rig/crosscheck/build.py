"""The rig description built as an exudyn 1.13 multibody system (independent cross-check, issue 3 item 7).

The same :class:`~model.rig.spec.RigSpec` that :func:`model.rig.compile.compile_rig` compiles is
built here item by item with exudyn's own objects, so that the two assemblies share only the
description and the flexible bodies' finite-element matrices:

- every rigid body of the file (no merging): ``NodeRigidBodyRxyz`` + ``ObjectRigidBody``. Rxyz, not
  rotation-vector nodes: the latter gave wrong eigenvalues on this machine (exudyn-facts.md).
- every joint, fixed ones included: ``ObjectJointGeneric`` with ``constrainedAxes`` in a joint frame
  whose z axis is the joint axis (given to the markers as ``localHT``). The drive (JOINT_30 plus the
  prescribed slider motion) is an ``ObjectConnectorCoordinate`` on the slider's axial coordinate.
- the five bushings: ``ObjectConnectorRigidBodySpringDamper`` (diagonal 6x6 in the bushing frame,
  the frame given to both markers), the suspension spring and the wire: ``ObjectConnectorSpringDamper``.
- the pads: normal contact eq. (5.1) as a ``RigidBodySpringDamper`` user function in the contact frame
  (z = normal), stick = tangential lock (``ObjectJointGeneric`` on the two in-plane axes), or with a
  finite ``contact_law.tangential_stiffness`` the pads' stick springs (``ObjectConnectorRigidBodySpringDamper``
  with k_t, c_t on the two in-plane axes).
- the brake chamber force: a pair of ``LoadForceVector`` on piston and caliper.

Flexible bodies. exudyn's FFRF route (``FEMinterface`` -> Hurty-Craig-Bampton modes ->
``CreateFFRFReducedOrderObject``) assumes 3 translational DOF per mesh node: its rigid-body modes are
``kron(ones(nNodes), eye(3))`` and interface rotations come from node clouds
(``MarkerSuperElementRigid``). The rig's flexible parts are 3D beam frames with 6 DOF per node
(model/rig/fe.py), whose rotations and rotary inertia that route would misread as point
displacements. The documented substitute used here: each part is a *linear Craig-Bampton
superelement inside exudyn*, an ``ObjectGenericODE2`` carrying the reduced M, K (and C = beta K)
of :func:`model.rig.compile.craig_bampton.reduce` on its nodes: one ``NodeRigidBodyRxyz`` per interface node
(its 6 coordinates are the interface displacements and small rotations) and one ``NodeGenericODE2``
with the fixed-interface modal amplitudes. Joints and bushings attach to the interface nodes through
``MarkerBodyRigid(localHT=...)`` on a massless ``ObjectRigidBody`` sharing the interface node (exudyn's
``MarkerNodeRigid`` takes no offset point). For small motion this is what the FFRF body reduces to at rest; it
is not valid for large rotations of a flexible part (none occur in the rig: the disc, the only part
that turns, is rigid).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import InputError
from model.friction.laws import adams_step
from model.rig.spec import types as S
from model.rig.compile.assemble import interface_nodes, perpendicular_pair, skew
from model.rig.compile.craig_bampton import CBBody, reduce
from model.rig.compile.fe import build_fe
from model.rig.spec.params import with_values

_CONSTRAINED_AXES = {   # in the joint frame (x, y, z = axis), translations then rotations
    "fixed": [1, 1, 1, 1, 1, 1],
    "spherical": [1, 1, 1, 0, 0, 0],
    "revolute": [1, 1, 1, 1, 1, 0],
    "cylindrical": [1, 1, 0, 1, 1, 0],
    "translational": [1, 1, 0, 1, 1, 1],
}


def _exudyn():
    import exudyn as exu                 # imported lazily: the rest of model.rig must not need exudyn
    from exudyn import itemInterface as ii
    return exu, ii


class PadNormalLaw:
    """Eq. (5.1) as an exudyn ``springForceTorqueUserFunction`` in the contact frame (z = normal, pad -> disc).

    Marker 0 is on the pad, marker 1 on the disc; exudyn's relative displacement is disc - pad in
    the contact frame, so the penetration is ``delta = -dz`` and the spring-force convention of the
    connector (force on marker 1 = -f) needs ``f_z = -(k delta^e + c(delta) delta')``. ``linear``:
    ``None`` for the nonlinear law, or ``(k_n, c_n)`` to make the connector a linear spring-damper
    (the tangent of the law at a chosen penetration, used for the small-motion linearisation).
    The instance must stay referenced while the exudyn system lives (it does: the ExudynRig holds it).
    """

    def __init__(self, law: S.ContactLaw):
        self.law = law
        self.linear: tuple[float, float] | None = None

    def damping(self, delta: float) -> float:
        """c(delta) = c_max * step(delta, 0, 0, d, 1), N*s/m."""
        return self.law.c_max * float(adams_step(delta, 0.0, 0.0, self.law.penetration_depth, 1.0)[0])

    def tangent(self, delta: float) -> tuple[float, float]:
        """(k_n N/m, c_n N*s/m) of the law at penetration ``delta`` (m)."""
        return self.law.exponent * self.law.k * delta ** (self.law.exponent - 1), self.damping(delta)

    def __call__(self, mbs, t, itemNumber, displacement, rotation, velocity, angularVelocity, stiffness, damping,
                 rotJ0, rotJ1, offset):
        dz, vz = displacement[2], velocity[2]
        if self.linear is not None:
            kn, cn = self.linear
            return [0.0, 0.0, kn * dz + cn * vz, 0.0, 0.0, 0.0]
        delta = -dz
        if delta <= 0.0:
            return [0.0] * 6
        return [0.0, 0.0, -(self.law.k * delta ** self.law.exponent) + self.damping(delta) * vz, 0.0, 0.0, 0.0]


@dataclass(frozen=True, eq=False)
class ExudynRig:
    """An exudyn system built from a rig spec (``SC``, ``mbs`` live exudyn objects, assembled).

    ``nodes`` maps rigid bodies and ``"<flex>.<node>"`` interface nodes to exudyn node numbers;
    ``modal_nodes`` flex name -> NodeGenericODE2 (absent for 0 modes); ``sensors`` (n_channels,
    n_ode2) rows giving the sensor displacements (m) from the ODE2 coordinates at small motion
    (channels ``channels``); ``contacts`` (joint, normal connector) per contact; ``pad_laws`` the
    contact user functions per contact; ``wire`` (its unloaded length ``wire_reference_length`` m)/``chamber_loads``/``drive`` the exudyn item numbers;
    ``cb`` the Craig-Bampton bodies whose M, K the superelements carry.
    """
    spec: S.RigSpec
    SC: object
    mbs: object
    nodes: dict
    bodies: dict
    modal_nodes: dict
    cb: dict
    joints: dict
    bushings: dict
    contacts: dict
    pad_laws: dict
    wire: object
    wire_reference_length: float
    spring: dict
    chamber_loads: tuple
    chamber_vector: np.ndarray
    drive: object
    sensors: np.ndarray
    channels: tuple[str, ...]


def build_exudyn_rig(spec: S.RigSpec, overrides: dict | None = None, modes: int | str | None = None,
                     contact_frame_rotation: np.ndarray | None = None) -> ExudynRig:
    """Build ``spec`` (+ ``overrides`` {path: value}) as an exudyn system, pads stuck (tangential lock).

    ``modes`` overrides every flexible body's retained mode count, as in ``compile_rig``.
    ``contact_frame_rotation`` (3, 3), for sensitivity studies: turn both pad contact frames (lock
    and normal law) by this rotation, e.g. the brake assembly's rotation in the preloaded static state. The system
    is assembled at the undeformed reference configuration with the chamber force and the wire
    preload switched off; :mod:`model.rig.crosscheck.modes` switches them on for the static solution.
    """
    exu, ii = _exudyn()
    spec = with_values(spec, overrides or {})
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    nodes, bodies, ref = {}, {}, {}
    for name, b in spec.rigid.items():
        J = np.reshape(b.inertia, (3, 3))
        nodes[name] = mbs.AddNode(ii.NodeRigidBodyRxyz(referenceCoordinates=[*b.com, 0.0, 0.0, 0.0]))
        bodies[name] = mbs.AddObject(ii.ObjectRigidBody(
            mass=b.mass, inertia=[J[0, 0], J[1, 1], J[2, 2], J[1, 2], J[0, 2], J[0, 1]], nodeNumber=nodes[name]))
        ref[name] = np.array(b.com)
    iface = interface_nodes(spec, [])
    cb: dict[str, CBBody] = {}
    modal_nodes = {}
    for name, body in spec.flex.items():
        if not iface[name]:
            raise InputError(f"flexible body '{name}'", "must be connected to something", None, "add a joint or bushing", body.source)
        red = reduce(build_fe(body, spec.materials[body.material]), iface[name], body.modes if modes is None else modes)
        cb[name] = red
        numbers = []
        for node in red.interface:
            x = red.fe.coords[red.fe.node_names.index(node)]
            key = f"{name}.{node}"
            nodes[key] = mbs.AddNode(ii.NodeRigidBodyRxyz(referenceCoordinates=[*x, 0.0, 0.0, 0.0]))
            # massless rigid body on the node: carries markers at points away from the node
            bodies[key] = mbs.AddObject(ii.ObjectRigidBody(mass=0.0, inertia=[0.0] * 6, nodeNumber=nodes[key]))
            ref[key] = x
            numbers.append(nodes[key])
        if red.n_modes:
            z = [0.0] * red.n_modes
            modal_nodes[name] = mbs.AddNode(ii.NodeGenericODE2(referenceCoordinates=z, initialCoordinates=z,
                                                               initialCoordinates_t=z, numberOfODE2Coordinates=red.n_modes))
            numbers.append(modal_nodes[name])
        bodies[name] = mbs.AddObject(ii.ObjectGenericODE2(
            nodeNumbers=numbers, massMatrix=red.M, stiffnessMatrix=red.K,
            dampingMatrix=body.stiffness_damping * red.K))

    def marker(endpoint: str, p, R=np.eye(3)):
        p = np.asarray(p, float)
        if endpoint == "ground":
            return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localHT=exu.HT(rotation=R, translation=p)))
        if endpoint in spec.rigid:
            return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=bodies[endpoint], localHT=exu.HT(rotation=R, translation=p - ref[endpoint])))
        if endpoint not in bodies:
            raise InputError(f"endpoint '{endpoint}'", "must be a rigid body or an interface node of a flexible body", endpoint,
                             "connect a joint or bushing to that node")
        return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=bodies[endpoint], localHT=exu.HT(rotation=R, translation=p - ref[endpoint])))

    joints = {}
    for j in spec.joints.values():
        if j.axis is None:
            R = np.eye(3)
        else:
            e1, e2 = perpendicular_pair(j.axis)
            R = np.column_stack([e1, e2, np.asarray(j.axis)])
        joints[j.name] = mbs.AddObject(ii.ObjectJointGeneric(markerNumbers=[marker(j.a, j.at, R), marker(j.b, j.at, R)],
                                                             constrainedAxes=_CONSTRAINED_AXES[j.type]))
    bushings = {}
    for b in spec.bushings.values():
        vals = spec.bushing_values(b.name)
        R = np.reshape(b.frame, (3, 3))
        bushings[b.name] = mbs.AddObject(ii.ObjectConnectorRigidBodySpringDamper(
            markerNumbers=[marker(b.a, b.at, R), marker(b.b, b.at, R)], stiffness=np.diag(vals.k), damping=np.diag(vals.c)))
    springs = {}
    for s in spec.springs.values():
        L0 = float(np.linalg.norm(np.array(s.b_at) - np.array(s.a_at)))
        springs[s.name] = mbs.AddObject(ii.ObjectConnectorSpringDamper(
            markerNumbers=[marker(s.a, s.a_at), marker(s.b, s.b_at)], referenceLength=L0, stiffness=s.k, damping=s.c))
    w = spec.wire
    slider_at = np.array(spec.rigid[w.b].com) if w.b in spec.rigid else np.array(spec.endpoint_position(w.b))
    wire_length = float(np.linalg.norm(slider_at - np.array(w.a_at)))
    wire = mbs.AddObject(ii.ObjectConnectorSpringDamper(
        markerNumbers=[marker(w.a, w.a_at), marker(w.b, slider_at)], referenceLength=wire_length, stiffness=w.k, damping=w.c, force=0.0))
    # drive: the slider's coordinate along the drive axis is prescribed (held at 0 here)
    dj = spec.joints[spec.drive.joint]
    slider = dj.b if dj.a == "ground" else dj.a
    axis = np.asarray(dj.axis)
    k_ax = int(np.argmax(np.abs(axis)))
    if slider not in spec.rigid or abs(abs(axis[k_ax]) - 1.0) > 1e-12:
        raise InputError(f"drive joint '{dj.name}'", "must move a rigid body along a global axis (exudyn build)", dj.axis,
                         "align the drive axis with x, y or z", dj.source)
    g_node = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    drive = mbs.AddObject(ii.ObjectConnectorCoordinate(markerNumbers=[
        mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=g_node, coordinate=0)),
        mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=nodes[slider], coordinate=k_ax))]))
    # pads: tangential lock + normal law in the contact frame (x circumferential, y radial, z normal)
    pad_laws = {}
    discs = {c.disc for c in spec.contacts.values()}
    rev = next(j for j in spec.joints.values() if j.type == "revolute" and {j.a, j.b} & discs)
    contacts = {}
    for c in spec.contacts.values():
        rad = np.array(c.at) - np.array(rev.at)
        rad -= np.asarray(rev.axis) * (rad @ np.asarray(rev.axis))
        ey = rad / np.linalg.norm(rad)
        ez = np.asarray(c.normal)
        R = np.column_stack([np.cross(ey, ez), ey, ez])
        if contact_frame_rotation is not None:
            R = np.asarray(contact_frame_rotation) @ R
        m0, m1 = marker(c.pad, c.at, R), marker(c.disc, c.at, R)
        law_t = spec.contact_law
        if law_t.compliant_stick:   # the pads' stick springs (friction-layer shear), as the project's stick state
            kt, ct = law_t.tangential_stiffness, law_t.tangential_damping
            lock = mbs.AddObject(ii.ObjectConnectorRigidBodySpringDamper(
                markerNumbers=[m0, m1], stiffness=np.diag([kt, kt, 0.0, 0.0, 0.0, 0.0]), damping=np.diag([ct, ct, 0.0, 0.0, 0.0, 0.0])))
        else:
            lock = mbs.AddObject(ii.ObjectJointGeneric(markerNumbers=[m0, m1], constrainedAxes=[1, 1, 0, 0, 0, 0]))
        pad_laws[c.label] = pad_law = PadNormalLaw(spec.contact_law)
        normal = mbs.AddObject(ii.ObjectConnectorRigidBodySpringDamper(markerNumbers=[m0, m1], stiffness=np.zeros((6, 6)),
                                                                      damping=np.zeros((6, 6)), springForceTorqueUserFunction=pad_law))
        contacts[c.label] = (lock, normal)
    ch = spec.chamber
    at = np.array(spec.rigid[ch.a].com) if ch.a in spec.rigid else np.array(spec.endpoint_position(ch.a))
    F = ch.force * np.asarray(ch.direction)
    loads = (mbs.AddLoad(ii.LoadForceVector(markerNumber=mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=bodies[ch.a], localPosition=at - ref[ch.a])),
                                            loadVector=[0.0, 0.0, 0.0])),
             mbs.AddLoad(ii.LoadForceVector(markerNumber=mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=bodies[ch.b], localPosition=at - ref[ch.b])),
                                            loadVector=[0.0, 0.0, 0.0])))
    mbs.Assemble()
    S_rows, channels = _sensor_rows(spec, mbs, nodes, modal_nodes, cb, ref)
    return ExudynRig(spec, SC, mbs, nodes, bodies, modal_nodes, cb, joints, bushings, contacts, pad_laws, wire, wire_length, springs,
                     loads, F, drive, S_rows, channels)


def _sensor_rows(spec, mbs, nodes, modal_nodes, cb, ref):
    """(n_channels, n_ode2): small-motion sensor displacement u(p) = u + theta x (p - x_ref) per channel."""
    n = mbs.systemData.ODE2Size()
    rows, channels = [], []
    for s in spec.sensors.values():
        P = np.zeros((3, n))
        p = np.asarray(s.at)
        if s.body in spec.rigid:
            i = mbs.GetNodeODE2Index(nodes[s.body])
            P[:, i:i + 3] = np.eye(3)
            P[:, i + 3:i + 6] = -skew(p - ref[s.body])
        else:
            body, node = s.body.split(".", 1)
            red = cb[body]
            cols = []
            for nd in red.interface:
                i = mbs.GetNodeODE2Index(nodes[f"{body}.{nd}"])
                cols += list(range(i, i + 6))
            if red.n_modes:
                i = mbs.GetNodeODE2Index(modal_nodes[body])
                cols += list(range(i, i + red.n_modes))
            r = red.node_rows(node)
            x = red.fe.coords[red.fe.node_names.index(node)]
            P[:, cols] = r[:3] - skew(p - x) @ r[3:]
        rows += [np.asarray(ax) @ P for ax in s.axes]
        channels += [f"{s.name}.{a}" for a in ("x", "y", "z")]
    return np.vstack(rows), tuple(channels)
