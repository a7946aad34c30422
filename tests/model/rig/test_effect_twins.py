"""The higher-fidelity twins: bookkeeping, limits that reproduce the base rig or a library candidate,
and the analysis paths each one reaches (as the library's, :mod:`tests.model.rig.test_effect_paths`)."""
import numpy as np
import pytest
import scipy.linalg as sla

from core.errors import InputError
from model.friction.shaped import StribeckStepLaw
from model.rig.compile import compile_rig
from model.rig.compile.statics import breakaway_wire_force
from model.rig.effects import CATEGORIES, EFFECTS, AddedMass, PadCompliance
from model.rig.effects.twins import (TWIN_ANSWERS, TWINS, BallJointCompliance, BearingBody, BushingLossFactor,
                                     DriveCompliance, GuidePinCompliance, PadLayer, Resonator, RigFrame, SealDrag,
                                     SectionScale, StribeckFriction, build_twin, default_twins, twin_spec)
from model.rig.friction import rig_friction_law
from model.rig.spec.params import with_values
from tests.model.rig.test_effect_paths import ANALYSIS_PATHS, CHANGED, UNCHANGED, _mode_change, _paths, _relative


def _undamped(state):
    return np.sqrt(np.abs(sla.eigh(0.5 * (state.K + state.K.T), state.M, eigvals_only=True))) / (2 * np.pi)


def test_registry_answers_and_defaults(spec_calibrated):
    assert not set(TWINS) & set(EFFECTS)                  # hidden truths, never candidates
    for cls in TWINS.values():
        assert cls.answer in TWIN_ANSWERS and set(cls.reaches) <= set(ANALYSIS_PATHS)
        assert (cls.category in CATEGORIES) == (cls.answer != "outside"), cls.kind
    twins = default_twins(spec_calibrated)
    assert sorted(t.kind for t in twins) == sorted(TWINS)
    # guide pins, drive, ball joints, resonator (the loss factor's answer is the library's structural_damping)
    assert sum(t.answer == "outside" for t in twins) == 4
    assert twins[0].describe()["answer"] == "added_mass"
    with pytest.raises(InputError) as err:
        build_twin("ghost", "x")
    assert str(err.value).startswith("twin 'x': kind must be one of ['ball_joint_compliance', 'bearing_body', ")


def test_twin_spec_is_the_spec_copy_and_refuses_hook_twins(spec_calibrated):
    t = DriveCompliance("drive_compliance", 2e6)
    spec = twin_spec(spec_calibrated, t)
    np.testing.assert_array_equal(compile_rig(spec).stick.K, compile_rig(spec_calibrated, effects=(t,)).stick.K)
    assert spec_calibrated.wire.stiffness_coefficient == pytest.approx(2.02e5)   # the base is untouched
    with pytest.raises(InputError) as err:
        twin_spec(spec_calibrated, StribeckFriction("stribeck", 2e-3, 0.05))
    assert str(err.value) == ("twin 'stribeck' (stribeck_friction): acts through a compile hook, not the spec, got "
                              "'stribeck_friction'; compile_rig(spec, effects=(twin,)) instead")


