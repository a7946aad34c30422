"""A candidate's fit over its range and the review findings of issue 16 item 9, each against a
problem with a known answer."""
from __future__ import annotations

import math

import numpy as np
import pytest

from calib.gap import likelihood as LK
from calib.gap.candidates import select_candidates
from calib.gap.compare import Row, decisive
from calib.gap.fit import Emulator, build_layout
from calib.gap.search import CandidateModel, ModalLinks, Predictor, fit, null_evidence, time_emulator
from model.rig.spec.load import load_rig


@pytest.fixture(scope="module")
def pressure_law():
    return next(c for c in select_candidates(load_rig("thesis")) if c.name == "pressure_law")


def _rows(measured, base, noise):
    return [Row("peak_rod_force", f"c{i}", "F", "peak_rod_force@F", "N", m, b, noise, (m - b) / noise, False, noise, 0.0,
                noise) for i, (m, b) in enumerate(zip(measured, base))]


def _setup(pressure_law, slope, s_true, J=None):
    """Four conditions of one row each, linear in the gain direction: values = base + slope * s."""
    base = np.array([1000.0, 1200.0, 1400.0, 1600.0])
    meas = base + slope * s_true
    rows = _rows(meas, base, 2.0)
    lay = build_layout(rows, {})
    C = np.linalg.inv(lay.W) @ np.linalg.inv(lay.W).T
    disc = LK.make_discrepancy(C, np.diag(np.full(4, 1e-6)))
    pred = Predictor("train", lay.entries, base, ModalLinks({}, {}, {}, {}), J)
    em = time_emulator(2, base, 3)
    for s in (-4.0, -1.5, 1.5, 4.0):
        em.add([s, 0.0], base + slope * s, 1.0)
    return lay, disc, pred, CandidateModel(pressure_law, [None, None], {"train": em})


def test_the_fit_point_and_its_interval_are_one_point(pressure_law):
    """Issue 16 item 9: 'the refit's final point is the minimum over noisy single runs with an interval from
    another point'. Linear truth at s = 1.3 (noise 2 N on a 10 N/s slope): the optimum is 1.3 and the
    Laplace sd is the curvature's at that point (the tau prior's lower end adds 1e-6: negligible)."""
    lay, disc, pred, model = _setup(pressure_law, np.array([10.0, 12.0, 14.0, 16.0]), 1.3)
    f = fit(model, pred, lay, disc)
    assert f.s[0] == pytest.approx(1.3, abs=1e-3)
    J = np.array([10.0, 12.0, 14.0, 16.0]) / 2.0
    assert f.sd_s[0] == pytest.approx(1.0 / math.sqrt(J @ J), rel=0.05)
    # the second direction (the offset) has runs only at 0: fixed, no Occam factor, no reward
    assert f.s[1] == 0.0 and not np.isfinite(f.sd_s[1])


def test_a_candidate_that_cannot_move_the_rows_scores_as_the_baseline_with_calibrated_parameters(pressure_law):
    """Issue 16 item 9: 'the baseline's chi-square omits its prior term while candidates pay theirs'. A
    calibrated parameter (sensitivity 8 N per ln) that the data want; a candidate whose runs change nothing:
    the two evidences are the same model and must agree (both marginalize the calibrated shift with its
    prior), and the fitted shift is kept with the candidate (its confirmation runs use it)."""
    base = np.array([1000.0, 1200.0, 1400.0, 1600.0])
    Jy = np.full((4, 1), 8.0)
    lay, disc, pred, _ = _setup(pressure_law, np.zeros(4), 0.0, Jy)
    lay = build_layout(_rows(base + 8.0 * 0.1, base, 2.0), {})
    flat = time_emulator(2, base, 3)
    for s in (-4.0, -1.5, 1.5, 4.0):
        flat.add([s, 0.0], base, 1.0)
    model = CandidateModel(pressure_law, [None, None], {"train": flat})
    sigma = np.array([math.log(1.25)])
    f = fit(model, pred, lay, disc, sigma)
    e_null, y_null = null_evidence(pred, lay, disc, sigma)
    # the posterior mean of a linear-Gaussian shift: 0.1 x 64 / (64 + 1 / ln(1.25)^2) (4 rows at J/sigma = 4)
    assert f.y[0] == pytest.approx(y_null[0], abs=1e-4)
    assert f.y[0] == pytest.approx(0.1 * 64 / (64 + 1 / math.log(1.25) ** 2), rel=1e-3)
    # the candidate's direction is flat (no curvature: neither reward nor penalty); its Occam in y is the baseline's
    assert f.log_evidence == pytest.approx(e_null, abs=0.05)


