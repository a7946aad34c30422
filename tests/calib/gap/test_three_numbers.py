"""calib diagnose --targets: published numbers (no datasets) against the rig model's own features.

Synthetic truth: the target modes A/B are the compiled thesis rig's own stick modes with a known
point mass at the knuckle hub (the same effect kind as the candidate, so the fit must recover it).
"""
from __future__ import annotations

import pytest

from calib.gap.three_numbers import diagnose_targets, targets_text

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
    d = diagnose_targets(f, bushings="thesis-calibrated", candidates=["mass@knuckle.hub", "stiffness@uca", "wire_damping"],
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
    assert "mass@knuckle.hub" in targets_text(d) and d.to_dict()["verdict"] == "effect"


def test_no_gap_when_the_targets_are_the_model(tmp_path, truth):
    f = _target_file(tmp_path / "t0.toml", truth[0])
    d = diagnose_targets(f, bushings="thesis-calibrated", candidates=["mass@knuckle.hub"], replicates=2, progress=False)
    assert d.verdict == "no_significant_gap"
    assert all(not r["significant"] for r in d.targets)


@pytest.mark.slow   # ~10 s idle, ~20 s on a loaded machine: 16 simulated runs at other conditions
def test_none_meets_and_the_closest_are_told_apart(tmp_path, truth):
    """Targets no single candidate reaches (mode A 10 % down, B unchanged: a mass or a stiffness moves both):
    unexplained, and the closest candidates are still compared where the numbers say nothing."""
    base, _ = truth
    f = _target_file(tmp_path / "t1.toml", {"mode_a_frequency": base["mode_a_frequency"] * 0.9,
                                            "mode_b_frequency": base["mode_b_frequency"]})
    d = diagnose_targets(f, bushings="thesis-calibrated", candidates=["mass@knuckle.hub", "wire_damping"],
                         replicates=2, progress=False)
    assert d.verdict == "unexplained" and not any(r.meets for r in d.ranking)
    assert set(d.shapes) == {"mass@knuckle.hub vs wire_damping"}
    assert d.separating and all(s["feature"] in ("stick_slip_frequency", "stick_slip_ratio", "peak_rod_force")
                                for s in d.separating)
    assert "closest" in d.notes[-1]