def test_bearing_body_is_a_ring_on_a_seat_and_its_stiff_thin_limit_the_point_mass(spec_calibrated):
    t = BearingBody("hub_bearing", "knuckle.hub", 1.2, 0.04, 2e8)
    spec = t.transform_spec(spec_calibrated)
    body = spec.rigid["hub_bearing"]
    assert body.mass == 1.2 and body.com == spec_calibrated.flex["knuckle"].node("hub")
    r2 = 1.2 * 0.04 ** 2   # thin ring about the axle (y): m r^2, about the diameters m r^2 / 2
    np.testing.assert_allclose(np.reshape(body.inertia, (3, 3)), np.diag([r2 / 2, r2, r2 / 2]), rtol=1e-15)
    assert spec.bushing_values("hub_bearing").k == (2e8,) * 3 + (2e8 * 0.04 ** 2,) * 3
    # a 1e12 N/m seat and a 0.1 mm ring: the point mass of the library at the node (modes below 150 Hz,
    # 1e-4: the seat is 2e4 x the stiffest bushing, the ring's inertia 1e-8 kg*m^2)
    thin = compile_rig(spec_calibrated, effects=(BearingBody("b", "knuckle.hub", 1.2, 1e-4, 1e12),))
    point = compile_rig(spec_calibrated, effects=(AddedMass("m", "knuckle.hub", 1.2),))
    assert _undamped(thin.stick)[:10] == pytest.approx(_undamped(point.stick)[:10], rel=1e-4)
    # the real ring (40 mm) adds rotary inertia the point mass lacks: the modes differ by more than 1e-4
    ring = compile_rig(spec_calibrated, effects=(t,))
    assert not _undamped(ring.stick)[:10] == pytest.approx(_undamped(point.stick)[:10], rel=1e-4)


def test_rig_frame_carries_every_ground_attachment_and_only_lowers_the_modes(spec_calibrated, model_calibrated):
    t = RigFrame("rig_frame", 40.0, 5e7, 2000.0)
    spec = t.transform_spec(spec_calibrated)
    for j in ("JOINT_9", "JOINT_13", "JOINT_14"):
        assert "ground" not in (spec.joints[j].a, spec.joints[j].b) and "rig_frame" in (spec.joints[j].a, spec.joints[j].b)
    assert (spec.bushings["B3"].b, spec.bushings["B4"].b, spec.springs["SPRING_1"].b) == ("rig_frame",) * 3
    assert spec.joints["JOINT_30"].a == "ground"          # the hydraulic cylinder stays on the table
    clamps = [n for n in spec.bushings if n.startswith("rig_frame_clamp")]
    assert len(clamps) == 4 and all(spec.bushings[n].b == "ground" for n in clamps)
    assert spec.rigid["rig_frame"].mass == 40.0
    # the base is this model with the frame held at zero: a constrained system's k-th frequency is
    # never below the free one's (Cauchy interlacing), and the stiff light limit is the base again
    ref = _undamped(model_calibrated.stick)
    assert np.all(_undamped(compile_rig(spec).stick)[:40] <= ref[:40] * (1 + 1e-9))
    stiff = compile_rig(spec_calibrated, effects=(RigFrame("f", 1.0, 1e11, 0.0),))
    assert _undamped(stiff.stick)[:10] == pytest.approx(ref[:10], rel=1e-3)


def test_stribeck_friction_on_every_path_but_the_switch_law(spec_calibrated, model_calibrated):
    t = StribeckFriction("stribeck", 2e-3, 0.05)
    f = spec_calibrated.friction
    truth = StribeckStepLaw(f.mu_s, f.mu_d, f.v_s, 2e-3, 0.05)
    m = compile_rig(spec_calibrated, effects=(t,))
    assert m.friction_law == truth and rig_friction_law(m.spec, "regularized", m.effects) == truth
    assert breakaway_wire_force(m) == breakaway_wire_force(model_calibrated)   # the peak is mu_s at v_s
    with pytest.raises(InputError) as err:
        rig_friction_law(m.spec, "switch", m.effects)
    assert str(err.value) == ("twin 'stribeck' (stribeck_friction): has no switch-law form, got 'switch'; simulate "
                              "this twin with the \"adams\" law")


