"""Mode A/B labels follow the rig's modes (issue 22): the rule on synthetic modes, kinetic energy per
body, the thesis rig with an added body (soft and stiff, local modes inside and outside the label
band) and under every effect of the library and every twin, checked against the continuation of the
unmodified rig's modes (tests/model/rig/added_body.py) and by MAC against them."""
from types import MappingProxyType, SimpleNamespace

import numpy as np
import pytest

from core.errors import EvaluationFailure, InputError
from model.rig.compile import compile_rig
from model.rig.effects import EFFECTS
from model.rig.effects.twins import TWINS
from model.rig.mode_labels import (AMBIGUITY_MARGIN, LOCAL_ENERGY_LIMIT, ModeReference, label_modes,
                                   reference_from)
from model.rig.modes import Mode, body_energies, mac, modes
from tests.model.rig.added_body import F_MAX_HZ, body_result, continued, issue_rig_file, with_body
from tests.model.rig.label_cases import PATHS


@pytest.fixture(scope="module")
def unmodified(spec_calibrated):
    """The thesis rig (thesis-calibrated bushings): its modal result and the reference made of it."""
    model = compile_rig(spec_calibrated)
    result = modes(model, f_max_hz=F_MAX_HZ)
    return result, reference_from(result, model)


# -- the rule, on synthetic modes (closed cases) ---------------------------------------------------

def _mode(number, f_hz, shape, trans=0.0, rot=0.0, foreign=0.0):
    y = np.asarray(shape, complex)
    energy = MappingProxyType({"rig": 1.0 - foreign, "bracket": foreign})
    return Mode(number, f_hz, f_hz, 0.01, 0j, y / np.linalg.norm(y), trans, rot, np.full(3, np.nan), "", energy,
                foreign)


def _reference(a, b, fa=31.0, fb=49.0):
    return ModeReference({"A": np.asarray(a, complex), "B": np.asarray(b, complex)}, {"A": fa, "B": fb},
                         ("c0", "c1", "c2"), frozenset({"rig"}), "synthetic")


def _mixed(theta):
    """The reference B = e1 mixed with e2 by theta: MAC cos^2 theta (the module docstring's two-mode model)."""
    return [0.0, np.cos(theta), np.sin(theta)], [0.0, -np.sin(theta), np.cos(theta)]


def test_a_local_mode_never_takes_a_label_however_well_it_matches():
    # the bracket's mode has the reference A's shape exactly (MAC 1) but 0.6 of its energy in the bracket
    ref = _reference([1, 0, 0], [0, 1, 0])
    ms = [_mode(1, 30.0, [1, 0.3, 0]), _mode(2, 49.0, [0, 1, 0]), _mode(3, 118.0, [1, 0, 0], foreign=0.8)]
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))
    assert d["A"].index == 0 and d["B"].index == 1
    assert not d["A"].ambiguous   # 0.8 is beyond the limit 0.5 by more than the margin: no rival
    ms[2] = _mode(3, 118.0, [1, 0, 0], foreign=0.58)
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))
    assert d["A"].index == 0 and d["A"].ambiguous and "within 0.1 of the limit 0.5" in d["A"].note


