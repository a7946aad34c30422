"""The default candidate set of a rig: names, starts inside the bounds, one model with all of them."""
import numpy as np
import pytest
import scipy.linalg as sla

from core.errors import InputError
from model.rig.compile import compile_rig
from model.rig.effects import EFFECTS, effect_parameters, with_effect_values
from model.rig.effects.candidates import candidate_effects
from model.rig.effects.loads import WIRE_DAMPING_EQ_4_7

THESIS_CANDIDATES = [
    "mass@caliper", "mass@piston", "mass@disc", "mass@ghost_1", "mass@ghost_2", "mass@knuckle.hub",
    "mount@JOINT_13", "mount@JOINT_14", "mount@JOINT_9", "foundation",
    "stiffness@con1", "stiffness@con2", "stiffness@con3", "stiffness@uca", "stiffness@tierod", "stiffness@knuckle",
    "stiffness@lca", "stiffness@bjb", "stiffness@fork",
    # issue 16: member-group stiffness scales of the flexible bodies' named groups
    "stiffness@uca.b1", "stiffness@uca.bj", "stiffness@knuckle.s_top", "stiffness@knuckle.steer",
    "stiffness@knuckle.pin_top", "stiffness@knuckle.s_bot", "stiffness@lca.b3", "stiffness@lca.b4", "stiffness@lca.bj",
    "damping", "friction_levels", "slip_decay", "pad_compliance", "pressure_centroid", "wire_damping", "pressure_law"]
NO_CHANGE = ("stiffness@", "damping", "friction_levels", "slip_decay", "pad_compliance", "pressure_centroid",
             "pressure_law")


def _frequencies(state):
    return np.sqrt(np.abs(sla.eigh(0.5 * (state.K + state.K.T), state.M, eigvals_only=True))) / (2 * np.pi)


def test_thesis_rig_candidates(spec_calibrated):
    c = candidate_effects(spec_calibrated)
    assert [e.name for e in c] == THESIS_CANDIDATES
    assert all(EFFECTS[e.kind] is type(e) for e in c)          # every candidate is a registered library effect
    for path, p in effect_parameters(c).items():               # starts inside the physical bounds
        assert p.lower <= p.value <= p.upper, path
    starts = {e.name: e for e in c}
    assert starts["wire_damping"].scale == pytest.approx(WIRE_DAMPING_EQ_4_7 / 25.08)   # eq. 4.7 vs eq. 4.9
    assert starts["friction_levels"].kinetic_ratio == pytest.approx(0.26 / 0.34)
    assert starts["pad_compliance"].stiffness == 1.14e7 and starts["mass@piston"].body == "piston"
    assert {e.category for e in c} == {"added_mass", "compliant_mount", "structural_stiffness", "friction_law",
                                       "pad_compliance", "pressure_distribution", "wire_damping",
                                       "pressure_calibration", "structural_damping"}


def test_all_candidates_compile_in_one_model_and_their_paths_address_them(spec_calibrated, model_calibrated):
    c = candidate_effects(spec_calibrated)
    m = compile_rig(spec_calibrated, effects=c)
    assert len(m.effects) == len(THESIS_CANDIDATES) == 35 and "JOINT_13" not in m.spec.joints
    # dotted names stay addressable: effect.<name>.<parameter> splits at the last dot
    moved = with_effect_values(c, {"effect.mass@knuckle.hub.mass": 2.0})
    assert next(e for e in moved if e.name == "mass@knuckle.hub").mass == 2.0
    with pytest.raises(InputError) as err:
        with_effect_values(c, {"effect.mass@knuckle.hub.mass": 50.0})
    assert str(err.value) == ("effect 'mass@knuckle.hub' (added_mass): mass must be a number in [0.001, 20] kg, got "
                              "50.0; give mass within its physical bounds")


def test_no_change_candidates_start_at_the_rig_file(spec_calibrated, model_calibrated):
    # scale 1 (bodies and member groups), damping scale 1, the file's friction levels and pad spring, no decay,
    # no centroid offset, pressure gain 1 and offset 0:
    # the base model up to round-off (mu_d = (mu_d/mu_s) mu_s, the contact points re-formed)
    c = tuple(e for e in candidate_effects(spec_calibrated) if e.name.startswith(NO_CHANGE))
    assert len(c) == 9 + 9 + 6     # 9 body scales, 9 member groups, damping and the five contact/load ones
    m = compile_rig(spec_calibrated, effects=c)
    assert _frequencies(m.stick) == pytest.approx(_frequencies(model_calibrated.stick), rel=1e-12)
    assert m.friction_law.mu_d == pytest.approx(0.26, rel=1e-15)


def test_nominal_rig_and_a_rig_with_a_rigid_pad_lock(spec_nominal):
    from model.rig.spec.params import with_values

    assert [e.name for e in candidate_effects(spec_nominal)] == THESIS_CANDIDATES
    rigid = with_values(spec_nominal, {"contact_law.tangential_stiffness": "rigid"})
    pad = next(e for e in candidate_effects(rigid) if e.name == "pad_compliance")
    assert (pad.stiffness, pad.damping) == (1.14e7, 250.0)   # the rig file's estimate when the file has none
