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


def reference_poles(y, dt, order, rows):
    """The ERA before issue 19, kept as the reference (signals/era.py at commit aebe2d2): the full SVD of
    the block Hankel matrix, ``order`` singular values kept."""
    y = np.asarray(y, float)
    n, m = y.shape
    cols = n - rows - 1
    H0 = np.vstack([y[i:i + cols].T for i in range(rows)])
    H1 = np.vstack([y[i + 1:i + 1 + cols].T for i in range(rows)])
    U, s, Vt = np.linalg.svd(H0, full_matrices=False)
    U, s, Vt = U[:, :order], s[:order], Vt[:order]
    keep = s > s[0] * 1e-12
    U, s, Vt = U[:, keep], s[keep], Vt[keep]
    r = 1.0 / np.sqrt(s)
    A = (r[:, None] * (U.T @ H1 @ Vt.T)) * r[None, :]
    C = (U * np.sqrt(s)[None, :])[:m]
    mu, V = np.linalg.eig(A)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.log(mu.astype(complex)) / dt
    upper = lam.imag > 0
    return lam[upper], (C @ V)[:, upper]


def assert_same_poles(y, dt, order, rows, rel=1e-6):
    """Every pole of the reference has one of the new path within ``rel`` (relative), shapes parallel."""
    ref, ref_shapes = reference_poles(y, dt, order, rows)
    new, new_shapes = free_decay_poles(y, dt, order, rows)
    assert new.size == ref.size
    for i, lam in enumerate(ref):
        j = int(np.argmin(np.abs(new - lam)))
        assert abs(new[j] - lam) <= rel * abs(lam)
        u, v = ref_shapes[:, i], new_shapes[:, j]
        assert abs(np.vdot(u, v)) ** 2 / (np.vdot(u, u).real * np.vdot(v, v).real) == pytest.approx(1.0, abs=1e-9)


def rig_like_decay(seed, n=240, channels=24, noise=0.02):
    """Four modes at 24 channels (the rig's stick modes A, B and two more) with sensor noise, as the
    stick windows the features see (1250 Hz, order 30, 15 block rows)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    y = np.zeros((n, channels))
    for f, z in ((31.5, 0.006), (48.9, 0.013), (83.0, 0.02), (142.0, 0.015)):
        w = 2 * np.pi * f
        y += np.outer(np.exp(-z * w * t) * np.cos(w * np.sqrt(1 - z * z) * t + rng.uniform(0, 6)),
                      rng.normal(size=channels))
    return y + noise * rng.normal(size=y.shape)


@pytest.mark.parametrize("seed", range(6))
def test_the_gram_path_gives_the_poles_of_the_full_svd(seed):
    # acceptance of issue 19: within 1e-6 relative of the SVD path for every pole, computational ones
    # included (measured: <= 3e-8 here and on the 47 stick windows of four 6 s rig datasets)
    assert_same_poles(rig_like_decay(seed), DT, order=30, rows=15)


def test_longer_windows_use_the_row_gram_and_agree_too():
    # 700 samples: cols 684 > rows * channels = 360, the Gram of H0 H0^T is the smaller one
    assert_same_poles(rig_like_decay(9, n=700), DT, order=30, rows=15)


def test_an_exactly_low_order_decay_falls_back_to_the_svd():
    # noise-free: 4 states, asked for 8 -> the kept singular values span ~1e-16 (beyond GRAM_MIN_RATIO);
    # the Gram's eigenvalues there are round-off, so the SVD path is taken and gives its exact answer
    from signals.era import GRAM_MIN_RATIO, _gram_realisation

    y = decay()
    assert _gram_realisation(y, 8, 10, y.shape[0] - 11) is None and GRAM_MIN_RATIO > 1e-8
    lam, _ = free_decay_poles(y, DT, order=8, rows=10)
    ref, _ = reference_poles(y, DT, order=8, rows=10)
    assert np.array_equal(np.sort_complex(lam), np.sort_complex(ref))
