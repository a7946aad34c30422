"""A driven stick-slip run of the exudyn build of the rig (issue 3 item 7, second half).

Set-up, from the static state of :func:`model.rig.crosscheck.modes.solve_static` (chamber force on,
wire tension ``spec.wire.preload``, pads stuck):

- the drive: JOINT_30's slider moves at ``drive.speed`` (a velocity-level ``ObjectConnectorCoordinate``
  on its axial coordinate), pulling the wire (``ObjectConnectorSpringDamper``, k = 2.02e5/L,
  c = 25.08/sqrt(L), at its static length and tension);
- each pad: radially free (``radial="free"``, the project simulation's default) or locked
  (``ObjectJointGeneric`` on the contact frame's radial axis, against the non-spinning side of the hub
  bearing, not a disc material point that orbits as the disc turns); the
  circumferential direction (global z at both pads) gets exudyn's bristle friction
  ``ObjectConnectorCoordinateSpringDamperExt`` between two massless-in-effect points (1 g
  ``ObjectMassPoint`` held by ``ObjectJointSpherical``) at the contact point, one on the disc and
  one on the pad, so that the friction acts on the exact circumferential slip of the contact point;
- friction parameters from eq. (5.2) with the pad's static normal force N: sliding ``mu_d N``,
  static excess ``(mu_s - mu_d) N`` decaying exponentially with the slip speed at
  ``v_exp = (v_s + v_d)/2`` (the ADAMS cubic step from mu_s at v_s to mu_d at v_d has the same
  integral of the excess over the slip speed, 0.5 (v_d - v_s) + v_s), bristle stiffness
  ``bristle_stiffness`` in stick. exudyn's clamp force is a fixed parameter: the friction does not
  follow the normal force's small variation during the run. Bristle stiffness and damping default to
  the rig's pad stick springs (``contact_law.tangential_stiffness`` / ``tangential_damping``: the
  same elasto-plastic stick as the project's switch-law simulation), 1e8 N/m with a rigid lock;
- the pad normal contact: eq. (5.1) replaced by its tangent at the static penetration with the
  static force as preload (the normal force changes by a few % at most; a Python user function in
  every Newton step would cost more than the whole rest of the model).

The bristle stiffness matters more than one would think: the two pads sit in a stiff, statically
indeterminate loop (disc - hub - knuckle - guide pins - caliper - pads), so their share of the wire
load depends on the tangential stiffness at the pads. The project's linear stick model with springs
k_b at the pads gives the inner pad 1.66 / 2.16 / 2.49 / 2.65 N per N of wire for k_b = 1e8 / 3e8 /
1e9 / 1e10 N/m (2.67 rigid), and the time of its first micro-slip from a 200 N start 0.175 / 0.134 /
0.116 / 0.109 s: exudyn's runs give 0.176 / 0.132 / 0.116 s, the project's event-driven switch-law
run 0.105 s. But stiffer bristles do not survive the gross slips: with 1e9 N/m at 2.5e-4 s the
pad friction overshoots to 5 x mu_s N after the first gross slip (``friction_overshoot``; 1e9 and
1e10 N/m at 5e-4 s stop with a solver error), while 1e8 N/m at 5e-4 s stays within mu_s N with the
"adams" law. Hence the default 1e8 N/m, 5e-4 s: clean switching, at the price of a pad load split
shifted towards the outer pad (inner 1.66 instead of 2.67 N per N of wire before slip). That was
with a rigid lock in the statics; the rig file now has pad stick springs of 1.14e7 N/m, which the
statics (``ObjectConnectorRigidBodySpringDamper``) and the bristles share, so there is no mismatch.

The stick-slip frequency is measured on the wire tension with
:func:`signals.stickslip.analyze_force`, as for the rig's rod force (Fig. 4.1).
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from core.errors import EvaluationFailure, InputError
from model.rig.crosscheck.build import ExudynRig, _exudyn
from model.rig.crosscheck.modes import ExudynStatic, _set_static


@dataclass(frozen=True, eq=False)
class ExudynDrivenRun:
    """Driven run. t (n,) s; wire_tension (n,) N; friction_force (n, n_contacts) N (bristle connector
    force); slip_velocity (n, n_contacts) m/s (disc point minus pad point, circumferential);
    disc_angular_velocity, caliper_angular_velocity (n, 3) rad/s global; stick_slip
    (:class:`signals.stickslip.StickSlipResult` of the wire tension); wall_time_s; step_s."""
    t: np.ndarray
    wire_tension: np.ndarray
    friction_force: np.ndarray
    slip_velocity: np.ndarray
    disc_angular_velocity: np.ndarray
    caliper_angular_velocity: np.ndarray
    stick_slip: object
    wall_time_s: float
    step_s: float
    contacts: tuple[str, ...]
    friction_overshoot: float   # max |friction force| / (mu_s N) over the run; > 1 is a numerical artefact


LAWS = ("adams", "switch")
RADIAL = ("free", "lock")


def simulate_driven(rig: ExudynRig, static: ExudynStatic, duration: float = 2.0, step: float = 5e-4,
                    law: str = "adams", radial: str = "free", bristle_stiffness: float | None = None,
                    bristle_damping: float | None = None, spectral_radius: float = 0.8) -> ExudynDrivenRun:
    """Drive the stuck static rig at ``spec.drive.speed`` for ``duration`` s (implicit generalized-alpha,
    fixed ``step`` s); ``bristle_stiffness`` N/m and ``bristle_damping`` N*s/m of the stick state.

    ``law``: ``"adams"`` (eq. 5.2 as the exponential decay described in the module docstring) or
    ``"switch"`` (Coulomb: mu_s N in stick, mu_d N in slip; decay velocity 1e-9 m/s), the project's
    :class:`~model.friction.SwitchLaw` with ``mu_k = mu_d``, ``delta = 0``. ``radial``: ``"free"`` (no
    radial force at the pads, as the project's simulation by default) or ``"lock"`` (radial stick).

    Modifies ``rig.mbs`` (adds the friction items; the system is not usable for the modal functions
    afterwards: build a new one).
    """
    exu, ii = _exudyn()
    from signals.stickslip import analyze_force

    if law not in LAWS or radial not in RADIAL:
        raise InputError("exudyn driven run", f"law must be one of {LAWS}, radial one of {RADIAL}", (law, radial),
                         "choose from those")
    spec, mbs = rig.spec, rig.mbs
    cl = spec.contact_law
    if bristle_stiffness is None:   # the rig's own pad stick springs, else the historical 1e8 N/m
        bristle_stiffness = cl.tangential_stiffness if cl.compliant_stick else 1e8
    if bristle_damping is None:
        bristle_damping = cl.tangential_damping if cl.compliant_stick else 1e4
    _set_static(rig, static)
    fr = spec.friction
    v_exp = 0.5 * (fr.v_s + fr.v_d) if law == "adams" else 1e-9
    new_points = []                      # (node, displacement at the static state)
    # static circumferential force on each pad (lock reaction, contact frame x), before the system changes
    lock_force = {c.label: float(mbs.GetObjectOutput(rig.contacts[c.label][0], exu.OutputVariableType.ForceLocal)[0])
                  for c in spec.contacts.values()}
    u_static = {(c.label, b): _static_point_displacement(rig, b, np.asarray(c.at))
                for c in spec.contacts.values() for b in (c.disc, c.pad)}   # before the system changes
    friction, slip_sensors = [], []
    for c in spec.contacts.values():
        lock, normal = rig.contacts[c.label]
        p = np.asarray(c.at)
        pts = []
        for body in (c.disc, c.pad):
            m_body = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=rig.bodies[body], localPosition=list(p - np.asarray(spec.rigid[body].com))))
            u = u_static[(c.label, body)]
            node = mbs.AddNode(ii.NodePoint(referenceCoordinates=list(p), initialCoordinates=list(u)))
            mbs.AddObject(ii.ObjectMassPoint(mass=1e-3, nodeNumber=node))
            mbs.AddObject(ii.ObjectJointSpherical(markerNumbers=[m_body, mbs.AddMarker(ii.MarkerNodePosition(nodeNumber=node))]))
            new_points.append((node, u))
            pts.append(node)
        circ = int(np.argmax(np.abs(np.cross(np.asarray(c.normal), p - _axle_point(spec)))))
        # radial lock against the non-spinning side of the hub bearing (a disc material point would
        # drag the pad around the axle as the disc turns); the axisymmetric disc has the same radius there
        e_rad, e_n = _radial_normal(spec, c)
        frame_x = np.cross(e_rad, e_n)                    # the contact frame of exudyn_build
        R = np.column_stack([frame_x, e_rad, e_n])
        mbs.SetObjectParameter(lock, "activeConnector", False)
        if radial == "lock":
            hub = _hub_side(spec)
            m_pad = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=rig.bodies[c.pad], localHT=exu.HT(
                rotation=R, translation=list(p - np.asarray(spec.rigid[c.pad].com)))))
            m_hub = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=rig.bodies[hub], localHT=exu.HT(
                rotation=R, translation=list(p - _reference_position(rig, hub)))))
            mbs.AddObject(ii.ObjectJointGeneric(markerNumbers=[m_pad, m_hub], constrainedAxes=[0, 1, 0, 0, 0, 0]))
        # pad normal: tangent of eq. (5.1) at the static penetration, the static force as preload
        d0 = static.penetration[c.label]
        kn, cn = rig.pad_laws[c.label].tangent(d0)
        N0 = static.normal_force[c.label]
        mbs.SetObjectParameter(normal, "springForceTorqueUserFunction", 0)
        mbs.SetObjectParameter(normal, "stiffness", np.diag([0.0, 0.0, kn, 0.0, 0.0, 0.0]))
        mbs.SetObjectParameter(normal, "damping", np.diag([0.0, 0.0, cn, 0.0, 0.0, 0.0]))
        mbs.SetObjectParameter(normal, "offset", [0.0, 0.0, -d0 + N0 / kn, 0.0, 0.0, 0.0])
        # the bristle starts stuck and loaded with the lock's static force: last sticking position
        # x_lsp = q0 - f0/k, f0 = -(lock ForceLocal x) * (frame
        # x . e_circ). The sign is exudyn's reaction convention, measured: with it the friction forces
        # of the first steps equal the static lock forces (tests/model/rig/test_exudyn_crosscheck.py)
        # With stick springs in the statics the two points are apart by the springs' static stretch
        # q0 = (disc - pad) point displacement, so x_lsp = q0 - f0/k (q0 = 0 for the rigid lock).
        # ForceLocal of the joint is its reaction, of the stick spring its spring force: opposite signs
        f0 = (1.0 if spec.contact_law.compliant_stick else -1.0) * lock_force[c.label] * frame_x[circ]
        q0 = float(u_static[(c.label, c.disc)][circ] - u_static[(c.label, c.pad)][circ])
        data = mbs.AddNode(ii.NodeGenericData(initialCoordinates=[0.0, q0 - f0 / bristle_stiffness, 0.0], numberOfDataCoordinates=3))
        f = mbs.AddObject(ii.ObjectConnectorCoordinateSpringDamperExt(
            markerNumbers=[mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=pts[1], coordinate=circ)),
                           mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=pts[0], coordinate=circ))],
            nodeNumber=data, dynamicFrictionForce=fr.mu_d * N0, staticFrictionOffsetForce=(fr.mu_s - fr.mu_d) * N0,
            exponentialDecayStatic=v_exp, stickingStiffness=bristle_stiffness, stickingDamping=bristle_damping,
            frictionProportionalZone=0.0))
        friction.append(f)
        slip_sensors.append([mbs.AddSensor(ii.SensorNode(nodeNumber=n, storeInternal=True, writeToFile=False,
                                                         outputVariableType=exu.OutputVariableType.Velocity)) for n in pts] + [circ])
    dj = spec.joints[spec.drive.joint]
    axis = np.asarray(dj.axis)
    k_ax = int(np.argmax(np.abs(axis)))
    mbs.SetObjectParameter(rig.drive, "velocityLevel", True)
    mbs.SetObjectParameter(rig.drive, "offset", float(axis[k_ax] * spec.drive.speed))
    s_wire = mbs.AddSensor(ii.SensorObject(objectNumber=rig.wire, storeInternal=True, writeToFile=False,
                                           outputVariableType=exu.OutputVariableType.Force))
    s_fric = [mbs.AddSensor(ii.SensorObject(objectNumber=f, storeInternal=True, writeToFile=False,
                                            outputVariableType=exu.OutputVariableType.Force)) for f in friction]
    s_disc = mbs.AddSensor(ii.SensorNode(nodeNumber=rig.nodes[spec.contacts[next(iter(spec.contacts))].disc], storeInternal=True,
                                         writeToFile=False, outputVariableType=exu.OutputVariableType.AngularVelocity))
    s_cal = mbs.AddSensor(ii.SensorNode(nodeNumber=rig.nodes["caliper"] if "caliper" in rig.nodes else rig.nodes[spec.chamber.b],
                                        storeInternal=True, writeToFile=False, outputVariableType=exu.OutputVariableType.AngularVelocity))
    mbs.Assemble()
    q = np.array(mbs.systemData.GetODE2Coordinates(configuration=exu.ConfigurationType.Initial))
    q[:len(static.q)] = static.q
    for node, u in new_points:
        i = mbs.GetNodeODE2Index(node)
        q[i:i + 3] = u
    mbs.systemData.SetODE2Coordinates(list(q), configuration=exu.ConfigurationType.Initial)
    s = exu.SimulationSettings()
    s.solution.file.write = False
    s.solution.sensors.writePeriod = step
    s.timeIntegration.endTime = duration
    s.timeIntegration.numberOfSteps = int(round(duration / step))
    s.timeIntegration.generalizedAlpha.spectralRadius = spectral_radius
    s.timeIntegration.newton.useModifiedNewton = False
    s.timeIntegration.verboseMode = 0
    s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    t0 = time.perf_counter()
    try:
        ok = mbs.SolveDynamic(s, solverType=exu.DynamicSolverType.GeneralizedAlpha)
    except exu.SolverError:
        ok = False
    wall = time.perf_counter() - t0
    if not ok:
        raise EvaluationFailure(f"exudyn driven run: SolveDynamic failed (step {step} s)")
    wire = mbs.GetSensorStoredData(s_wire)
    t = wire[:, 0]
    tension = np.linalg.norm(wire[:, 1:4], axis=1)
    ff = np.column_stack([mbs.GetSensorStoredData(k)[:, 1] for k in s_fric])
    slip = np.column_stack([mbs.GetSensorStoredData(a)[:, 1 + ax] - mbs.GetSensorStoredData(b)[:, 1 + ax]
                            for a, b, ax in slip_sensors])
    disc_w = mbs.GetSensorStoredData(s_disc)[:, 1:4]
    cal_w = mbs.GetSensorStoredData(s_cal)[:, 1:4]
    result = analyze_force(t, tension)
    capacity = np.array([fr.mu_s * static.normal_force[c] for c in rig.contacts])
    overshoot = float(np.max(np.abs(ff) / capacity))
    if overshoot > 1.05:
        warnings.warn(f"exudyn driven run: a pad friction force reached {overshoot:.2f} x mu_s N (bristle stiffness "
                      f"{bristle_stiffness:.0e} N/m, step {step} s); the stick/slip switching is not resolved, so the "
                      "stick-slip numbers of this run are unreliable: use a softer bristle or a smaller step", stacklevel=2)
    return ExudynDrivenRun(t, tension, ff, slip, disc_w, cal_w, result, wall, step, tuple(rig.contacts), overshoot)


def _radial_normal(spec, c) -> tuple[np.ndarray, np.ndarray]:
    rad = np.asarray(c.at) - _axle_point(spec)
    rad -= _axle_dir(spec) * (rad @ _axle_dir(spec))
    return rad / np.linalg.norm(rad), np.asarray(c.normal)


def _hub_side(spec) -> str:
    """The endpoint of the hub bearing (revolute joint) that does not spin with the disc."""
    discs = {c.disc for c in spec.contacts.values()}
    rev = next(j for j in spec.joints.values() if j.type == "revolute" and {j.a, j.b} & discs)
    return rev.a if rev.b in discs else rev.b


def _reference_position(rig: ExudynRig, endpoint: str) -> np.ndarray:
    if endpoint in rig.spec.rigid:
        return np.asarray(rig.spec.rigid[endpoint].com)
    body, node = endpoint.split(".", 1)
    cb = rig.cb[body]
    return cb.fe.coords[cb.fe.node_names.index(node)]


def _axle_dir(spec) -> np.ndarray:
    discs = {c.disc for c in spec.contacts.values()}
    return np.asarray(next(j for j in spec.joints.values() if j.type == "revolute" and {j.a, j.b} & discs).axis)


def _axle_point(spec) -> np.ndarray:
    discs = {c.disc for c in spec.contacts.values()}
    rev = next(j for j in spec.joints.values() if j.type == "revolute" and {j.a, j.b} & discs)
    return np.asarray(rev.at)


def _static_point_displacement(rig: ExudynRig, body: str, p: np.ndarray) -> np.ndarray:
    """Displacement (3,) m of the point ``p`` of rigid ``body`` in the current (static) state."""
    exu, _ = _exudyn()
    com = np.asarray(rig.spec.rigid[body].com)
    pos = rig.mbs.GetObjectOutputBody(rig.bodies[body], exu.OutputVariableType.Position, localPosition=list(p - com))
    return np.asarray(pos) - p
