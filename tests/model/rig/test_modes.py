"""Complex modes: closed forms, filtering, A/B labels, MAC tracking, the thesis anchor."""
from types import SimpleNamespace

import numpy as np
import pytest

from core.errors import EvaluationFailure, InputError
from model.rig.compile import compile_rig
from model.rig.modes import complex_modes, mac, modes, track


def test_single_dof_eigenvalue_is_the_closed_form():
    m, k, c = 2.0, 8.0e4, 40.0
    lam, _ = complex_modes(SimpleNamespace(n=1, M=np.array([[m]]), K=np.array([[k]]), C=np.array([[c]])))
    lam = lam[lam.imag > 0][0]
    # |lambda| = sqrt(k/m), zeta = c / (2 sqrt(k m))
    assert abs(lam) == pytest.approx(np.sqrt(k / m), rel=1e-12)
    assert -lam.real / abs(lam) == pytest.approx(c / (2 * np.sqrt(k * m)), rel=1e-12)


def test_mac_is_one_for_scaled_shapes_and_zero_for_orthogonal_ones():
    a = np.array([1.0, 2.0, 3.0 + 1j])
    assert mac(a, (2 - 3j) * a) == pytest.approx(1.0)
    assert mac(np.array([1.0, 0.0]), np.array([0.0, 1.0])) == 0.0


def test_stick_modes_are_filtered_and_labelled(model_calibrated):
    r = modes(model_calibrated)
    assert r.n_overdamped > 0                                  # pad normal damping, suspension damper, beta*K
    assert all(0 <= m.damping_ratio < 1 and m.frequency_hz >= 1.0 for m in r.modes)
    f = [m.frequency_hz for m in r.modes]
    assert f == sorted(f)
    a, b = r.labelled("A"), r.labelled("B")
    assert a.label == "A" and b.label == "B" and a.frequency_hz < b.frequency_hz
    assert a.translation_score > 0.8 and b.rotation_score > 0.5
    # B turns about a pivot inside the corner (within 0.3 m of the wheel centre, Fig. 4.6 marks one)
    assert np.hypot(b.pivot[0], b.pivot[2]) < 0.3


def test_anchor_modes_A_and_B_within_5_percent_of_the_thesis(model_calibrated):
    # Table 6.1: ADAMS mode 17 (ODS mode A) 31.07 Hz, mode 19 (ODS mode B) 49.36 Hz with the Table 6.2
    # bushings; the rig file's estimates were fitted for this (5 % is the acceptance band)
    r = modes(model_calibrated)
    assert r.labelled("A").frequency_hz == pytest.approx(31.07, rel=0.05)
    assert r.labelled("B").frequency_hz == pytest.approx(49.36, rel=0.05)


def test_nominal_bushings_raise_the_modes(model_nominal, model_calibrated):
    # sec. 6.3: with the nominal (Table 5.4) bushings the modes were "skewed upward in frequency"
    rn, rc = modes(model_nominal), modes(model_calibrated)
    for k in ("A", "B"):
        t = track(rn, rc.labelled(k).shape, threshold=0.6)
        assert t.mode.frequency_hz > rc.labelled(k).frequency_hz


def test_tracking_follows_a_mode_and_refuses_a_lost_one(spec_calibrated, model_calibrated):
    r = modes(model_calibrated)
    a = r.labelled("A")
    stiffer = modes(compile_rig(spec_calibrated, {"bushing.B3.k.z": "1200 N/mm"}))
    t = track(stiffer, a.shape)
    assert t.mac > 0.95 and t.mode.frequency_hz > a.frequency_hz   # B3 axial is A's main spring here
    # a shape no mode has: the disc-edge lateral channel only
    odd = np.zeros(len(r.channels), complex)
    odd[r.channels.index("a9.y")] = 1.0
    with pytest.raises(EvaluationFailure, match="below the threshold 0.99"):
        track(r, odd, threshold=0.99)
    with pytest.raises(InputError):
        track(r, odd[:5])


def test_locking_the_pads_can_only_raise_frequencies(model_calibrated):
    # stick = free + tangential locks: by constraint interlacing the k-th undamped frequency of the
    # stick state is >= the k-th of the free state; the slip state keeps the disc free of the caliper
    import scipy.linalg as sla
    f_free = np.sqrt(sla.eigh(model_calibrated.free.K, model_calibrated.free.M, eigvals_only=True))
    f_stick = np.sqrt(sla.eigh(model_calibrated.stick.K, model_calibrated.stick.M, eigvals_only=True))
    assert np.all(f_stick >= f_free[:len(f_stick)] * (1 - 1e-9))
    assert f_stick[:10].sum() > f_free[:10].sum()
    rs = modes(model_calibrated, "slip")
    assert rs.labelled("A").frequency_hz != modes(model_calibrated).labelled("A").frequency_hz
    with pytest.raises(InputError):
        modes(model_calibrated, "sliding")
