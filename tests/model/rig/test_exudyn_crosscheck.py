"""Cross-check of the project's rig assembly against the same rig spec built in exudyn 1.13 (issue 3 item 7).

The two assemblies share only the rig description and the flexible bodies' Craig-Bampton M, K; the
constraints (exudyn's generic joints vs the project's null space), bushing frames, rigid-body
inertia (exudyn keeps every rigid body separate, the project merges fixed ones), contact law and
static equilibrium are independent implementations.
"""
import numpy as np
import pytest

pytest.importorskip("exudyn")

from model.rig.compile import compile_rig                         # noqa: E402
from model.rig.crosscheck.build import build_exudyn_rig             # noqa: E402
from model.rig.crosscheck.modes import (constraint_geometric_stiffness, _projected_eig, _settings,  # noqa: E402
                                    exudyn_modes, pair_modes, solve_static)
from model.rig.modes import modes                                # noqa: E402

F_MAX_HZ = 200.0     # issue 3 item 7: "stick-state mode frequencies below 200 Hz"


@pytest.fixture(scope="module")
def exu_calibrated(spec_calibrated):
    rig = build_exudyn_rig(spec_calibrated)
    return rig, solve_static(rig)


def _paired(model, rig, static, linearization):
    proj = modes(model, "stick", f_max_hz=F_MAX_HZ)
    # a little headroom so that a mode just below 200 Hz in one model is not lost in the other
    exu = exudyn_modes(rig, static, linearization, f_max_hz=1.05 * F_MAX_HZ)
    return proj, pair_modes(proj, exu)


def test_exudyn_static_equilibrium_is_the_clamp_closed_form(exu_calibrated, model_calibrated, spec_calibrated):
    rig, st = exu_calibrated
    law, F = spec_calibrated.contact_law, spec_calibrated.chamber.force
    delta = (F / law.k) ** (1 / law.exponent)          # eq. (5.1): the whole 2200 N crosses each pad
    for label in rig.contacts:
        # 1e-4: the pads also carry a tiny share of the corner's twist (measured 2199.98 N of 2200 N)
        assert st.normal_force[label] == pytest.approx(F, rel=1e-4)
        assert st.penetration[label] == pytest.approx(delta, rel=1e-4)
    # the project's Newton on its linear structure finds the same penetration (both 0.14832 mm)
    for c in model_calibrated.contacts:
        assert st.penetration[c.name] == pytest.approx(c.penetration, rel=1e-4)
    assert st.wire_tension == pytest.approx(spec_calibrated.wire.preload, rel=1e-9)   # preload applied as a force


@pytest.mark.parametrize("bushings", ["thesis-calibrated", "nominal"])
def test_small_motion_stick_modes_agree_with_the_project(bushings, model_calibrated, model_nominal, exu_calibrated,
                                                         spec_nominal):
    if bushings == "nominal":
        model = model_nominal
        rig = build_exudyn_rig(spec_nominal)
        st = solve_static(rig)
    else:
        model, (rig, st) = model_calibrated, exu_calibrated
    proj, p = _paired(model, rig, st, "small_motion")
    assert p.n_project >= 8                              # the comparison covers a real spectrum (10 modes measured)
    assert p.n_exudyn >= p.n_project
    # issue 3 item 7: within 1 % (measured: < 1e-6 for every mode of both bushing sets)
    assert np.max(np.abs(p.relative_difference)) < 0.01
    # same modes, not just the same numbers: the paired shapes at the 27 sensor channels match
    assert np.all(p.mac > 0.99)
    assert np.array_equal(p.best_mac_index, np.arange(len(p.mac)))
    # damping ratios, which depend on every damper (bushings, beta*K, suspension, pad c_max)
    np.testing.assert_allclose(p.damping_exudyn, p.damping_project, rtol=1e-3)


def test_preloaded_tangent_moves_only_the_heavily_damped_modes_beyond_1_percent(exu_calibrated, model_calibrated):
    """exudyn's own tangent at its nonlinear static state, plus the joint reaction geometric stiffness.

    Measured (thesis-calibrated): modes 3-10 (zeta < 0.03) within 1 % of the small-motion model
    (A +0.15 %, B +0.95 %, of which +0.36 % is the joint reaction term); modes 1-2 (zeta 0.17 and
    0.67, 71 % / 21 % of their kinetic energy in the damper fork swinging sideways on bushing B5)
    -3.4 % / +2.2 %. Cause (model/rig/crosscheck/modes.py): the wire preload moves the fork top 1.08 mm
    sideways, tilting the strut line by 2.9 mrad; the sideways swing sees the 11.2 N*s/mm strut
    damper and 63.8 N/mm spring only through the line's lateral component (0.117 -> 0.114, its
    square -5 %). The tilt alone gives -2.0 % / +2.0 %, the strut's 45 N static force (F/L across
    the line) most of the rest.
    """
    rig, st = exu_calibrated
    proj, p = _paired(model_calibrated, rig, st, "static+joints")
    light = p.damping_project < 0.1
    assert light.sum() >= 6
    assert np.max(np.abs(p.relative_difference[light])) < 0.01
    assert np.all(p.mac > 0.99)
    # the heavily damped pair moves, but stays within the 5 % a preload of this size explains
    assert np.max(np.abs(p.relative_difference[~light])) < 0.05


