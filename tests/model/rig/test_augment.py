"""Augmentations compose with the base description without editing it."""
import numpy as np
import pytest

from core.errors import InputError
from model.friction.laws import ExponentialLaw
from model.rig.augment import FrictionLawOverride, GroundCompliance, PointMass
from model.rig.compile import compile_rig
from model.rig.modes import modes


def test_point_mass_adds_exactly_its_mass(spec_calibrated, model_calibrated):
    m = compile_rig(spec_calibrated, augmentations=(PointMass("disc", 2.0),))
    # at the disc's centre of mass: kinetic energy of any motion grows by 1/2 * 2 kg * |u_disc|^2
    rows = [m.full_names.index(f"disc.u{a}") for a in "xyz"]
    z = np.random.default_rng(7).standard_normal(m.free.n)
    u = (m.free.T @ z)[rows]
    assert z @ (m.free.M - model_calibrated.free.M) @ z == pytest.approx(2.0 * u @ u, rel=1e-9)
    fa = modes(m).labelled("A").frequency_hz
    assert fa < modes(model_calibrated).labelled("A").frequency_hz
    assert spec_calibrated.rigid["disc"].mass == pytest.approx(15.46)       # the spec is untouched


def test_ground_compliance_stiff_reproduces_the_fixed_joint_soft_lowers_every_mode(spec_calibrated, model_calibrated):
    import scipy.linalg as sla

    def undamped(model):
        return np.sqrt(sla.eigh(model.stick.K, model.stick.M, eigvals_only=True))

    ref = undamped(model_calibrated)
    stiff = compile_rig(spec_calibrated, augmentations=(GroundCompliance("JOINT_13", (1e12,) * 3 + (1e10,) * 3),))
    soft = compile_rig(spec_calibrated, augmentations=(GroundCompliance("JOINT_13", (1e5,) * 3 + (1e3,) * 3),))
    # the compliance adds 6 coordinates (the console's ground node); the 40 lowest modes of the stiff
    # variant equal the fixed model's (1e12 N/m in series with <= 4.5e7 N/m bushings: ~1e-4 relative)
    assert undamped(stiff)[:40] == pytest.approx(ref[:40], rel=1e-3)
    # relaxing a constraint into a spring can only lower the k-th frequency (interlacing)
    f_soft = undamped(soft)
    assert np.all(f_soft[:40] <= ref[:40] * (1 + 1e-9)) and f_soft[:40].sum() < ref[:40].sum()


def test_friction_law_override_changes_only_the_slip_state(spec_calibrated, model_calibrated):
    law = ExponentialLaw()
    m = compile_rig(spec_calibrated, augmentations=(FrictionLawOverride(law),))
    assert m.friction_law is law
    np.testing.assert_array_equal(m.stick.K, model_calibrated.stick.K)
    assert not np.allclose(m.slip.C, model_calibrated.slip.C)


def test_bad_augmentations_are_input_errors(spec_calibrated):
    with pytest.raises(InputError, match="fixed joint to ground"):
        compile_rig(spec_calibrated, augmentations=(GroundCompliance("JOINT_11", (1.0,) * 6),))
    with pytest.raises(InputError, match="mass must be > 0 kg"):
        PointMass("disc", -1.0)
    with pytest.raises(InputError, match="rigid body or"):
        compile_rig(spec_calibrated, augmentations=(PointMass("wheel", 1.0),))
