"""Effects compose with the base description through one protocol, without editing it."""
import numpy as np
import pytest
import scipy.linalg as sla

from core.errors import InputError
from model.friction.laws import ExponentialLaw, SwitchLaw
from model.rig.compile import compile_rig
from model.rig.effects import (AddedMass, CompliantMount, Effect, FrictionLawOverride, build_effect, effect_parameters,
                               with_effect_values)
from model.rig.friction import rig_friction_law
from model.rig.modes import modes


def _undamped(model):
    return np.sqrt(sla.eigh(model.stick.K, model.stick.M, eigvals_only=True))


def test_added_mass_adds_exactly_its_mass(spec_calibrated, model_calibrated):
    m = compile_rig(spec_calibrated, effects=(AddedMass("bearing", "disc", 2.0),))
    # at the disc's centre of mass: kinetic energy of any motion grows by 1/2 * 2 kg * |u_disc|^2
    rows = [m.full_names.index(f"disc.u{a}") for a in "xyz"]
    z = np.random.default_rng(7).standard_normal(m.free.n)
    u = (m.free.T @ z)[rows]
    assert z @ (m.free.M - model_calibrated.free.M) @ z == pytest.approx(2.0 * u @ u, rel=1e-9)
    fa = modes(m).labelled("A").frequency_hz
    assert fa < modes(model_calibrated).labelled("A").frequency_hz
    assert spec_calibrated.rigid["disc"].mass == pytest.approx(15.46)       # the spec is untouched
    assert m.effects[0].name == "bearing"


def test_compliant_mount_stiff_reproduces_the_fixed_joint_soft_lowers_every_mode(spec_calibrated, model_calibrated):
    ref = _undamped(model_calibrated)
    stiff = compile_rig(spec_calibrated, effects=(CompliantMount("frame", "JOINT_13", 1e12, 1e10),))
    soft = compile_rig(spec_calibrated, effects=(CompliantMount("frame", "JOINT_13", 1e5, 1e3),))
    # the compliance adds 6 coordinates (the console's ground node); the 40 lowest modes of the stiff
    # variant equal the fixed model's (1e12 N/m in series with <= 4.5e7 N/m bushings: ~1e-4 relative)
    assert _undamped(stiff)[:40] == pytest.approx(ref[:40], rel=1e-3)
    # relaxing a constraint into a spring can only lower the k-th frequency (interlacing)
    f_soft = _undamped(soft)
    assert np.all(f_soft[:40] <= ref[:40] * (1 + 1e-9)) and f_soft[:40].sum() < ref[:40].sum()
    assert "JOINT_13" not in soft.spec.joints and "frame" in soft.spec.bushings   # the compiled spec says so
    assert "JOINT_13" in spec_calibrated.joints


def test_effect_parameters_are_paths_that_compile_rig_takes(spec_calibrated):
    mount = CompliantMount("frame", "JOINT_13", 1e6, 1e4)
    params = effect_parameters((mount,))
    assert list(params) == ["effect.frame.stiffness", "effect.frame.rotational_stiffness", "effect.frame.damping"]
    assert params["effect.frame.stiffness"].unit == "N/m"
    a = compile_rig(spec_calibrated, {"effect.frame.stiffness": 2e6}, effects=(mount,))
    b = compile_rig(spec_calibrated, effects=with_effect_values((mount,), {"effect.frame.stiffness": 2e6}))
    np.testing.assert_array_equal(a.stick.K, b.stick.K)
    assert a.effects[0].stiffness == 2e6
    with pytest.raises(InputError, match="effect.<name>.<parameter> of an effect of the model"):
        compile_rig(spec_calibrated, {"effect.nothing.mass": 1.0}, effects=(mount,))
    with pytest.raises(InputError, match=r"stiffness must be a number in \[1000, 1e\+12\] N/m"):
        with_effect_values((mount,), {"effect.frame.stiffness": -5.0})


def test_friction_effect_reaches_every_law_kind(spec_calibrated):
    law = ExponentialLaw()
    m = compile_rig(spec_calibrated, effects=(FrictionLawOverride("stribeck", law),))
    assert m.friction_law is law
    assert rig_friction_law(m.spec, "switch", m.effects) is law
    base = compile_rig(spec_calibrated)
    np.testing.assert_array_equal(m.stick.K, base.stick.K)
    assert not np.allclose(m.slip.C, base.slip.C)
    assert isinstance(rig_friction_law(base.spec, "switch", base.effects), SwitchLaw)


def test_registry_builds_effects_by_kind(spec_calibrated):
    e = build_effect("added_mass", "fluid", body="caliper", mass=0.3)
    assert isinstance(e, Effect) and e.category == "added_mass" and e.location == "caliper"
    assert e.describe()["parameters"] == {"effect.fluid.mass": 0.3}
    with pytest.raises(InputError, match="kind must be one of"):
        build_effect("magic", "x")


def test_bad_effects_are_input_errors(spec_calibrated):
    with pytest.raises(InputError, match="fixed joint to ground"):
        compile_rig(spec_calibrated, effects=(CompliantMount("m", "JOINT_11", 1e6, 1e4),))
    with pytest.raises(InputError, match=r"mass must be a number in \[0.001, 20\] kg"):
        AddedMass("m", "disc", -1.0)
    with pytest.raises(InputError, match="rigid body or"):
        compile_rig(spec_calibrated, effects=(AddedMass("m", "wheel", 1.0),))
    with pytest.raises(InputError, match="names must be unique"):
        compile_rig(spec_calibrated, effects=(AddedMass("m", "disc", 1.0), AddedMass("m", "caliper", 1.0)))


def test_every_parameter_is_declared_once_on_a_numeric_field():
    """Each effect declares its parameters in one ParameterSpec tuple: every name is one of the
    dataclass's fields, in field order; parameter_fields is derived from it; the parallel dicts
    this replaced are refused when a class is defined."""
    import dataclasses

    from model.rig.effects import EFFECTS, ParameterSpec
    from model.rig.effects.twins import TWINS

    for kind, cls in {**EFFECTS, **TWINS}.items():
        fields = [f.name for f in dataclasses.fields(cls)]
        names = [p.name for p in cls.parameter_specs]
        assert cls.parameter_fields == tuple(names), kind
        assert names == [f for f in fields if f in names], kind       # declared fields, in field order
        for p in cls.parameter_specs:
            assert isinstance(p, ParameterSpec) and p.scale in ("log", "lin") and p.lower <= p.upper, (kind, p)
            assert cls.parameter_spec(p.name) is p
    assert CompliantMount.parameter_spec("damping").bounds == (0.0, 1e6)
    with pytest.raises(TypeError, match="declare parameters in parameter_specs"):
        @dataclasses.dataclass(frozen=True)
        class OldStyle(Effect):
            name: str
            mass: float
            parameter_fields = ("mass",)
            units = {"mass": "kg"}