def test_joint_geometric_stiffness_restores_the_pendulum_frequency():
    """A rigid pendulum on a spherical joint under gravity: exudyn's tangent misses m*g*l (exudyn-facts.md)."""
    import exudyn as exu
    from exudyn import itemInterface as ii

    m, l, J, ks, g = 2.0, 0.4, 0.01, 0.5, 9.81       # kg, m, kg*m^2, N*m/rad (a weak spring keeps statics regular), m/s^2
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(ii.ObjectGround())
    node = mbs.AddNode(ii.NodeRigidBodyRxyz(referenceCoordinates=[0, 0, -l, 0, 0, 0]))
    body = mbs.AddObject(ii.ObjectRigidBody(mass=m, inertia=[J, J, J, 0, 0, 0], nodeNumber=node))
    m0 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localHT=exu.HT(rotation=np.eye(3), translation=[0, 0, 0])))
    m1 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=body, localHT=exu.HT(rotation=np.eye(3), translation=[0, 0, l])))
    mbs.AddObject(ii.ObjectJointGeneric(markerNumbers=[m0, m1], constrainedAxes=[1, 1, 1, 0, 0, 0]))
    mbs.AddObject(ii.ObjectConnectorRigidBodySpringDamper(markerNumbers=[m0, m1], stiffness=np.diag([0, 0, 0, ks, ks, ks]),
                                                          damping=np.zeros((6, 6))))
    mbs.AddLoad(ii.LoadMassProportional(markerNumber=mbs.AddMarker(ii.MarkerBodyMass(bodyNumber=body)), loadVector=[0, 0, -g]))
    mbs.Assemble()
    s = _settings()
    mbs.SolveStatic(s)
    q, lam = np.array(mbs.systemData.GetODE2Coordinates()), np.array(mbs.systemData.GetAECoordinates())
    M, K, D, C = mbs.ComputeLinearizedSystem(simulationSettings=s, returnConstraintJacobian=True)

    def swing_hz(KK):
        ev, _ = _projected_eig(M, KK, D, C)
        return np.sort(np.abs(ev))[0] / (2 * np.pi)

    # closed form of a compound pendulum with a torsional spring: w^2 = (m g l + ks) / (J + m l^2)
    expected = np.sqrt((m * g * l + ks) / (J + m * l * l)) / (2 * np.pi)
    spring_only = np.sqrt(ks / (J + m * l * l)) / (2 * np.pi)
    assert swing_hz(K) == pytest.approx(spring_only, rel=1e-6)          # the documented exudyn gap
    # central differences with h = 1e-7 rad: truncation ~1e-14, round-off ~1e-9 relative
    assert swing_hz(K + constraint_geometric_stiffness(mbs, q, lam)) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("pads", ["rigid lock, bristle 1e8 N/m", "the rig file's stick springs"])
def test_driven_run_start_matches_the_project_linear_model(spec_calibrated, pads):
    """Start of a driven run from a 200 N static preload, checked against the project's linear stick model:

    (a) the bristles start loaded with the static lock forces (no transient); (b) while stuck, the
    wire tension rises at v (1/k_w + 1/K_s)^-1, K_s = the stuck rig's stiffness along the wire
    (project: preload / static wire-point displacement); (c) the inner pad, which carries most of
    the wire load, first slips when its force reaches mu_s N; with the bristle stiffness k_b at the
    pads the project's stick model (free-state K + k_b w w^T per pad, wire force-controlled) gives
    its share dF/dT, hence the time (mu_s N - F_0) / (dF/dT * dT/dt).
    """
    import exudyn as exu

    from model.rig.crosscheck.drive import simulate_driven
    from model.rig.spec.params import with_values

    if pads.startswith("rigid"):
        # N/m: soft enough for 5e-4 s steps; the share depends on it (model/rig/crosscheck/drive.py)
        k_b, c_b, base = 1e8, 1e4, with_values(spec_calibrated, {"contact_law.tangential_stiffness": "rigid"})
        duration = 0.22
    else:   # the exudyn statics and bristles use the rig file's pad springs (1.14e7 N/m, 250 N*s/m)
        base = spec_calibrated
        k_b, c_b = base.contact_law.tangential_stiffness, base.contact_law.tangential_damping
        duration = 1.1   # the inner pad carries 0.86 N per N of wire: first slip near 870 N, ~0.9 s
    spec = with_values(base, {"wire.preload": "200 N"})
    rig = build_exudyn_rig(spec)
    st = solve_static(rig)
    lock_forces = np.array([rig.mbs.GetObjectOutput(lock, exu.OutputVariableType.ForceLocal)[0] for lock, _ in rig.contacts.values()])
    run = simulate_driven(rig, st, duration=duration, step=5e-4, law="switch", bristle_stiffness=k_b, bristle_damping=c_b)
    # (a) 2 %: bristle settling in the first steps
    np.testing.assert_allclose(np.abs(run.friction_force[1]), np.abs(lock_forces), rtol=0.02)
    # (b) least squares over the first 0.1 s (3 periods of the 30 Hz mode A the drive start excites)
    m = compile_rig(base)
    early = run.t <= 0.1
    assert np.max(np.abs(run.slip_velocity[early])) < 3e-4       # stuck (measured 8.7e-5 m/s: bristle vibration)
    rate = np.polyfit(run.t[early], run.wire_tension[early], 1)[0]
    K_s = spec_calibrated.wire.preload / (m.drive.g @ m.static.z)
    expected_rate = spec.drive.speed / (1 / spec.wire.k + 1 / K_s)
    assert rate == pytest.approx(expected_rate, rel=0.03)        # measured 730.1 vs 736.4 N/s; 3 %: ringing of mode A
    # (c) first slip of the inner pad
    K = m.free.K - m.drive.k * np.outer(m.drive.g, m.drive.g)
    for c in m.contacts:
        K = K + k_b * np.outer(c.w, c.w)
    share = abs(k_b * (m.contacts[0].w @ np.linalg.solve(K, m.drive.g)))      # inner pad, N per N of wire
    labels = list(rig.contacts)
    inner = labels.index(m.contacts[0].name)
    capacity = spec.friction.mu_s * st.normal_force[labels[inner]]
    t_expected = (capacity - abs(lock_forces[inner])) / (share * expected_rate)
    slipping = np.abs(run.slip_velocity[:, inner]) > 1e-3
    assert slipping.any()
    t_first = run.t[np.argmax(slipping)]
    # measured 0.1760 s vs 0.1746 s (+0.8 %); 3 %: ringing of mode A in the pad force, 0.5 ms output grid
    assert t_first == pytest.approx(t_expected, rel=0.03), (t_first, t_expected)


