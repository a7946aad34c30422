"""The anchor fit recovers known values from synthetic targets (synthetic truth)."""
import pytest

from model.rig.anchor import anchor_frequencies, fit_anchor


def test_fit_recovers_synthetic_truth(spec_calibrated):
    truth = {"body.disc.mass": 13.0, "body.disc.inertia.yy": 0.26}
    targets, _, _ = anchor_frequencies(spec_calibrated, truth)
    fit = fit_anchor(spec_calibrated, list(truth), [8.0, 0.12], [20.0, 0.4], targets=targets, prior=0.0,
                     max_nfev=12, jac="2-point")
    # two frequencies, two parameters, no prior: the truth is the unique solution near the start;
    # 0.5 % covers the 2-point Jacobian's truncation in a dozen evaluations
    for path, value in truth.items():
        assert fit.values[path] == pytest.approx(value, rel=5e-3)
    assert fit.success and min(fit.macs.values()) > 0.9
