"""The modal search: the stick state's eigen-analysis, a candidate's modes along its whole range by
continuation, against exact compiles (synthetic truth: the compiled rig itself)."""
from __future__ import annotations

import numpy as np
import pytest

from calib.data.features import FRF_CHANNELS
from calib.gap import modal as MD
from calib.gap.candidates import select_candidates
from model.rig.modes import complex_modes, mac
from model.rig.spec.load import load_rig


@pytest.fixture(scope="module")
def spec():
    return load_rig("thesis", "thesis-calibrated")


@pytest.fixture(scope="module")
def projection(spec):
    return MD.ods_projection(spec)


def test_ods_projection_reads_each_channel_along_its_axis(spec, projection):
    names = [f"{s}.{a}" for s in spec.sensors for a in "xyz"]
    for i, ch in enumerate(FRF_CHANNELS):
        row = np.zeros(len(names))
        row[names.index(f"{ch[:-1]}.{ch[-1]}")] = 1.0          # global axes, measured along them
        np.testing.assert_allclose(projection[i], row, atol=1e-15)
    turned = MD.ods_projection(spec, {"a1x": (0.0, 0.0, 1.0)})   # a sensor mounted turned: reads z
    assert turned[0, names.index("a1.z")] == pytest.approx(1.0)


def test_truncated_eigenproblem_matches_the_full_one_on_the_lightly_damped_modes(spec, projection):
    from model.rig.compile import compile_rig

    m = compile_rig(spec)
    got = MD.stick_eigenmodes(m, projection)
    lam, _ = complex_modes(m.stick)
    lam = lam[lam.imag > 0]
    f = np.abs(lam) / (2 * np.pi)
    z = -lam.real / np.abs(lam)
    ref = np.sort(f[(f > 15) & (f < 220) & (z < 0.1)])
    mine = np.sort(got.frequency[(got.frequency > 15) & (got.frequency < 220) & (got.damping < 0.1)])
    # the basis of undamped modes below 2 kHz: 4e-5 measured (module docstring); 1e-4 leaves room for BLAS
    np.testing.assert_allclose(mine, ref, rtol=1e-4)


def test_a_mass_curve_follows_each_mode_and_interpolates_to_the_exact_modes(spec, projection):
    c = next(x for x in select_candidates(spec) if x.name == "mass@knuckle.hub")
    cur = MD.modal_curve(spec, c, 0, projection)
    assert cur.log_grid and not cur.failures
    null = MD.null_modes(spec, projection)
    # at the physical lower end (1 g) the tracks are the baseline's modes: 1 g on the knuckle's 8.5 kg moves
    # a mode by at most half the mass ratio, 6e-5
    for j, t in cur.null_tracks.items():
        assert cur.predict(t, 1e-3 / 0.8)[0] == pytest.approx(null.frequency[j], rel=6e-5)
    for s in (0.37, 2.9):                          # 0.3 kg and 2.3 kg: between grid points
        exact = MD.exact_modes(spec, c, [s], projection)
        for j, t in cur.null_tracks.items():
            f, _ = cur.predict(t, s)
            if not 20 < null.frequency[j] < 200 or not np.isfinite(f):
                continue
            # the exact mode nearest in shape to the track's shape at the nearest grid point
            k = int(np.argmax([mac(cur.tracks[t].shape_at(cur.u_of(s)), sh) for sh in exact.ods_shape]))
            # cubic spline of ln f on ~0.4-wide steps of ln s: 1e-4 (the measured is a few 1e-6)
            assert f == pytest.approx(exact.frequency[k], rel=1e-4), (s, j)
    # the added mass lowers every mode it moves (a mass never stiffens)
    t_a = cur.null_tracks[int(np.argmin(np.abs(null.frequency - 31.5)))]
    assert cur.predict(t_a, 20.0)[0] < cur.predict(t_a, 0.01)[0] * 0.9