def test_two_candidates_within_the_margin_are_ambiguous_and_the_nearer_frequency_takes_it():
    ref = _reference([1, 0, 0], [0, 1, 0])
    # two shapes holding B's reference with MAC 0.60 (44 Hz) and 0.52 (50 Hz, nearer 49 Hz): within 0.1
    a, b = np.arccos(np.sqrt(0.60)), np.arccos(np.sqrt(0.52))
    ms = [_mode(1, 31.0, [1, 0, 0]), _mode(2, 44.0, [0, np.cos(a), np.sin(a)]), _mode(3, 50.0, [0, np.cos(b), -np.sin(b)])]
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))["B"]
    assert d.ambiguous and d.index == 2 and d.note.endswith("are within the margin 0.1; the one nearer the "
                                                           "reference's 49.00 Hz is taken")
    # a split by theta (MACs cos^2, sin^2, apart by cos 2 theta) just inside the margin: the other one is
    # below the threshold 0.5, so the larger takes it, flagged
    s1, s2 = _mixed(0.5 * np.arccos(AMBIGUITY_MARGIN - 0.01))      # MAC 0.545 at 44 Hz, 0.455 at 50 Hz
    ms = [_mode(1, 31.0, [1, 0, 0]), _mode(2, 44.0, s1), _mode(3, 50.0, s2)]
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))["B"]
    assert d.ambiguous and d.index == 1 and "the other being below the threshold 0.5" in d.note
    # just outside the margin, the better shape at the nearer frequency: clear
    s1, s2 = _mixed(0.5 * np.arccos(AMBIGUITY_MARGIN + 0.01))      # MAC 0.555 at 48 Hz, 0.445 at 52 Hz
    ms = [_mode(1, 31.0, [1, 0, 0]), _mode(2, 48.0, s1), _mode(3, 52.0, s2)]
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))["B"]
    assert not d.ambiguous and d.index == 1 and d.note == ""


def test_shape_decides_over_frequency_when_the_rival_holds_less_than_about_half():
    ref = _reference([1, 0, 0], [0, 1, 0])
    s1, s2 = _mixed(np.radians(35))                                  # MAC 0.67 at 44 Hz, 0.33 at 50 Hz
    ms = [_mode(1, 31.0, [1, 0, 0]), _mode(2, 44.0, s1), _mode(3, 50.0, s2)]
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))["B"]
    assert not d.ambiguous and d.index == 1 and d.rival == 2


def test_a_rival_near_the_energy_limit_makes_it_ambiguous_frequency_only_breaks_ties():
    ref = _reference([1, 0, 0], [0, 1, 0])
    s1, s2 = _mixed(np.radians(20))          # MAC 0.88 and 0.12
    # the better match has 0.55 of its energy in the bracket (left out, but within the margin of 0.5)
    ms = [_mode(1, 31.0, [1, 0, 0]), _mode(2, 45.0, s1, foreign=LOCAL_ENERGY_LIMIT + 0.05), _mode(3, 52.0, s1)]
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))["B"]
    assert d.index == 2 and d.ambiguous and "within 0.1 of the limit 0.5" in d.note
    # frequency only breaks ties: the disc twice as heavy moves B to 43.4 Hz (MAC 0.74) while a 50.4 Hz mode
    # holds 0.45 of B's shape (measured on the thesis rig); the shape decides
    shapes = {mac_: [0, np.sqrt(mac_), np.sqrt(1 - mac_)] for mac_ in (0.45, 0.74)}
    ms = [_mode(1, 31.0, [1, 0, 0]), _mode(2, 43.4, shapes[0.74]), _mode(3, 50.4, shapes[0.45])]
    d = label_modes(ms, range(3), ref, frozenset({"rig"}))["B"]
    assert d.index == 1 and not d.ambiguous


def test_without_a_reference_the_shares_decide_and_a_lost_label_says_why():
    ms = [_mode(1, 31.0, [1, 0, 0], trans=0.93), _mode(2, 48.0, [0, 1, 0], rot=0.45),
          _mode(3, 118.0, [0, 1, 0], rot=0.9, foreign=0.97)]
    d = label_modes(ms, range(3), None, frozenset({"rig"}))
    assert d["A"].index == 0 and d["A"].criterion == "share"
    assert d["B"].index is None
    assert d["B"].note == ("the best, mode 2 (48.00 Hz, rotation share 0.45), is below the threshold 0.5; mode 3 "
                           "(118.00 Hz, rotation share 0.90) is left out: it has 0.97 of its kinetic energy in bodies "
                           "the reference does not have ('bracket' 0.97)")


def test_kinetic_energy_per_body_is_the_closed_form():
    # q = T x = (1, 2, 1j) over bodies a, a, b with M = diag(1, 3, 2): energies 1 + 12 = 13 and 2, of 15
    model = SimpleNamespace(full_names=("a.ux", "a.uy", "b.ux"), mass_full=np.diag([1.0, 3.0, 2.0]))
    state = SimpleNamespace(T=np.eye(3))
    (e,) = body_energies(model, state, np.array([[1.0], [2.0], [1j]]))
    assert list(e) == ["a", "b"] and e["a"] == pytest.approx(13 / 15) and e["b"] == pytest.approx(2 / 15)