def test_pad_layer_limits(spec_calibrated, model_calibrated):
    # (a) a stiff, light layer is the base rig with a 1 g point mass at each contact point
    stiff = compile_rig(spec_calibrated, effects=(PadLayer("l", 1e10, 0.0, 1e-3),))
    grams = tuple(AddedMass(f"m_{n}", c.pad, 1e-3, c.at) for n, c in spec_calibrated.contacts.items())
    point = compile_rig(spec_calibrated, effects=grams)
    assert _undamped(stiff.stick)[:10] == pytest.approx(_undamped(point.stick)[:10], rel=1e-4)
    # (b) on a rigidly locked rig the layer's shear spring is the library's pad stick spring: the same
    # static pad split (2e-3: the rigid lock's 1e10 N/m and the layer's 1e11 N/m normal in series)
    rigid = with_values(spec_calibrated, {"contact_law.tangential_stiffness": "rigid"})
    layer = compile_rig(rigid, effects=(PadLayer("l", 3e6, 0.0, 1e-3),))
    spring = compile_rig(rigid, effects=(PadCompliance("p", 3e6, 0.0),))
    np.testing.assert_allclose(layer.static.pad_tangential_force[:, 0], spring.static.pad_tangential_force[:, 0],
                               rtol=2e-3)
    assert [c.pad for c in layer.spec.contacts.values()] == ["l_inner", "l_outer"]


def test_bushing_loss_factor_is_hysteretic_damping_at_the_reference_frequency(spec_calibrated, model_calibrated):
    t = BushingLossFactor("rubber", 0.15, 40.0)
    spec = t.transform_spec(spec_calibrated)
    for n in spec_calibrated.bushings:
        k = np.array(spec_calibrated.bushing_values(n).k)
        np.testing.assert_allclose(spec.bushing_values(n).c, 0.15 * k / (2 * np.pi * 40.0), rtol=1e-15)
    m = compile_rig(spec)
    np.testing.assert_array_equal(m.stick.K, model_calibrated.stick.K)


def test_guide_pin_compliance_stiff_limit_is_the_cylindrical_joints(spec_calibrated, model_calibrated):
    t = GuidePinCompliance("pins", 2e7, 2e3)
    spec = t.transform_spec(spec_calibrated)
    assert "JOINT_23" not in spec.joints and spec.bushing_values("JOINT_23").k == (2e7, 2e7, 0.0, 2e3, 2e3, 0.0)
    frame = np.reshape(spec.bushings["JOINT_23"].frame, (3, 3))
    np.testing.assert_allclose(frame[:, 2], (0.0, 1.0, 0.0))   # local z = the pin axis, left free
    stiff = compile_rig(spec_calibrated, effects=(GuidePinCompliance("p", 1e11, 1e8),))
    assert _undamped(stiff.stick)[:10] == pytest.approx(_undamped(model_calibrated.stick)[:10], rel=1e-3)


def test_drive_compliance_is_a_series_spring(spec_calibrated, model_calibrated):
    m = compile_rig(spec_calibrated, effects=(DriveCompliance("d", 2e6),))
    k = model_calibrated.drive.k
    assert m.drive.k == pytest.approx(1.0 / (1.0 / k + 1.0 / 2e6), rel=1e-14)
    assert m.drive.preload == model_calibrated.drive.preload


def test_resonator_far_above_the_band_is_the_point_mass(spec_calibrated):
    """A 1.2 kg part on a seat tuned to 20 kHz: the point mass of the library at the node (modes below
    150 Hz to 2e-4: the seat's static deflection is (40/20000)^2 = 4e-6 of a 40 Hz mode's)."""
    stiff = compile_rig(spec_calibrated, effects=(Resonator("r", "knuckle.hub", 1.2, 2e4),))
    point = compile_rig(spec_calibrated, effects=(AddedMass("m", "knuckle.hub", 1.2),))
    a, b = _undamped(stiff.stick), _undamped(point.stick)
    # 1e-3: the part's own rotary inertia (a 20 mm sphere, 1.9e-4 kg*m^2) that the point mass lacks (4e-4 measured)
    assert a[(a > 1) & (a < 150)] == pytest.approx(b[(b > 1) & (b < 150)], rel=1e-3)
    soft = Resonator("r", "caliper", 0.3, 90.0).transform_spec(spec_calibrated)
    k = soft.bushing_values("r").k[0]
    assert np.sqrt(k / 0.3) / (2 * np.pi) == pytest.approx(90.0, rel=1e-12)   # its own mode, by construction


