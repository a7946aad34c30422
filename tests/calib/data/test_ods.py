"""ODS on synthetic datasets with known modes; rigid planar fit on exact rigid motions."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.build import build_dataset, default_channels
from calib.data.channels import ILLUSTRATIVE_POSITIONS_M, ODS_SENSORS
from calib.data.dataset import OperatingCondition, save_dataset, load_dataset
from calib.data.frf import frf_resonances
from calib.data.ods import animation_frames, fit_planar_motion, mac, operating_deflection_shape
from calib.data.processing import stick_slip_from_rod_force


def test_two_known_modes_are_recovered(synthetic_run):
    ds, truth = synthetic_run
    frf = frf_resonances(ds)
    found = [p.frequency_hz for p in frf.peaks]
    for mode in truth.modes:
        # resonance from the F -> acceleration H1 FRF: within its resolution (0.38 Hz)
        nearest = min(found, key=lambda f: abs(f - mode.frequency_hz))
        assert abs(nearest - mode.frequency_hz) <= frf.resolution_hz, (mode.name, found)
        # ODS at that frequency (nearest bin of the 6 s record, 0.17 Hz): the truth's shape at a1..a8
        ods = operating_deflection_shape(ds, nearest)
        assert abs(ods.frequency_hz - mode.frequency_hz) <= frf.resolution_hz
        assert mac(ods.displacement, mode.shape[:8]) > 0.99
    a = operating_deflection_shape(ds, truth.modes[0].frequency_hz)
    b = operating_deflection_shape(ds, truth.modes[1].frequency_hz)
    assert a.motion.kind == "translational" and a.motion.pivot is None
    assert b.motion.kind == "rotational" and b.motion.plane == ("x", "z")
    # generator's pivot (1.62, 0.36) m; the 25 Hz mode leaks into the 41 Hz ODS (MAC 0.999):
    # the pivot moves by a few cm at most
    np.testing.assert_allclose(b.motion.pivot, (1.62, 0.36), atol=0.03)


def test_stick_slip_round_trip_through_disk(synthetic_run, tmp_path):
    ds, truth = synthetic_run
    back = load_dataset(save_dataset(ds, tmp_path / "run").parent)
    r = stick_slip_from_rod_force(back)
    assert r.has_stick_slip
    # within the spectral resolution of the record (1/6 s = 0.17 Hz); in fact far closer,
    # the drops are timed to sub-sample accuracy and only the first cycle is left out
    assert abs(r.frequency_hz - truth.stick_slip_frequency_hz) <= 1.0 / ds.duration
    assert r.frequency_hz == pytest.approx(truth.stick_slip_frequency_hz, rel=0.01)
    # stick:slip 9:1 by construction (stick_fraction 0.9); trough and peak are sampled maxima
    # of a ramp with 1 N noise (+-1 sample on a 29 ms slip = 0.3 %) and periods jitter 2 %: 5 %
    assert r.stick_slip_ratio == pytest.approx(9.0, rel=0.05)


def _rigid_dataset(shape_fn, freq=30.0, directions=None):
    """Pure sinusoidal motion of a1..a9 at ``freq`` with displacement shape (9, 3) m."""
    fs, n = 12500.0, 12500
    t = np.arange(n) / fs
    shape = shape_fn(np.array([ILLUSTRATIVE_POSITIONS_M[f"a{i}"] for i in range(1, 10)]))
    w = 2 * np.pi * freq
    acc = -(w ** 2) * shape.reshape(1, 27) * np.cos(w * t)[:, None]
    chans = default_channels(directions=directions)
    sensed = np.column_stack([acc[:, 3 * (j // 3):3 * (j // 3) + 3] @ chans[j].direction for j in range(27)])
    signals = np.column_stack([sensed, np.full(n, 8e5), np.zeros(n), np.zeros(n)])
    return build_dataset(signals, sample_rate=fs, condition=OperatingCondition(8e5, 4e-3), channels=chans), shape


def test_pure_rotation_gives_the_pivot_exactly():
    pivot = np.array([1.55, 0.42])     # (x, z) m
    theta = 1e-4                       # rad

    def shape(p):
        u = np.zeros((9, 3))
        u[:, 0] = -theta * (p[:, 2] - pivot[1])
        u[:, 2] = theta * (p[:, 0] - pivot[0])
        return u

    ds, truth = _rigid_dataset(shape)
    ods = operating_deflection_shape(ds, 30.0, band=None)
    # closed form: the shape is exactly rigid, on a bin: pivot to round-off of the fit
    np.testing.assert_allclose(ods.motion.pivot, pivot, atol=1e-6)
    assert abs(ods.motion.rotation) == pytest.approx(theta, rel=1e-5)   # 1e-5: Hann leakage, see processing
    assert ods.motion.rigid_fraction == pytest.approx(1.0, abs=1e-9)
    assert mac(ods.displacement, truth[:8]) == pytest.approx(1.0, abs=1e-9)
    assert ods.complexity < 1e-9


def test_skewed_and_flipped_sensors_give_the_same_rig_frame_shape():
    c, s = np.cos(0.3), np.sin(0.3)
    skew = {"a2x": (c, s, 0.0), "a2y": (-s, c, 0.0), "a3x": (-1.0, 0.0, 0.0), "a4z": (0.0, 0.0, -1.0)}

    def shape(p):
        u = np.zeros((9, 3))
        u[:, 0], u[:, 1] = 1e-5, 2e-6 * (p[:, 0] - 1.5)
        return u

    plain, truth = _rigid_dataset(shape)
    skewed, _ = _rigid_dataset(shape, directions=skew)
    a = operating_deflection_shape(plain, 30.0, band=None)
    b = operating_deflection_shape(skewed, 30.0, band=None)
    np.testing.assert_allclose(b.displacement, a.displacement, atol=1e-12)
    assert a.motion.kind == "translational"
    # u = A/(j w)^2: the displacement amplitude 1e-5 m comes back from the acceleration
    assert np.abs(a.displacement[:, 0]) == pytest.approx(np.full(8, 1e-5), rel=1e-5)


def test_planar_fit_classifies_by_rotation_ratio():
    p = np.array([ILLUSTRATIVE_POSITIONS_M[s] for s in ODS_SENSORS])
    u = np.zeros_like(p)
    u[:, 0] = 1.0
    assert fit_planar_motion(p, u, plane=("x", "z")).kind == "translational"
    u[:, 0] = -(p[:, 2] - p[:, 2].mean())
    u[:, 2] = p[:, 0] - p[:, 0].mean()
    m = fit_planar_motion(p, u, plane=("x", "z"))
    assert m.kind == "rotational" and m.rotation == pytest.approx(1.0)
    np.testing.assert_allclose(m.pivot, p.mean(axis=0)[[0, 2]], atol=1e-12)


def test_animation_frames_span_one_period(synthetic_run):
    ds, truth = synthetic_run
    ods = operating_deflection_shape(ds, 41.0)
    frames = animation_frames(ods, n_frames=12)
    assert frames.shape == (12, 8, 3)
    # half a period later every sensor is mirrored about its rest position
    np.testing.assert_allclose(frames[6] - ods.positions, -(frames[0] - ods.positions), atol=1e-12)