def test_the_full_mass_is_block_diagonal_by_body_so_the_split_is_exact(spec_calibrated, unmodified):
    from model.rig.effects import AddedMass

    model = compile_rig(with_body(spec_calibrated, "knuckle.steer", 0.9, 118.0), effects=(
        AddedMass("m", "knuckle.hub", 0.5), AddedMass("c", "caliper", 0.2)))
    bodies = np.array([n.partition(".")[0] for n in model.full_names])
    off_block = model.mass_full[bodies[:, None] != bodies[None, :]]
    assert np.all(off_block == 0.0)          # exactly: every mass term belongs to one body
    r = modes(model, f_max_hz=F_MAX_HZ)
    assert all(abs(sum(m.kinetic_energy.values()) - 1.0) < 1e-12 for m in r.modes)


def test_appendages_are_the_bodies_hanging_on_one_other_body(spec_calibrated):
    from model.rig.effects import _edit
    from model.rig.mode_labels import appendages

    assert appendages(spec_calibrated) == frozenset()           # every body of the thesis rig is on a load path
    one = with_body(spec_calibrated, "caliper", 0.9, 118.0)
    assert appendages(one) == {"bracket"}
    chain = with_body(one, "bracket", 0.2, 200.0, name="clip")  # a clip on the bracket: both hang
    assert appendages(chain) == {"bracket", "clip"}
    brace = _edit.with_bushing(one, "brace", "brace to the knuckle", "bracket", "knuckle.pin_top",
                               spec_calibrated.rigid["caliper"].com, (1e6,) * 6, (0.0,) * 6, "test")
    assert appendages(brace) == frozenset()                     # between two bodies: the rig's own


# -- the thesis rig with one more body -------------------------------------------------------------

@pytest.fixture(scope="module")
def issue_rig(tmp_path_factory):
    return issue_rig_file(tmp_path_factory.mktemp("rig"))


def test_the_issue_case_labels_the_rigs_modes_with_and_without_a_reference(issue_rig, unmodified):
    from model.rig.spec.load import load_rig

    base, ref = unmodified
    model = compile_rig(load_rig(issue_rig, "thesis-calibrated"))
    for reference in (ref, None):
        r = modes(model, f_max_hz=150.0, reference=reference)
        a, b = r.labelled("A"), r.labelled("B")
        # measured before this change (aebe2d2's rule, the largest share): A = mode 11 (120.22 Hz, 0.96 of
        # its energy in the bracket), B = mode 10 (113.30 Hz, 1.00); the rig's A and B are modes 3 and 4
        assert (a.number, b.number) == (3, 4)
        assert mac(a.shape, base.labelled("A").shape) > 0.99 and mac(b.shape, base.labelled("B").shape) > 0.95
        local = [m for m in r.modes if m.kinetic_energy["bracket"] > 0.9]
        assert [m.number for m in local] == [8, 9, 10, 11]        # the bracket's own modes, unlabelled
        assert all(m.label == "" for m in local)
    # against the unmodified rig B is clear (MAC 0.96, the next 0.15); by the shares alone mode 5 (0.46)
    # comes within 0.1 of mode 4 (0.54): said, not hidden
    assert not modes(model, f_max_hz=150.0, reference=ref).labels["B"].ambiguous
    own = modes(model, f_max_hz=150.0).labels["B"]
    assert own.ambiguous and "mode 5 (49.77 Hz, rotation share 0.46)" in own.note