def test_the_emulator_survives_runs_that_do_not_move_a_feature():
    """Issue 16 item 9: 'the refit can crash with LinAlgError: Singular matrix in the emulator's coefficients
    when the screening runs barely move the features'. Repeated points and constant features: the
    minimum-norm least squares keeps the unresolved terms at 0."""
    em = Emulator(2)
    for s in ([0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 0.0]):
        em.add(s, np.array([5.0, 5.0 + s[0]]), 1.0)
    coef = em.coefficients()
    assert np.all(np.isfinite(coef))
    assert em.predict(coef, [0.5, 3.0]) == pytest.approx([5.0, 5.5], abs=1e-6)


def test_the_candidates_rows_are_held_to_the_baselines_uncertainty(pressure_law):
    """Issue 16 item 9: 'a candidate that makes runs more irregular gets a looser test'. The fit's z is on
    the layout's (the baseline's) sigma, whatever the candidate's own spread: here 2 N per row."""
    lay, disc, pred, model = _setup(pressure_law, np.array([10.0, 12.0, 14.0, 16.0]), 1.3)
    f = fit(model, pred, lay, disc)
    v = pred.values(model, f.s)
    np.testing.assert_allclose(f.z, (lay.measured - v) / 2.0, rtol=1e-12)


def test_the_stick_mode_mac_is_no_gaussian_row():
    """Issue 16 item 9: 'the measured MAC is fixed at 1 with sigma 0 (one-sided row fitted as Gaussian)'."""
    rows = [Row("stick_mode_mac", "c", "ERA", "stick_mode_mac@ERA#0", "", 1.0, 0.97, 1e-3, 30.0),
            Row("stick_mode_frequency", "c", "ERA", "stick_mode_frequency@ERA#0", "Hz", 31.0, 31.5, 0.01, -50.0)]
    assert [r.feature for r in decisive(rows)] == ["stick_mode_frequency"]


def test_shrink_is_scored_on_the_quantities_the_training_gap_chose():
    """Issue 16 item 9: 'shrink picks its rows on the same data'. The held-out rows scored are those whose
    quantity (key; a mode by its frequency) the training gap test found, not those the held-out data flag."""
    from calib.gap.diagnose import _gap_rows, shrink
    from calib.gap.fit import _floor_group

    train = [Row("stick_mode_frequency", "t", "ERA", "stick_mode_frequency@ERA#0", "Hz", 31.0, 31.5, 0.01, -50.0),
             Row("peak_rod_force", "t", "F", "peak_rod_force@F", "N", 1000.0, 1001.0, 2.0, -0.5)]
    held = [Row("stick_mode_frequency", "h", "ERA", "stick_mode_frequency@ERA#2", "Hz", 31.1, 31.6, 0.01, -50.0),
            Row("peak_rod_force", "h", "F", "peak_rod_force@F", "N", 1100.0, 1120.0, 2.0, -10.0)]
    groups = {_floor_group(train, 0)}          # only the mode was significant in training
    sel = _gap_rows(held, groups)
    assert list(sel) == [0]                    # the same mode at the held-out condition, not the force row
    assert shrink(np.array([-50.0]), np.array([-5.0])) == pytest.approx(1 - math.sqrt(24 / 2499))
    assert shrink(np.array([0.5]), np.array([3.0])) is None          # within the noise: no gap to close
