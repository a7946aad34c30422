"""The eq. 5.2 rig run by exponential collocation (model/rig/sim/expo.py), the default for AdamsStepLaw,
against CVODES (today's path, ``solver="cvodes"``) and a 100x tighter CVODES reference."""
from __future__ import annotations

import numpy as np
import pytest

from core.errors import InputError
from model.friction import ExponentialLaw
from model.rig.sim.analysis import gross_slips, stick_slip
from model.rig.sim.reduce import reduce_rig
from model.rig.sim.simulate import simulate_rig
from model.rig.sim.smooth import SmoothEquations


@pytest.fixture(scope="module")
def reduced(model_calibrated):
    return reduce_rig(model_calibrated, 400.0)


@pytest.fixture(scope="module")
def first_slip(model_calibrated, reduced):
    """0.3 s of the thesis-calibrated rig (8 bar, 4 mm/s) from the static state: the wire loads the pads
    and they break away once (gross slip onset 0.2744 s); exponential, cvodes and the reference."""
    run = lambda **kw: simulate_rig(model_calibrated, 0.3, reduced=reduced, **kw)  # noqa: E731
    return {"exponential": run(), "cvodes": run(solver="cvodes"),
            "reference": run(solver="cvodes", rtol=1e-8, atol=1e-11)}


def test_eq_5_2_runs_on_the_exponential_path_by_default(model_calibrated, reduced, first_slip):
    assert first_slip["exponential"].solver == "exponential"
    assert first_slip["cvodes"].solver == "cvodes"
    radial = simulate_rig(model_calibrated, 0.01, reduced=reduced, radial_friction=True)
    assert radial.solver == "cvodes"   # friction in the pad plane: the integrator path
    other = ExponentialLaw(mag=0.26, fr=0.34 / 0.26, alfa=3 / 1.8e-3, beta=5 / 6e-5, epsi=1.0)
    assert simulate_rig(model_calibrated, 0.01, other, reduced=reduced).solver == "cvodes"
    with pytest.raises(InputError, match="exponential needs eq. 5.2"):
        simulate_rig(model_calibrated, 0.01, other, reduced=reduced, solver="exponential")


def test_first_slip_is_closer_to_the_reference_than_cvodes(first_slip):
    # source: the reference run, CVODES at 100x tighter tolerances (rtol 1e-8, atol 1e-11). Acceptance of
    # the new path: its error no worse than today's path (CVODES at the same rtol 1e-6, atol 1e-9).
    # Measured (0.3 s): rod force 2.2e-4 vs 1.8e-2 N, a1z 0.012 vs 0.16 m/s^2, slip velocity 4.9e-7 vs
    # 3.9e-5 m/s. The absolute bounds are 1e-5 of the rod force's 247 N range and 10x the measured
    # differences, below what CVODES itself reaches, so the test fails if the new path falls back to
    # CVODES's accuracy; the slip onset to 1e-6 s (cvodes: 9e-7 s off).
    ref, new, old = first_slip["reference"], first_slip["exponential"], first_slip["cvodes"]

    def err(traj):
        return (np.abs(traj.wire_tension - ref.wire_tension).max(), np.abs(traj.column("a1z") - ref.column("a1z")).max(),
                np.abs(traj.slip_velocity - ref.slip_velocity).max())

    e_new, e_old = err(new), err(old)
    assert all(a <= b for a, b in zip(e_new, e_old))
    assert e_new[0] < 1e-5 * np.ptp(ref.wire_tension) and e_new[1] < 0.12 and e_new[2] < 5e-6
    onset_new, onset_ref = gross_slips(new)[:, 0], gross_slips(ref)[:, 0]
    assert onset_new.size == onset_ref.size == 1
    assert abs(onset_new[0] - onset_ref[0]) < 1e-6


def test_channels_are_the_equations_at_the_run_s_own_state(model_calibrated, first_slip):
    # the kernel returns its states and its own inputs; the channels must be SmoothEquations' forces
    # (the numpy formulas of the CVODES path, laws.py's eq. 5.2) at those states: 1e-9 relative
    traj = first_slip["exponential"]
    eq = SmoothEquations(traj.rig, model_calibrated.friction_law)
    F, _ = eq.friction(traj.q, traj.qd)
    acc = eq.acceleration(traj.t, traj.q, traj.qd) @ traj.rig.sensors.T
    names = [c for c in traj.channels if c.startswith("a")]
    a = np.column_stack([traj.column(c) for c in names])
    np.testing.assert_allclose(a, acc, rtol=0, atol=1e-9 * np.abs(acc).max())
    np.testing.assert_allclose(traj.friction_force, F[..., 0], rtol=0, atol=1e-9 * np.abs(F).max())
    np.testing.assert_allclose(traj.normal_force, eq.normal_forces(traj.q, traj.qd), rtol=1e-12)
    np.testing.assert_allclose(traj.wire_tension, eq.tension(traj.t, traj.q, traj.qd), rtol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["anchor", "regular"])
def test_three_seconds_no_worse_than_cvodes_in_the_product_s_quantities(spec_calibrated, case):
    # bench/bench_adams_law.py's acceptance as a test: 3 s at 12.5 kHz, errors against CVODES at 100x tighter
    # tolerances, exponential no worse than 1.5x cvodes in the stick-slip frequency (disc vs caliper),
    # stick:slip ratio, peak and trough rod force after 1 s, max |error| of F and a1z, slip onset times
    # (measured: 0.00 .. 0.56x, bench output in docs/rig_simulation.md)
    from model.rig.compile import compile_rig

    model = compile_rig(spec_calibrated) if case == "anchor" else compile_rig(
        spec_calibrated, {"flex.knuckle.stiffness_scale": 2.717, "chamber.force": "2262 N"})
    rig = reduce_rig(model, 400.0)
    runs = {label: simulate_rig(model, 3.0, reduced=rig, **kw) for label, kw in (
        ("exponential", {}), ("cvodes", {"solver": "cvodes"}),
        ("reference", {"solver": "cvodes", "rtol": 1e-8, "atol": 1e-11}))}

    def quantities(traj):
        ss = stick_slip(traj, transient=1.0)
        after = traj.t >= 1.0
        return np.array([ss.disc.frequency_hz, ss.disc.stick_slip_ratio, traj.wire_tension[after].max(),
                         traj.wire_tension[after].min()]), traj.wire_tension, traj.column("a1z"), gross_slips(traj)[:, 0]

    ref = quantities(runs["reference"])

    def errors(traj):
        q, F, a, onsets = quantities(traj)
        n = min(onsets.size, ref[3].size)
        return np.concatenate([np.abs(q - ref[0]), [np.abs(F - ref[1]).max(), np.abs(a - ref[2]).max(),
                                                    np.abs(onsets[:n] - ref[3][:n]).max()]])

    e_new, e_old = errors(runs["exponential"]), errors(runs["cvodes"])
    assert np.all(e_new <= 1.5 * e_old), (e_new, e_old)