# host, mass kg, local frequency Hz (None: fixed joint), offset m; what each case covers
BODIES = [
    ("caliper", 0.9, 118.0, (0.0, 0.0, 0.0)),          # the issue's body: local modes inside the band, above B
    ("caliper", 0.9, 118.0, (-0.11, -0.03, -0.024)),   # the same 110 mm behind the caliper
    ("caliper", 3.0, 118.0, (0.0, 0.0, 0.1)),          # heavy: B's MAC drops to 0.86
    ("caliper", 0.3, 75.0, (0.0, 0.0, 0.08)),          # between B and the band's top
    ("knuckle.steer", 2.0, 40.0, (0.0, 0.0, 0.0)),     # between A and B, on a flexible node
    ("caliper", 0.5, 25.0, (0.0, 0.0, 0.0)),           # below A, inside the band
    ("caliper", 0.9, 6.0, (0.0, 0.0, 0.0)),            # below the band
    ("caliper", 0.9, 300.0, (0.0, 0.0, 0.0)),          # above the band
    ("caliper", 0.9, 5000.0, (0.0, 0.0, 0.0)),         # a stiff bushing
    ("lca.b5", 1.0, 30.0, (0.0, 0.0, 0.0)),            # on the LCA (no sensor), at A's frequency
    ("disc", 0.5, 90.0, (0.0, 0.0, 0.1)),              # on the disc
]
FAST = {0, 1, 4, 6}   # the default suite; every case runs with -m slow


def _body_cases():
    for i, case in enumerate(BODIES):
        yield pytest.param(*case, id=f"{case[0]}-{case[1]}kg-{case[2]}Hz",
                           marks=() if i in FAST else (pytest.mark.slow,))


@pytest.mark.parametrize("host, mass, local_hz, offset", list(_body_cases()))
def test_an_added_body_leaves_the_labels_on_the_modes_that_continue_a_and_b(spec_calibrated, unmodified, host,
                                                                          mass, local_hz, offset):
    base, ref = unmodified
    truth = continued(body_result(spec_calibrated, host, mass, local_hz, offset), base, 1e-3 * mass, mass)
    model = compile_rig(with_body(spec_calibrated, host, mass, local_hz, offset))
    for reference in (ref, None):
        r = modes(model, f_max_hz=F_MAX_HZ, reference=reference)
        for label, (end, k) in truth.items():
            d = r.labels[label]
            # by the shares alone B of the body 110 mm behind the caliper is flagged (mode 5 within 0.1)
            assert d.index == k and (not d.ambiguous or reference is None), (label, reference is None, d)
            assert r.modes[k].kinetic_energy["bracket"] < LOCAL_ENERGY_LIMIT
            # measured: every case keeps MAC >= 0.86 with the unmodified rig's mode (heavy body: B 0.86)
            assert mac(r.modes[k].shape, base.labelled(label).shape) > 0.85


def test_a_stiffly_fixed_body_is_part_of_its_host(spec_calibrated, unmodified):
    base, ref = unmodified
    for host in ("caliper", "knuckle.steer"):
        model = compile_rig(with_body(spec_calibrated, host, 2.0, None, (0.0, 0.0, 0.05)))
        r = modes(model, f_max_hz=F_MAX_HZ, reference=ref)
        for label in ("A", "B"):
            m = r.unambiguous(label)
            assert mac(m.shape, base.labelled(label).shape) > 0.85   # measured 0.91 (B, 2 kg on the knuckle)
            # an added mass moves A and B down, never up (Rayleigh quotient)
            assert m.frequency_hz < base.labelled(label).frequency_hz