@pytest.mark.slow
def test_driven_stick_slip_frequency_agrees_with_the_project(spec_calibrated):
    """Issue 3 item 7: one driven run, stick-slip frequency within 3 % of the project's simulation.

    The same physics in both: switch law (mu_s 0.34 / mu_d 0.26), pads sticking through the rig
    file's stick springs (project: elasto-plastic stick in model/rig/sim/switch.py, exact events;
    exudyn: the bristle of ObjectConnectorCoordinateSpringDamperExt with the same k_t, c_t, fixed
    2.5e-4 s steps), radial pad direction free, 3 s from a 600 N static state (both pads below
    mu_s N at the start). The run uses the stiff knuckle (stiffness scale 2.717 = 10x the anchor
    fit) of tests/model/rig/test_simulate.py: both pads stick and slip together, five regular
    cycles. Measured (session 2): rod-force peaks at 0.501 / 0.9285 / 1.3825 / 1.8355 / 2.2905 /
    2.7215 s (project) and 0.5015 / 0.9287 / 1.3825 / 1.8353 / 2.2895 / 2.7207 s (exudyn, 2.5e-4
    s); with 5e-4 s steps exudyn leaves the project's cycle sequence after three cycles (its
    switching is resolved to the step only), with 1.25e-4 s it follows longer. Later cycles come in
    two variants (periods 0.43 / 0.454 s) and the sequence of variants is sensitive to anything,
    so longer runs are not compared; with the fitted knuckle the pads slip apart in an irregular
    regime where not even one code is converged to 5 % (docs/rig_simulation.md).
    """
    from signals.stickslip import analyze_force
    from model.friction import SwitchLaw
    from model.rig.crosscheck.drive import simulate_driven
    from model.rig.spec.params import with_values
    from model.rig.sim.simulate import simulate_rig

    spec = with_values(spec_calibrated, {"flex.knuckle.stiffness_scale": 2.717, "wire.preload": "600 N"})
    fr = spec.friction
    proj = simulate_rig(compile_rig(spec), 3.0, SwitchLaw(mu_s=fr.mu_s, mu_k=fr.mu_d), sample_rate=4000.0)
    f_proj = analyze_force(proj.t, proj.wire_tension)
    rig = build_exudyn_rig(spec)
    exu_run = simulate_driven(rig, solve_static(rig), duration=3.0, step=2.5e-4, law="switch")
    f_exu = exu_run.stick_slip
    assert f_proj.has_stick_slip and f_exu.has_stick_slip, (f_proj.reason, f_exu.reason)
    assert f_proj.n_cycles >= 4 and f_exu.n_cycles >= 4
    assert exu_run.friction_overshoot < 1.05              # exudyn's switching resolved (no bristle overshoot)
    # measured: project 2.2311 Hz, exudyn 2.2321 Hz (+0.05 %) over 4 cycles; 3 %: issue 3 item 7
    assert f_exu.frequency_hz == pytest.approx(f_proj.frequency_hz, rel=0.03)
    # same saw-tooth: force drop per slip, measured 491.5 vs 491.1 N; 3 %: exudyn's clamp force is fixed
    # at the static N (the project's follows the pad's normal motion), its switching is per step
    assert f_exu.force_drop == pytest.approx(f_proj.force_drop, rel=0.03)
