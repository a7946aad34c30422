"""``calib simulate``: files, JSON document, errors (short run on a truncated model)."""
from __future__ import annotations

import argparse
import json

import pytest

from calib.commands import simulate
from core.errors import InputError


def _parser():
    p = argparse.ArgumentParser()
    simulate.register(p.add_subparsers(dest="command"))
    return p


def test_simulate_writes_dataset_summary_and_plots(tmp_path, capsys):
    out = tmp_path / "run"
    args = _parser().parse_args(["simulate", "thesis", "--duration", "0.4 s", "--cutoff", "150 Hz", "--out", str(out),
                                 "--json"])
    assert args.func(args) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("dataset", "summary", "time_histories", "angular_velocities", "phase_plot", "caliper_z_spectrum"):
        assert (tmp_path / "run").joinpath(doc["files"][key].split("/run/")[-1]).exists(), key
    from calib.common.baseline import BASELINE

    # every default is the one baseline (issue 17 item 1: nominal bushings, switch law), not eq. 5.2
    assert (doc["bushings"], doc["friction"]) == (BASELINE.bushings, BASELINE.friction) == ("nominal", "switch")
    assert doc["thesis"]["adams_f_ss_hz"] == 3.61                      # sec. 6.1
    assert doc["breakaway_wire_force_n"]["gross"] == pytest.approx(1139, rel=0.01)  # 2 mu_s N r_e / r_d
    assert json.loads((out / "summary.json").read_text())["duration_s"] == pytest.approx(0.4)


def test_bad_duration_is_one_clear_error():
    args = _parser().parse_args(["simulate", "thesis", "--duration=-1 s"])
    with pytest.raises(InputError, match="duration.*must be > 0 s"):
        args.func(args)


def test_truncated_model_is_refused():
    from model.rig.compile import compile_rig
    from model.rig.spec.load import load_rig
    from model.rig.sim.simulate import simulate_rig

    model = compile_rig(load_rig("thesis", "thesis-calibrated"), truncate_hz=300)
    with pytest.raises(InputError, match="must be compiled without truncate_hz"):
        simulate_rig(model, 0.1)