def test_ball_joint_compliance_stiff_limit_is_the_spherical_joints(spec_calibrated, model_calibrated):
    t = BallJointCompliance("bj", 5e7)
    spec = t.transform_spec(spec_calibrated)
    assert {"JOINT_11", "JOINT_12", "JOINT_17"} <= set(spec.bushings) and "JOINT_11" not in spec.joints
    assert spec.bushing_values("JOINT_11").k == (5e7,) * 3 + (0.0,) * 3     # rotations free, as the joint's
    stiff = compile_rig(spec_calibrated, effects=(BallJointCompliance("b", 1e11),))
    # 1e11 N/m is ~2000x the stiffest bushing: the joints' modes to 1e-3
    assert _undamped(stiff.stick)[:10] == pytest.approx(_undamped(model_calibrated.stick)[:10], rel=1e-3)


def test_section_scale_keeps_the_mass_and_scale_one_is_the_base(spec_calibrated, model_calibrated):
    members = (("hub", "pin_top"), ("hub", "pin_bot"))
    one = compile_rig(spec_calibrated, effects=(SectionScale("s", "knuckle", members, 1.0),))
    np.testing.assert_array_equal(one.stick.K, model_calibrated.stick.K)
    thin = SectionScale("s", "knuckle", members, 0.8).transform_spec(spec_calibrated)
    dims = {(m.a, m.b): dict(m.dims) for m in thin.flex["knuckle"].members}
    assert dims[("hub", "pin_top")]["b"] == pytest.approx(0.8 * 0.030) and dims[("hub", "s_top")]["b"] == 0.040
    assert thin.flex["knuckle"].mass == spec_calibrated.flex["knuckle"].mass
    with pytest.raises(InputError, match="members must be members of 'knuckle'"):
        SectionScale("s", "knuckle", (("hub", "moon"),), 0.8).check(spec_calibrated)


def test_seal_drag_grows_with_the_square_root_of_the_pressure(spec_calibrated):
    from calib.data.rig_sim import operating_overrides

    t = SealDrag("seal", 200.0)
    for p in (8e5, 2e5):
        spec = with_values(spec_calibrated, operating_overrides(spec_calibrated, p, 4e-3))
        # F = p A - drag sqrt(p / 8 bar): 200 N at 8 bar, 100 N at 2 bar (closed form)
        assert t.transform_spec(spec).chamber.force == pytest.approx(spec.chamber.force - 200.0 * np.sqrt(p / 8e5),
                                                                     rel=1e-14)


@pytest.fixture(scope="module")
def preloaded(spec_calibrated):
    spec = with_values(spec_calibrated, {"wire.preload": "1100 N"})
    return spec, _paths(compile_rig(spec))


@pytest.mark.parametrize("kind", sorted(TWINS))
def test_twin_reaches_exactly_its_declared_paths(kind, preloaded):
    # as the library's (test_effect_paths): preload 1100 N, declared paths change > 1e-8, others < 1e-9;
    # a twin without a switch-law form is compared on the other paths
    spec, base = preloaded
    twin = next(t for t in default_twins(spec) if t.kind == kind)
    switch = kind != "stribeck_friction"
    if not switch:
        base = _paths(compile_rig(spec), switch=False)
    got = _paths(compile_rig(spec, effects=(twin,)), switch=switch)
    change = {p: (_mode_change if p.endswith("_modes") else _relative)(got[p], base[p]) for p in got}
    wrong = {p: c for p, c in change.items() if (p in twin.reaches and c < CHANGED)
             or (p not in twin.reaches and c > UNCHANGED)}
    assert not wrong, f"{kind}: declared {twin.reaches}, relative changes {change}"
