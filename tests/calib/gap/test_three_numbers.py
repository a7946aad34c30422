"""calib diagnose --targets: published numbers (no datasets) against the rig model's own features.

Synthetic truth: the target modes A/B are the compiled thesis rig's own stick modes with a known
point mass at the knuckle hub (the same effect kind as the candidate, so the fit must recover it).
"""
from __future__ import annotations

import pytest

from calib.gap.three_numbers import diagnose_targets, targets_text
from calib.inputs.rig_inputs import RigSelection

TRUE_MASS = 1.5   # kg at knuckle.hub: moves modes A/B by ~1-2 %, many sigma of 0.05 Hz targets


def _truth_modes(mass):
    from calib.gap.three_numbers import _model, _modes
    from model.rig.effects.structural import AddedMass
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", "thesis-calibrated")
    base = _model(spec, "switch")
    return _modes(base, spec, None if mass is None else AddedMass("mass@knuckle.hub", "knuckle.hub", mass))[0]


def _target_file(path, modes, sigma_hz=0.05):
    rows = "".join(f'\n[[targets]]\nname = "{k}"\nfeature = "{k}"\nvalue = "{v!r} Hz"\nuncertainty = "{sigma_hz} Hz"\n'
                   for k, v in modes.items())
    path.write_text('[target_set]\nname = "truth"\n' + rows)
    return path


@pytest.fixture(scope="module")
def truth():
    return _truth_modes(None), _truth_modes(TRUE_MASS)


def test_the_known_mass_is_found_and_the_others_do_not_meet(tmp_path, truth):
    base, shifted = truth
    assert shifted["mode_a_frequency"] < base["mode_a_frequency"] * 0.995   # the truth is a real gap
    f = _target_file(tmp_path / "t.toml", shifted)
    d = diagnose_targets(f, selection=RigSelection(bushings="thesis-calibrated"), candidates=["mass@knuckle.hub", "stiffness@uca", "wire_damping"],
                         replicates=2, progress=False)
    assert d.verdict == "effect"
    best = d.ranking[0]
    assert best.name == "mass@knuckle.hub" and best.meets
    # the targets are noise-free, so the chi-square minimum is the true mass; the bounded scalar search
    # stops at xatol = 1e-3 in s (~1e-3 kg here): 2 % is room for the mode tracking's round-off, while a
    # fit left on the coarse grid (16 geometric steps up to the bound) would be off by > 20 %
    assert best.parameters["effect.mass@knuckle.hub.mass"] == pytest.approx(TRUE_MASS, rel=0.02)
    assert all(abs(z) < 1.0 for z in best.z.values())
    assert not any(r.meets for r in d.ranking[1:])   # wire damping cannot move a frequency by 1 %
    text = targets_text(d)
    assert "mass@knuckle.hub" in text and d.to_dict()["verdict"] == "effect"
    # amounts in the engineer's units (issue 20): the mass with its kg, the fitted mode frequencies in Hz
    line = next(x for x in text.splitlines() if "mass@knuckle.hub" in x)
    assert " kg" in line and " Hz" in line and "AT BOUND" not in line


def test_no_gap_when_the_targets_are_the_model(tmp_path, truth):
    f = _target_file(tmp_path / "t0.toml", truth[0])
    d = diagnose_targets(f, selection=RigSelection(bushings="thesis-calibrated"), candidates=["mass@knuckle.hub"], replicates=2, progress=False)
    assert d.verdict == "no_significant_gap"
    assert all(not r["significant"] for r in d.targets)


@pytest.mark.slow   # ~10 s idle, ~20 s on a loaded machine: 16 simulated runs at other conditions
def test_none_meets_and_the_closest_are_told_apart(tmp_path, truth):
    """Targets no single candidate reaches (mode A 10 % down, B unchanged: a mass or a stiffness moves both):
    unexplained, and the closest candidates are still compared where the numbers say nothing."""
    base, _ = truth
    f = _target_file(tmp_path / "t1.toml", {"mode_a_frequency": base["mode_a_frequency"] * 0.9,
                                            "mode_b_frequency": base["mode_b_frequency"]})
    d = diagnose_targets(f, selection=RigSelection(bushings="thesis-calibrated"), candidates=["mass@knuckle.hub", "wire_damping"],
                         replicates=2, progress=False)
    assert d.verdict == "unexplained" and not any(r.meets for r in d.ranking)
    assert set(d.shapes) == {"mass@knuckle.hub vs wire_damping"}
    assert d.separating and all(s["feature"] in ("stick_slip_frequency", "stick_slip_ratio", "peak_rod_force")
                                for s in d.separating)
    assert "closest" in d.notes[-1]


def test_a_fit_on_its_bound_is_flagged_and_amounts_carry_units():
    """Issue 20: '--targets prints amounts without units and does not flag fits at their bounds (a 10 kg
    bracket mass, a 0.1 stiffness scale)': a fit at the library's 20 kg bound, text in kg and flagged."""
    from calib.gap.three_numbers import TargetDiagnosis, TargetFit, _bound_info
    from calib.gap.candidates import select_candidates
    from model.rig.spec.load import load_rig

    c = next(x for x in select_candidates(load_rig("thesis")) if x.name == "mass@ghost_1")
    params = c.parameters_at([20.0 / 0.05])
    units, hit = _bound_info(c, params)
    assert hit == ("effect.mass@ghost_1.mass",) and units["effect.mass@ghost_1.mass"] == "kg"
    fit = TargetFit(c.name, c.category, c.location, 400.0, 1.0, params, {"mode_a_frequency": 28.7}, {"mode_a_frequency": 1.0},
                    1.0, 5.0, False, units=units, at_bound=hit, fitted=("effect.mass@ghost_1.mass",))
    text = targets_text(TargetDiagnosis("unexplained", [], {"rig": "thesis", "parameters": "x", "friction": "switch"},
                                        [fit]))
    line = next(x for x in text.splitlines() if "mass@ghost_1" in x)
    assert "mass 20 kg AT BOUND" in line and "28.7 Hz" in line
    _, hit = _bound_info(c, c.parameters_at([3.0]))
    assert hit == ()


def test_the_shape_labels_are_the_rigs_own_rule_without_a_reference():
    """Issue 17 item 5: modes A and B by the thesis's description alone (A translational, B rotational at the
    corner sensors). On the truncated stick-state basis (calib.gap.modal, 4e-5 of the full eigenvalues) they
    are the modes model.rig.modes labels without a reference (docs/mode_labels.md, rule 2), and the same
    frequencies to 1e-4."""
    from calib.gap.three_numbers import shape_labels
    from model.rig.compile import compile_rig
    from model.rig.modes import modes
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", "thesis-calibrated")
    got = shape_labels(spec)
    r = modes(compile_rig(spec), "stick")
    for label in ("A", "B"):
        assert got[label][0] == pytest.approx(r.labelled(label).frequency_hz, rel=1e-4)
        assert not got[label][2]
    assert got["A"][1] == pytest.approx(r.labelled("A").translation_score, abs=1e-3)
    assert got["B"][1] == pytest.approx(r.labelled("B").rotation_score, abs=1e-3)
