"""ERA free-decay poles and their clustering against decays with known modes."""
from __future__ import annotations

import numpy as np
import pytest

from signals.era import cluster_modes, free_decay_poles

DT = 1 / 1250.0
# synthetic truth: two modes, 31.5 Hz / 0.6 % and 48.9 Hz / 1.3 % (the rig's stick modes A and B)
MODES = ((31.5, 0.006), (48.9, 0.013))


def decay(n=300, phase=0.0, noise=0.0, seed=0):
    t = np.arange(n) * DT
    shapes = np.array([[1.0, 0.5, -0.3, 0.2], [0.2, -1.0, 0.4, 0.7]])
    y = np.zeros((n, 4))
    for (f, z), s in zip(MODES, shapes):
        w = 2 * np.pi * f
        y += np.outer(np.exp(-z * w * t) * np.cos(w * np.sqrt(1 - z * z) * t + phase), s)
    return y + noise * np.random.default_rng(seed).normal(size=y.shape)


def test_exact_decay_gives_the_poles():
    lam, shapes = free_decay_poles(decay(), DT, order=4, rows=10)
    f = np.sort(np.abs(lam) / (2 * np.pi))
    z = (-lam.real / np.abs(lam))[np.argsort(np.abs(lam))]
    # noise-free sum of two damped sines is exactly order 4: the realisation is exact to round-off
    assert f == pytest.approx([31.5, 48.9], rel=1e-8)
    assert z == pytest.approx([0.006, 0.013], rel=1e-6)
    assert shapes.shape == (4, 2)


def test_clusters_keep_consistent_modes_and_drop_computational_poles():
    windows = [free_decay_poles(decay(phase=0.7 * k, noise=1e-3, seed=k), DT, order=12, rows=15) for k in range(8)]
    found = cluster_modes(windows, f_min=15, f_max=220)
    f = sorted(m.frequency_hz for m in found)
    # 1e-3 noise on unit decays over 0.24 s: each window's pole to ~1e-4 relative; spurious poles of
    # the order-12 realisation do not repeat within 1 % across windows
    assert len(f) == 2
    assert f == pytest.approx([31.5, 48.9], rel=1e-3)
    assert all(m.fraction == 1.0 for m in found)
