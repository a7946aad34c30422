"""Wall time of ``calib diagnose`` on 4 datasets (+1 held out) against the default candidates, from a
fresh process (nothing cached), with the switch law (issue 16 item 8: <= 5 min on 2 cores), a null
case (stops after the gap test) and an effect case (a 1.5 kg ring on a seat at the hub).

The ratio printed is against one 6 s driven run of the baseline measured in the same run (the unit
of a diagnosis's cost), with the machine's load (``uptime``) before and after. Each diagnosis writes
its HTML report to ``OUT/report_<case>_<law>`` (a report must not exist there: delete it to rerun).

Run: ``python bench/bench_diagnose.py [--out out/bench_diagnose] [--workers 2] [--friction switch]``
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

CONDITIONS = ((6e5, 4e-3), (8e5, 4e-3), (10e5, 4e-3), (8e5, 8e-3), (12e5, 6e-3))


def _load() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bench_diagnose")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--friction", default="switch", choices=("switch", "adams"))
    args = ap.parse_args(argv)
    from bench.gap_suite import Case, _simulate_case
    from model.rig.effects.twins import BearingBody

    out = Path(args.out)
    print("load before:", _load(), flush=True)
    cases = {"null": None, "effect": BearingBody("bearing", "knuckle.hub", 1.5, 0.04, 3e8)}
    paths = {}
    for name, twin in cases.items():
        case = Case(name, "thesis-calibrated", args.friction, twin, "x", 400.0, 11)
        paths[name] = []
        for j, (p, v) in enumerate(CONDITIONS):
            d = out / name / f"p{p / 1e5:g}_v{v * 1e3:g}"
            if not (d / "dataset.toml").exists():
                _simulate_case(case, p, v, 11 + j, d)
            paths[name].append(str(d))
    from calib.gap.jobs import SimJob, run_job
    from calib.data.features import FeatureSettings

    t = time.perf_counter()
    run_job(SimJob("thesis", "thesis-calibrated", args.friction, (), (), 8e5, 4e-3, 6.0, 12500.0, 0, 5, FeatureSettings()))
    unit = time.perf_counter() - t
    print(f"one 6 s driven run of the baseline ({args.friction} law) with its features: {unit:.1f} s", flush=True)
    for name, ps in paths.items():
        cmd = [sys.executable, "-m", "calib", "diagnose", *ps[:4], "--holdout", ps[4], "--bushings", "thesis-calibrated",
               "--friction", args.friction, "--workers", str(args.workers), "--json", "--no-progress",
               "--report", str(out / f"report_{name}_{args.friction}")]
        t = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
        wall = time.perf_counter() - t
        import json

        verdict = json.loads(res.stdout)["verdict"] if res.returncode == 0 else f"exit {res.returncode}: {res.stderr[-300:]}"
        print(f"{name}: calib diagnose, 4 datasets + 1 held out, default candidates: {wall:.0f} s wall "
              f"({wall / unit:.0f} x one run; target <= 300 s), verdict {verdict}", flush=True)
    print("load after:", _load())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
