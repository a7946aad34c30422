"""The README's walkthrough, run as written on a clean clone: lab CSV with DAQ headers -> import ->
ODS and FRF -> target set -> calibration study -> export -> modes and simulate with the exported set
-> compare -> report (issue 13 acceptance), then the loop (issue 17): rig runs -> their stick modes
as targets -> the bushings calibrated -> the diagnosis of that calibration with --emit-study -> the
recalibration. The end-to-end run takes minutes of CPU (bench/bench_walkthrough.py): marked slow, run
by .ci/run; the default suite checks that every command of the block parses and that every file a
step reads is written by an earlier step or committed."""
from __future__ import annotations

import json
import math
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


def test_every_walkthrough_command_parses_and_reads_what_an_earlier_step_wrote():
    """Fast (no command runs): each calib command of the block is accepted by calib's own parser, and
    each out/walk file or dataset an option or a study file reads is written by an earlier step."""
    from calib.cli import build_parser
    from core.tomlsource import read_toml

    parser = build_parser()
    written: set[str] = set()
    for line in walkthrough_commands(ROOT / "README.md"):
        argv = shlex.split(line)
        if argv[0].endswith("python") and argv[1] == "tools/make_lab_csv.py":
            written.update({argv[2], argv[2].replace(".csv", "_sensors.csv")})
            continue
        if argv[0].endswith("/calib"):
            args = parser.parse_args(argv[1:])    # SystemExit(2) on an unknown option
            study = getattr(args, "study_file", None) or (argv[3] if argv[1:3] == ["study", "run"] else None)
            if study and study.startswith("studies/"):
                data, _ = read_toml(ROOT / study)
                read = str((Path(study).parent / data["targets"]["file"]).as_posix())
                read = read.replace("studies/../", "")
                assert read in written or (ROOT / read).exists(), (line, read)
        reads = [a for a in argv[1:] if a.startswith("out/walk/") and not any(
            argv[i - 1] in ("--out", "--emit-study", "--plot", "--targets") and argv[i] == a
            for i in range(1, len(argv)))]
        for a in reads:
            assert any(a == w or a.startswith(w + "/") for w in written), (line, a)
        for i, a in enumerate(argv[:-1]):
            if a in ("--out", "--emit-study", "--plot", "--targets"):
                written.add(argv[i + 1])
        if "--storage" in argv:
            written.add(argv[argv.index("--storage") + 1].removeprefix("sqlite:///"))
    assert "out/walk/with_effect.toml" in written     # the loop's step: the diagnosis writes the recalibration


def _clone(tmp: Path) -> Path:
    """A clean clone of the committed tree (a copy of the work tree when this is not a git checkout)."""
    dest = tmp / "clone"
    if (ROOT / ".git").exists() and shutil.which("git"):
        done = subprocess.run(["git", "clone", "-q", str(ROOT), str(dest)], capture_output=True, text=True)
        if done.returncode == 0:
            return dest
    shutil.copytree(ROOT, dest, ignore=shutil.ignore_patterns(".venv", "out", ".git", "__pycache__"))
    return dest


# a guard against a hang, not a speed test (benchmarks judge speed): the slowest step, the diagnosis,
# measured 270 s wall at load 5 (README); ample margin for a loaded CI machine
COMMAND_TIMEOUT = 1800


@pytest.mark.slow   # ~65 s of CPU end to end; .ci/run runs it after the default suite
def test_readme_walkthrough_end_to_end(tmp_path):
    clone = _clone(tmp_path)
    (clone / ".venv").symlink_to(Path(sys.prefix))      # the walkthrough calls .venv/bin/...
    env = {**os.environ, "PYTHONPATH": str(clone), "CALIB_DISPLAY_UNITS": ""}
    outputs = []
    for line in walkthrough_commands(clone / "README.md"):
        argv = shlex.split(line)
        done = subprocess.run(argv, cwd=clone, env=env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT)
        assert done.returncode == 0, f"{line}\n{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
        outputs.append((line, done.stdout))
    walk = clone / "out" / "walk"
    text = dict(outputs)

    # targets from the FRF: the synthetic modes within the FRF resolution (0.38 Hz)
    from calib.problem.targets import load_targets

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

    # the loop (issue 17). Truth (synthetic, step 8): the nominal bushings (Table 5.4) and a 3 kg bearing
    # body on a seat at knuckle.hub, an effect the model lacks. The bushings alone absorb it (README:
    # B1.k.y 0.55x, B1.k.z 1.66x); the diagnosis' best fit is a mass at knuckle.hub and the emitted study
    # adds it; the recalibration meets every stick mode and brings the identified bushings back
    from calib.study.stored import stored_optimum

    diag = next(out for line, out in outputs if " diagnose " in line)
    assert "wrote out/walk/with_effect.toml" in diag and "effects mass@knuckle.hub" in diag, diag[-1500:]
    storage = f"sqlite:///{walk / 'studies.db'}"
    nominal = {"bushing.B1.k.y": 5e6, "bushing.B1.k.z": 9e5, "bushing.B4.k.x": 4.4e6, "bushing.B4.k.y": 1.08e6,
               "bushing.B5.k.z": 3e6}    # Table 5.4, N/m
    before = stored_optimum("walkthrough_rig_runs", storage).values
    after = stored_optimum("walkthrough_rig_runs_with_mass_knuckle_hub", storage).values
    freed = [p for p in nominal if p in after]
    assert len(freed) >= 3, sorted(after)

    def bias(v):
        return max(abs(math.log(v[p] / nominal[p])) for p in freed)

    # measured 2026-12-22: 0.61 before (B1.k.y 0.55x), 0.12 after (B1.k.y 0.89x); the bound 0.25 leaves room for another
    # kernel's least-squares path, and must stay below half the bias before
    assert bias(after) < min(0.25, 0.5 * bias(before)), (before, after)
    # the candidate's point mass stands in for a 3 kg body on a seat (measured 2.91 kg): within 25 %
    assert abs(after["effect.mass@knuckle.hub.mass"] / 3.0 - 1) < 0.25, after
    recal = next(out for line, out in outputs if line.endswith("with_effect.toml --no-progress") and " run " in line)
    assert recal.splitlines()[0].startswith("study walkthrough_rig_runs_with_mass_knuckle_hub: 16 of 16 fitted "
                                            "targets met within 1 sd"), recal[:500]
    assert text  # every command ran
