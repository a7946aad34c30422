"""Every library effect reaches the analysis paths it declares (``Effect.reaches``) and no other.

For one instance of each kind, every path of :data:`model.rig.effects.ANALYSIS_PATHS` is compared
with the rig without effects: a declared path must change by more than 1e-8 (relative), every other
path must stay within 1e-9 (round-off of re-solving the same statics; most are bit for bit). A
difference in between is a failure: the declaration would be neither true nor false. Modes are
compared by the state's oscillatory eigenvalues below 300 Hz, statics by the pad forces and the
break-away tensions, laws by mu, dmu/dv at seven speeds and the peak of every kind, runs by the
rod force and the 27 acceleration channels. ``reaches`` is what a kind can reach; where it depends
on the location (a stiffness inside or outside the pads' load loop) the example is inside.

The rig: thesis-calibrated bushings, wire preload 1100 N (above the first pad's break-away, 870 N,
below the gross one, 1139 N) so that a 0.1 s driven run already slips at the inner pad.
"""
import numpy as np
import pytest

from model.friction import ExponentialLaw
from model.rig.compile import compile_rig
from model.rig.compile.statics import breakaway_wire_force
from model.rig.effects import (ANALYSIS_PATHS, EFFECTS, AddedMass, CompliantFoundation, CompliantMount, FramedMount,
                               FrictionLawOverride, FrictionLevels, MemberStiffness, PadCompliance, PressureCalibration,
                               PressureCentroid, PressureLaw, SlipVelocityDecay, StructuralDamping, StructuralStiffness,
                               WireDamping)
from model.rig.friction import rig_friction_law
from model.rig.sim.simulate import simulate_rig
from model.rig.spec.params import with_values

UNCHANGED, CHANGED = 1e-9, 1e-8
SPEEDS = np.array([-1e-2, -1e-3, 3e-5, 1e-4, 1e-3, 3.04e-3, 2e-2])   # m/s, across eq. 5.2's branches
EXAMPLES = (
    AddedMass("mass@knuckle.hub", "knuckle.hub", 1.0),
    CompliantMount("mount@JOINT_13", "JOINT_13", 1e6, 1e4, 100.0),
    FramedMount("frame@JOINT_14", "JOINT_14", 5.0, 1e6, 1e4),
    StructuralStiffness("stiffness@knuckle", "knuckle", 0.5),
    FrictionLevels("friction_levels", 1.1, 0.7),
    SlipVelocityDecay("slip_decay", 50.0),
    FrictionLawOverride("exponential", ExponentialLaw(mag=0.26, fr=1.3, alfa=2e3, beta=8e4, epsi=1.0)),
    PadCompliance("pad_compliance", 3e6, 100.0),
    PressureCentroid("pressure_centroid", 0.01, 0.01),
    WireDamping("wire_damping", 3.166),
    PressureCalibration("pressure_calibration", 1.05),
    CompliantFoundation("foundation", 1e7, 1e6, 40.0),
    MemberStiffness("stiffness@knuckle.pin_top", "knuckle", "pin_top", 0.5),
    StructuralDamping("damping", 2.0, 3.0),
    PressureLaw("pressure_law", 1.05, 100.0),
)


def _relative(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return np.inf
    scale = max(np.abs(a).max(), np.abs(b).max(), 1e-300)
    return float(np.abs(a - b).max() / scale)


def _modes(state) -> np.ndarray:
    """Oscillatory eigenvalues (1/s) of M z'' + C z' + K z = 0 below 300 Hz, ascending |lambda|."""
    n = state.n
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(state.M, state.K), -np.linalg.solve(state.M, state.C)]])
    lam = np.linalg.eigvals(A)
    lam = lam[(lam.imag > 1e-6) & (np.abs(lam) < 2 * np.pi * 300.0)]
    return lam[np.argsort(np.abs(lam))]


def _mode_change(a, b) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b))) if a.shape == b.shape else np.inf


def _laws(model, kinds):
    out = []
    for kind in kinds:
        law = rig_friction_law(model.spec, kind, model.effects)
        out += [*np.asarray(law.mu(SPEEDS), float), *np.asarray(law.dmu_dv(SPEEDS), float), law.peak()[1]]
    return out


def _run(model, kind):
    traj = simulate_rig(model, 0.1, rig_friction_law(model.spec, kind, model.effects), cutoff_hz=200.0,
                        sample_rate=2000.0)
    return np.column_stack([traj.wire_tension, traj.signals[:, :27]])


def _paths(model, switch: bool = True) -> dict:
    """{path: what is compared} of ``model``; ``switch=False`` leaves out the switch law and its run."""
    b = breakaway_wire_force(model)
    out = {"stick_modes": _modes(model.stick), "slip_modes": _modes(model.slip),
           "pad_split": model.static.pad_tangential_force, "break_away": [b.gross, b.first_pad],
           "friction_law": _laws(model, ("adams", "regularized", "switch")[:3 if switch else 2]),
           "adams_run": _run(model, "adams")}
    if switch:
        out["switch_run"] = _run(model, "switch")
    return out


@pytest.fixture(scope="module")
def spec(spec_calibrated):
    return with_values(spec_calibrated, {"wire.preload": "1100 N"})


@pytest.fixture(scope="module")
def base(spec):
    return _paths(compile_rig(spec))


def test_every_library_kind_has_an_example():
    assert sorted(type(e).kind for e in EXAMPLES) == sorted(EFFECTS)
    for cls in EFFECTS.values():
        assert set(cls.reaches) <= set(ANALYSIS_PATHS), cls.kind


@pytest.mark.parametrize("effect", EXAMPLES, ids=[e.kind for e in EXAMPLES])
def test_effect_reaches_exactly_its_declared_paths(spec, base, effect):
    got = _paths(compile_rig(spec, effects=(effect,)))
    change = {p: (_mode_change if p.endswith("_modes") else _relative)(got[p], base[p]) for p in ANALYSIS_PATHS}
    wrong = {p: c for p, c in change.items() if (p in effect.reaches and c < CHANGED)
             or (p not in effect.reaches and c > UNCHANGED)}
    assert not wrong, f"{effect.kind}: declared {effect.reaches}, relative changes {change}"
