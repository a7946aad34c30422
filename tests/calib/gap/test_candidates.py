"""Candidate directions: s = 0 is the baseline, parameters stay inside their physical bounds."""
from __future__ import annotations

import math

import numpy as np
import pytest

from calib.gap.candidates import select_candidates
from core.errors import InputError
from model.rig.spec.load import load_rig


@pytest.fixture(scope="module")
def cands():
    return {c.name: c for c in select_candidates(load_rig("thesis", "thesis-calibrated"))}


def test_the_null_of_every_candidate_is_no_effect(cands):
    assert all(c.at(np.zeros(c.n_directions)) is None for c in cands.values())


def test_rules_map_s_to_the_start_and_beyond(cands):
    m = cands["mass@knuckle.hub"]
    assert m.parameters_at([1.0])["effect.mass@knuckle.hub.mass"] == pytest.approx(0.8)   # the library's start
    assert m.parameters_at([3.0])["effect.mass@knuckle.hub.mass"] == pytest.approx(2.4)
    mount = cands["mount@JOINT_13"].parameters_at([10.0])       # compliance: k = start / s, k and k_r together
    assert mount["effect.mount@JOINT_13.stiffness"] == pytest.approx(1e6)
    assert mount["effect.mount@JOINT_13.rotational_stiffness"] == pytest.approx(1e4)
    k = cands["stiffness@knuckle"].parameters_at([-1.0])        # factor: 1.5^s about the null 1
    assert k["effect.stiffness@knuckle.scale"] == pytest.approx(1 / 1.5)
    f = cands["friction_levels"].parameters_at([0.0, 1.0])       # offset: 5 % of the range
    assert f["effect.friction_levels.kinetic_ratio"] == pytest.approx(0.26 / 0.34 + 0.05 * 0.7)


def test_direction_bounds_keep_parameters_physical(cands):
    for c in cands.values():
        for k, (lo, hi) in enumerate(c.s_bounds()):
            for s in (lo, hi):
                if not math.isfinite(s):
                    continue
                v = np.zeros(c.n_directions)
                v[k] = s
                e = c.at(v)
                if e is not None:     # construction validates every parameter against its bounds
                    assert all(p.lower <= p.value <= p.upper for p in e.parameters())


def test_dx_ds_is_the_derivative_of_the_internal_coordinate(cands):
    a = cands["mass@knuckle.hub"].directions[0][0]
    # amount rule on a log-scale parameter: x = ln(s a), dx/ds = 1/s
    assert a.dx_ds(2.0) == pytest.approx(0.5, rel=1e-6)
    b = cands["pressure_law"].directions[0][0]          # the gain
    # offset rule on a lin-scale parameter: x = v / range, dv/ds = 0.05 range
    assert b.dx_ds(0.0) == pytest.approx(0.05, rel=1e-6)


def test_an_unknown_candidate_is_named_with_the_choices():
    with pytest.raises(InputError, match=r"--candidates: must name candidates of rig 'thesis', got \['mass@nowhere'\]; "
                                         r"choose from \["):
        select_candidates(load_rig("thesis"), ["mass@nowhere"])
