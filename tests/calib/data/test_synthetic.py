"""Synthetic generator: seeded, truthful stick-slip, modes where they were put."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.synthetic import Mode, generate_synthetic
from core.errors import InputError


def test_same_seed_same_dataset_other_seed_other_noise():
    a, ta = generate_synthetic(seed=5, duration=1.0)
    b, tb = generate_synthetic(seed=5, duration=1.0)
    c, _ = generate_synthetic(seed=6, duration=1.0)
    np.testing.assert_array_equal(a.signals, b.signals)
    np.testing.assert_array_equal(ta.periods_s, tb.periods_s)
    assert not np.array_equal(a.signals, c.signals)


def test_no_jitter_gives_the_nominal_frequency_and_a_single_mode_rings_at_its_frequency():
    shape = np.zeros((9, 3))
    shape[:, 1] = 1.0
    ds, truth = generate_synthetic((Mode(60.0, 0.01, shape, 0.01, "y"),), stick_slip_frequency=4.0,
                                   period_jitter=0.0, duration=3.0)
    assert truth.stick_slip_frequency_hz == pytest.approx(4.0, rel=1e-12)
    np.testing.assert_allclose(np.diff(truth.drop_times_s), 0.25, rtol=1e-12)
    # free ringing after a drop: zero crossings of a1y 1/(2 f_d) apart, f_d = 60 sqrt(1 - 0.01^2)
    t, y = ds.time, ds.column("a1y")
    seg = (t > truth.drop_times_s[3] + 0.03) & (t < truth.drop_times_s[3] + 0.2)
    ys, ts = y[seg], t[seg]
    i = np.flatnonzero(np.sign(ys[:-1]) != np.sign(ys[1:]))
    tz = ts[i] - ys[i] * (ts[i + 1] - ts[i]) / (ys[i + 1] - ys[i])
    # noise 0.02 m/s^2 on a ring of several m/s^2 and the 10 Hz AC high-pass: 0.5 %
    assert 0.5 / np.mean(np.diff(tz)) == pytest.approx(60.0 * np.sqrt(1 - 1e-4), rel=5e-3)
    # x and z stay at noise level: the shape only moves y
    assert np.std(ds.column("a1x")) < 0.03


def test_generator_input_errors():
    with pytest.raises(InputError, match=r"mode 'bad' shape: must be \(9, 3\) at a1..a9"):
        generate_synthetic((Mode(25.0, 0.01, np.zeros((8, 3)), 0.01, "bad"),))
    with pytest.raises(InputError, match="stick_fraction: must be in"):
        generate_synthetic(stick_fraction=1.2)
