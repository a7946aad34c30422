"""Parametric study of Fig. 2.7: honest verdicts on the printed 3-DOF, closed-form period on the SDOF."""
from __future__ import annotations

import math

import pytest

from core.errors import InputError
from model.reference import SDOF_CASE_A_SWITCH, THESIS_3DOF_FRICTION, SdofParameters, ThreeDofParameters
from model.stability.study import parametric_study



def test_printed_three_dof_reports_no_sustained_stick_slip_for_the_suspension_factors():
    # Octave reference README (tests/data/octave_3dof): as printed the disc runs away after the ramp,
    # no stick in [0.3, 1] s. The study must say so and give no frequency.
    study = parametric_study(ThreeDofParameters(), "k2", [1, 2], THESIS_3DOF_FRICTION, 1.0, v_rel0=1e-3)
    assert study.parameter == "k3" and study.phase_dof == "x3"
    assert [c.value for c in study.cases] == [3.0e6, 6.0e6]  # Appendix B: k3 = 3000 * 1000 N/m
    doc = study.summary()
    for case, row in zip(study.cases, doc["cases"]):
        assert case.sustained is False
        assert case.verdict.startswith("no sustained stick-slip")
        assert case.n_stick_onsets_after_transient == 0
        assert row["frequency_hz"] is None
        # the run did stick-slip during the ramp (Octave: three slips before 0.25 s): the data is real
        assert case.stick[case.t < 0.25].any() and not case.stick[case.t >= 0.3].any()
        assert case.phase_position.shape == case.v_rel.shape == case.t.shape
        # linearized on the falling branch the sliding state is unstable (flutter and a real divergence)
        assert case.max_real_part > 0 and len(case.unstable_eigenvalues) >= 2


def test_sdof_switch_law_study_counts_closed_form_cycles():
    # Closed form of the switch-model period (issue 2 acceptance): T = 2D/v + (2 pi - 2 atan(D w / v)) / w,
    # D = (mu_s - mu_k) N / k, w = sqrt(k/m); thesis SDOF: v = 1 m/s, m = 2 kg, N = 10 kN.
    p = SdofParameters()
    factors = [1.0, 4.0]
    study = parametric_study(p, "k", factors, SDOF_CASE_A_SWITCH, 2.0, transient=0.5)
    for factor, case in zip(factors, study.cases):
        k = factor * p.k
        D = (SDOF_CASE_A_SWITCH.mu_s - SDOF_CASE_A_SWITCH.mu_k) * p.N / k
        w = math.sqrt(k / p.m)
        period = 2 * D / p.v + (2 * math.pi - 2 * math.atan(D * w / p.v)) / w
        assert case.sustained is True
        # event times are root-found; the analysis interpolates at its tolerance: 1e-3 relative
        assert case.stickslip.frequency_hz == pytest.approx(1 / period, rel=1e-3)
        # onsets in the 1.5 s window: the window length over the period, give or take one partial cycle
        assert abs(case.n_stick_onsets_after_transient - 1.5 / period) <= 1


def test_study_inputs_are_checked():
    with pytest.raises(InputError, match="parameter 'k9'"):
        parametric_study(ThreeDofParameters(), "k9", [1], THESIS_3DOF_FRICTION, 1.0)
    with pytest.raises(InputError, match=r"factors: must be finite numbers > 0, got \[1.0, -2.0\]"):
        parametric_study(ThreeDofParameters(), "c2", [1, -2], THESIS_3DOF_FRICTION, 1.0)
    with pytest.raises(InputError, match="base_params: must be SdofParameters or ThreeDofParameters"):
        parametric_study({"k": 1.0}, "k", [1], THESIS_3DOF_FRICTION, 1.0)