def test_a_body_tuned_to_mode_b_makes_b_ambiguous_not_a_silent_choice(spec_calibrated, unmodified):
    # 0.9 kg tuned to 48.9 Hz on the caliper: B's continuation (44.94 Hz, MAC 0.91 with the unmodified B)
    # has 0.55 of its energy in the bracket; the other half of the pair (52.85 Hz) 0.40
    base, ref = unmodified
    truth = continued(body_result(spec_calibrated, "caliper", 0.9, 48.9), base, 1e-3 * 0.9, 0.9)
    end, k = truth["B"]
    assert end.modes[k].kinetic_energy["bracket"] > LOCAL_ENERGY_LIMIT
    r = modes(compile_rig(with_body(spec_calibrated, "caliper", 0.9, 48.9)), f_max_hz=F_MAX_HZ, reference=ref)
    d = r.labels["B"]
    assert d.ambiguous and f"mode {k + 1} (" in d.note
    with pytest.raises(EvaluationFailure, match="mode B is ambiguous in the stick state"):
        r.unambiguous("B")
    assert r.unambiguous("A").number == truth["A"][1] + 1
    own = modes(compile_rig(with_body(spec_calibrated, "caliper", 0.9, 48.9)), f_max_hz=F_MAX_HZ)
    assert own.mode_b is None and "is left out" in own.labels["B"].note


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)])
def test_no_label_lands_on_a_mode_mostly_in_a_random_added_body(spec_calibrated, unmodified, seed):
    # bodies of 0.2-3 kg within 0.15 m of the caliper or a knuckle node, local modes 5-400 Hz: before this
    # change 8 of 160 such placements (the issue's kind) had a label on the bracket's own mode
    base, ref = unmodified
    rng = np.random.default_rng(seed)
    hosts = ("caliper", "knuckle.steer", "knuckle.s_top", "knuckle.pin_bot")
    for _ in range(6):
        host = hosts[rng.integers(len(hosts))]
        mass, local_hz = 10 ** rng.uniform(np.log10(0.2), np.log10(3.0)), 10 ** rng.uniform(np.log10(5), np.log10(400))
        offset = tuple(rng.uniform(-0.15, 0.15, 3))
        model = compile_rig(with_body(spec_calibrated, host, mass, local_hz, offset))
        for reference in (ref, None):
            r = modes(model, f_max_hz=F_MAX_HZ, reference=reference)
            for d in r.labels.values():
                if d.index is not None:
                    assert r.modes[d.index].kinetic_energy["bracket"] <= LOCAL_ENERGY_LIMIT, (host, mass, local_hz)


# -- every effect of the library and every twin -----------------------------------------------------

def test_every_effect_and_twin_has_a_label_path():
    assert set(PATHS) == set(EFFECTS) | set(TWINS)


SLOW_PATHS = {"friction_levels", "friction_law_override", "slip_velocity_decay", "pressure_centroid", "wire_damping",
              "pressure_calibration", "stribeck_friction", "bushing_loss_factor", "rig_frame", "pad_layer",
              "drive_compliance", "guide_pin_compliance", "pad_compliance", "pressure_law", "seal_drag",
              "compliant_foundation", "ball_joint_compliance", "section_scale", "resonator"}


def _path_cases():
    for kind in PATHS:
        yield pytest.param(kind, id=kind, marks=(pytest.mark.slow,) if kind in SLOW_PATHS else ())


@pytest.mark.parametrize("kind", list(_path_cases()))
def test_under_each_effect_the_labels_continue_a_and_b(spec_calibrated, unmodified, kind):
    base, ref = unmodified
    effect_at, start, end = PATHS[kind]

    def result_at(amount, reference=ref):
        return modes(compile_rig(spec_calibrated, effects=(effect_at(amount),)), f_max_hz=F_MAX_HZ, reference=reference)

    truth = continued(result_at, base, start, end)
    r = result_at(end)
    for label, (_, k) in truth.items():
        d = r.labels[label]
        assert d.index == k, (label, d)
        assert r.modes[k].foreign_energy <= LOCAL_ENERGY_LIMIT
        # measured: the one ambiguous label is B under the steering console on 2e6 N/m: its continuation
        # (45.44 Hz) keeps MAC 0.55 with the unmodified B, a 66.75 Hz mode 0.63; within 0.1, the nearer
        # frequency takes it, said
        assert d.ambiguous == (kind == "compliant_mount" and label == "B"), d


def test_labels_against_a_reference_with_other_sensors_are_an_input_error(spec_calibrated, unmodified):
    _, ref = unmodified
    odd = ModeReference({k: v[:-3] for k, v in ref.shapes.items()}, ref.frequencies_hz, ref.channels[:-3], None,
                        "a rig with other sensors")
    with pytest.raises(InputError, match="must have the rig's sensor channels"):
        modes(compile_rig(spec_calibrated), reference=odd)
