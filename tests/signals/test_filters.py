"""Filters designed once: the same numbers as scipy's own calls (the path before issue 19)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from signals.filters import butter_sos, decimate


@pytest.mark.parametrize("q", [1, 6, 10])
def test_decimate_is_resample_poly_bit_for_bit(q):
    x = np.random.default_rng(q).normal(size=(7501, 5))
    expected = x if q == 1 else signal.resample_poly(x, 1, q, axis=0)
    # the same FIR (resample_poly's default design) run along a contiguous copy: identical samples
    assert np.array_equal(decimate(x, q), expected)


def test_decimate_keeps_trailing_axes_and_one_dimensional_records():
    x = np.random.default_rng(1).normal(size=(1000, 2, 3))
    y = decimate(x, 4)
    assert y.shape == (250, 2, 3)
    assert np.array_equal(y[:, 1, 2], signal.resample_poly(x[:, 1, 2], 1, 4))
    assert np.array_equal(decimate(x[:, 0, 0], 4), signal.resample_poly(x[:, 0, 0], 1, 4))


def test_butter_sections_are_scipy_s_and_writable_copies():
    a = butter_sos(4, (12.0, 264.0), "bandpass", 1250.0)
    assert np.array_equal(a, signal.butter(4, [12.0, 264.0], btype="bandpass", fs=1250.0, output="sos"))
    a[0, 0] = 99.0    # the caller's copy: the cached design is not changed by it
    assert butter_sos(4, (12.0, 264.0), "bandpass", 1250.0)[0, 0] != 99.0
    assert np.array_equal(butter_sos(1, 10.0, "highpass", 12500.0),
                          signal.butter(1, 10.0, btype="highpass", fs=12500.0, output="sos"))
