"""The README's walkthrough, run as written on a clean clone: lab CSV with DAQ headers -> import ->
ODS and FRF -> target set -> calibration study -> export -> modes and simulate with the exported set
-> compare -> report (issue 13 acceptance). About 65 s of CPU (bench/bench_walkthrough.py): marked slow,
run by .ci/run."""
from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def walkthrough_commands(readme: Path) -> list[str]:
    text = readme.read_text(encoding="utf-8")
    block = re.search(r"<!-- walkthrough:start -->\s*```sh\n(.*?)```\s*<!-- walkthrough:end -->", text, re.S)
    assert block, "README.md has no walkthrough block"
    return [line for line in block.group(1).splitlines() if line.strip() and not line.lstrip().startswith("#")]


def _clone(tmp: Path) -> Path:
    """A clean clone of the committed tree (a copy of the work tree when this is not a git checkout)."""
    dest = tmp / "clone"
    if (ROOT / ".git").exists() and shutil.which("git"):
        done = subprocess.run(["git", "clone", "-q", str(ROOT), str(dest)], capture_output=True, text=True)
        if done.returncode == 0:
            return dest
    shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(".venv", "out", ".git", "__pycache__"))
    return dest


@pytest.mark.slow   # ~65 s of CPU end to end; .ci/run runs it after the default suite
def test_readme_walkthrough_end_to_end(tmp_path):
    clone = _clone(tmp_path)
    (clone / ".venv").symlink_to(Path(sys.prefix))      # the walkthrough calls .venv/bin/...
    env = {**os.environ, "PYTHONPATH": str(clone), "CALIB_DISPLAY_UNITS": ""}
    outputs = []
    for line in walkthrough_commands(clone / "README.md"):
        argv = shlex.split(line)
        done = subprocess.run(argv, cwd=clone, env=env, capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, f"{line}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
        outputs.append((line, done.stdout))
    walk = clone / "out" / "walk"
    text = dict(outputs)

    # targets from the FRF: the synthetic modes within the FRF resolution (0.38 Hz)
    from calib.targets import load_targets

    targets = {t.name: t for t in load_targets(walk / "targets.toml").targets}
    assert abs(float(targets["ods_mode_a"].value.split()[0]) - 25.0) < 0.4
    assert abs(float(targets["ods_mode_b"].value.split()[0]) - 41.0) < 0.4

    # the exported set is in the engineer's units and is what modes and simulate applied
    exported = (walk / "calibrated.toml").read_text()
    assert 'bushings = "nominal"' in exported and "N/mm" in exported
    modes = next(out for line, out in outputs if " modes " in line)
    assert "applied parameters out/walk/calibrated.toml:" in modes and "A (translational)" in modes
    summary = json.loads((walk / "sim" / "summary.json").read_text())
    assert summary["parameter_set"] == "walkthrough_rig" and len(summary["applied"]) == 8

    # what the README says the walkthrough ends with: the run leads with the targets, mode A is not met
    # (its helping bushings at their lower bounds), the next commands carry the storage, and the simulated
    # stick-slip (not a target of this study) sits ~+47 % above the rig's 3.49 Hz
    run = next(out for line, out in outputs if " study run " in line).splitlines()
    assert run[0].startswith("study walkthrough_rig: 2 of 3 fitted targets met within 1 sd")
    mode_a = next(r.split() for r in run if r.split()[:1] == ["ods_mode_a"])
    assert mode_a[-1] == "NO" and 2.0 < float(mode_a[-3]) < 4.0, mode_a     # README: about +3 sd
    assert run[-1].startswith("next: calib report walkthrough_rig --storage sqlite:///out/walk/studies.db ; ")
    assert 0.35 < summary["deviation_from_rig"] < 0.6, summary["deviation_from_rig"]   # README: +47 %

    compare = next(out for line, out in outputs if " compare " in line)
    assert "thesis_table_6_2/nominal" in compare and "met?" in compare

    report = (walk / "report" / "walkthrough_rig.html").read_text()
    assert report.index('class="card"') < report.index("Free parameters") < report.index("Figures")
    doc = json.loads((walk / "report" / "walkthrough_rig.json").read_text())
    assert {r["name"] for r in doc["summary"]} == {"ods_mode_a", "ods_mode_b", "static_friction"}
    # which modes carry A and B, nominal and calibrated (issue 22), stated in the report
    assert "<h2>Mode labels</h2>" in report
    assert all(doc["mode_labels"][at]["labels"][lab]["mode"] is not None
               for at in ("nominal", "calibrated") for lab in ("A", "B"))
    assert text  # every command ran
