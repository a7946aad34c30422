"""Feature extraction against the simulation it follows, per diagnosis job, before and after issue 19.

One job of the gap diagnosis (:func:`calib.gap.jobs.run_job`) compiles and simulates the thesis rig
(6 s at 12.5 kHz, switch law), passes it through the sensor chain and extracts the dataset's features;
a diagnosis also extracts the features of every measured dataset in its main process. Issue 19: the
features cost more than the simulation (0.86 s vs 0.55 s a job) and the measured ones 10-40x more
in the main process (all BLAS threads).

The baseline is the code at ``--baseline`` (default ``aebe2d2``, the commit before issue 19's work),
taken out of git into a temporary directory; both trees run the same steps in a fresh process each,
alternately (baseline, current, baseline, ...) so that a drifting machine load hits both alike:

* ``simulation``: compile + simulate (one BLAS thread, as run_job does in both trees);
* ``chain``: the virtual sensor chain; ``features``: extract_features of the simulated dataset
  (one BLAS thread, as in run_job);
* ``measured``: extract_features of a dataset called in the bare main process, as ``diagnose`` does
  for the measured datasets (the baseline then runs BLAS with the machine's threads).

Printed: per tree the median per-job seconds of each step over the jobs of every repeat (wall, and
the process's CPU seconds, steadier on a loaded machine; the baseline's measured step spends CPU on
more than one thread), and the ratios features / simulation and measured / simulation (each from
the same process), then current / baseline. Run: ``nice python bench/bench_features.py [--repeats 3] [--baseline REV]``; say
what it printed and the load (``uptime``, printed before and after).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONDITIONS = ((6e5, 4e-3), (8e5, 4e-3), (10e5, 4e-3))   # Pa, m/s: three diagnosis jobs per repeat
DURATION = 6.0


def worker() -> None:
    """One process of one tree (PYTHONPATH): time the steps of a job per condition, print JSON."""
    from threadpoolctl import threadpool_limits

    from calib.data.features import extract_features
    from calib.data.rig_sim import operating_overrides, trajectory_dataset
    from calib.data.sensors import SensorChain
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", "thesis-calibrated")
    rows = []
    for k, (p, v) in enumerate(CONDITIONS):
        row = {}
        clock = []

        def tick():
            clock.append((time.perf_counter(), time.process_time()))

        with threadpool_limits(1, user_api="blas"):      # what run_job holds around a job, in both trees
            tick()
            model = compile_rig(spec, operating_overrides(spec, p, v))
            traj = simulate_rig(model, DURATION, rig_friction_law(model.spec, "switch", model.effects),
                                sample_rate=12_500.0, cutoff_hz=400.0)
            tick()
            ds = trajectory_dataset(traj, model.spec, chain=SensorChain(), seed=k + 1)
            tick()
            extract_features(ds)
            tick()
        extract_features(ds)                             # as diagnose extracts a measured dataset's features
        tick()
        for i, name in enumerate(("simulation", "chain", "features", "measured")):
            row[name] = clock[i + 1][0] - clock[i][0]
            row[name + "_cpu"] = clock[i + 1][1] - clock[i][1]
        rows.append(row)
    print(json.dumps(rows))


def _tree(rev: str, where: Path) -> Path:
    out = where / "baseline"
    out.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(out)], input=archive, check=True)
    return out


def _run(tree: Path) -> list[dict]:
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env["PYTHONPATH"] = str(tree)
    run = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker"], cwd=tree, env=env,
                         capture_output=True, text=True, timeout=3600)
    if run.returncode != 0:
        raise SystemExit(f"worker in {tree} failed:\n{run.stderr[-3000:]}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="aebe2d2", help="git revision of the code before (default aebe2d2)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker()
        return 0
    print("load before:", os.getloadavg(), flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-features-") as tmp:
        trees = {"baseline": _tree(args.baseline, Path(tmp)), "current": ROOT}
        rows = {name: [] for name in trees}
        for r in range(args.repeats):
            for name, tree in trees.items():
                rows[name] += _run(tree)
                print(f"repeat {r + 1}: {name} done (load {os.getloadavg()[0]:.1f})", flush=True)
    med = {name: {k: statistics.median(row[k] for row in rs) for k in rs[0]} for name, rs in rows.items()}
    ratio = {name: {f"{a}/simulation{c}": statistics.median(row[a + c] / row["simulation" + c] for row in rs)
                    for a in ("features", "measured") for c in ("", "_cpu")} for name, rs in rows.items()}
    print(f"\nper job, median of {len(rows['current'])} jobs (6 s of the thesis rig, switch law, 12.5 kHz):")
    print(f"{'':10s} {'simulation':>11s} {'chain':>7s} {'features':>9s} {'measured':>9s} {'features/sim':>13s} "
          f"{'measured/sim':>13s}   (wall; CPU seconds of this process in brackets)")
    for name in trees:
        m, q = med[name], ratio[name]
        print(f"{name:10s} {m['simulation']:10.3f}s {m['chain']:6.3f}s {m['features']:8.3f}s {m['measured']:8.3f}s "
              f"{q['features/simulation']:13.2f} {q['measured/simulation']:13.2f}")
        print(f"{'':10s} {'[' + format(m['simulation_cpu'], '.3f') + ']':>11s} {'[' + format(m['chain_cpu'], '.3f') + ']':>7s} "
              f"{'[' + format(m['features_cpu'], '.3f') + ']':>9s} {'[' + format(m['measured_cpu'], '.3f') + ']':>9s} "
              f"{'[' + format(q['features/simulation_cpu'], '.2f') + ']':>13s} "
              f"{'[' + format(q['measured/simulation_cpu'], '.2f') + ']':>13s}")
    print(f"current / baseline: features {med['current']['features'] / med['baseline']['features']:.2f}, "
          f"measured {med['current']['measured'] / med['baseline']['measured']:.2f}, chain "
          f"{med['current']['chain'] / med['baseline']['chain']:.2f}, simulation "
          f"{med['current']['simulation'] / med['baseline']['simulation']:.2f}")
    print("load after:", os.getloadavg())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
