"""Soak and kill: K worker processes on one PostgreSQL study, random SIGKILLs and restarts; then the
wall-time speedup of 2 workers against 1 on the rig study's evaluations, measured in the same run.

The study is ``studies/rig_4mms_8bar.toml`` (17 parameters, the rig model's ~0.1 s evaluations) with
a population method (default ``optuna-random``: its sampling costs nothing next to an evaluation, so
the speedup is the storage's and the coordination's). A throwaway PostgreSQL server is started
(tests/pgserver.py) unless ``--url`` names one.

1. soak: ``calib study run`` plus K-1 ``calib study worker`` processes; every 1.5-4 s a random one is
   SIGKILLed and restarted 0.5 s later, ``--kills`` times; ``CALIB_GRACE_PERIOD`` = 4 s so dead
   owners are noticed quickly. Printed: trials completed against the budget, lost (complete trials
   seen during the run and gone at the end), duplicated (complete trials with the same parameters),
   stuck (RUNNING or WAITING at the end), interrupted and retried.
2. speedup: the same study, fresh databases, ``--speed-trials`` evaluations: one ``study run`` against
   ``study run --workers 2`` (one driver, two evaluating processes) and ``study run`` + one ``study
   worker`` (two drivers; the worker starts once the study exists, so it joins late). Wall time from
   the first trial's start to the last trial's end (the database's timestamps: process start-up is
   left out) and of the whole command; best of ``--repeat`` interleaved runs (other sessions share
   this machine's cores, and their bursts would otherwise decide the ratio).

    .venv/bin/python bench/bench_soak.py [--workers 3] [--budget 300] [--kills 8] [--speed-trials 120]
"""
from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.calib.conftest import cli_command  # noqa: E402


def study_file(folder: Path, name: str, method: str, budget: int) -> Path:
    text = (ROOT / "studies" / "rig_4mms_8bar.toml").read_text()
    text = text.replace('name = "rig_4mms_8bar"', f'name = "{name}"')
    text = text.replace('file = "../targets/', f'file = "{(ROOT / "targets").as_posix()}/')
    text = text.replace('method = "least_squares"', f'method = "{method}"')
    lines = [f"n_trials = {budget}" if line.startswith("n_trials") else line for line in text.splitlines()]
    lines = [line for line in lines if not line.startswith("settings")]   # least_squares settings do not apply
    path = folder / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def trials(url: str, name: str):
    import optuna

    from calib.study.storage import open_storage

    return optuna.load_study(study_name=name, storage=open_storage(url, create=False)).get_trials()


def spawn(*argv, env=None) -> subprocess.Popen:
    """A ``calib`` process in its own session, as if started from its own shell (Linux's autogroup
    scheduler shares the CPU per session)."""
    return subprocess.Popen(cli_command(*argv), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)


def soak(url: str, folder: Path, method: str, workers: int, budget: int, kills: int, seed: int) -> None:
    from optuna.trial import TrialState

    rng = random.Random(seed)
    env = {**os.environ, "CALIB_GRACE_PERIOD": "4"}
    path = study_file(folder, "soak", method, budget)
    procs = [spawn("study", "run", str(path), "--storage", url, "--no-progress", env=env)]
    time.sleep(8)   # the run creates the study; the workers join it
    procs += [spawn("study", "worker", "soak", "--storage", url, "--no-progress", env=env) for _ in range(workers - 1)]
    seen: dict[int, tuple] = {}
    done_kills, t0 = 0, time.monotonic()
    while done_kills < kills and any(p.poll() is None for p in procs):
        time.sleep(rng.uniform(1.5, 4.0))
        for t in trials(url, "soak"):
            if t.state == TrialState.COMPLETE:
                seen[t.number] = tuple(sorted(t.params.items()))
        alive = [i for i, p in enumerate(procs) if p.poll() is None]
        if not alive:
            break
        i = rng.choice(alive)
        procs[i].send_signal(signal.SIGKILL)
        procs[i].wait()
        done_kills += 1
        time.sleep(0.5)
        procs[i] = spawn("study", "worker", "soak", "--storage", url, "--no-progress", env=env)
    for p in procs:
        p.wait(timeout=1800)
    wall = time.monotonic() - t0
    final = trials(url, "soak")
    states = Counter(t.state for t in final)
    complete = {t.number: tuple(sorted(t.params.items())) for t in final if t.state == TrialState.COMPLETE}
    lost = sum(1 for n, params in seen.items() if complete.get(n) != params)
    duplicated = len(complete) - len(set(complete.values()))
    failed_eval = sum(1 for t in final if t.state == TrialState.FAIL and "failure_reason" in t.user_attrs)
    interrupted = sum(1 for t in final if t.state == TrialState.FAIL and "failure_reason" not in t.user_attrs)
    retried = sum(1 for t in final if "failed_trial" in t.system_attrs)
    bad_exits = [p.returncode for p in procs if p.returncode not in (0,)]
    print(f"soak: {workers} workers, {done_kills} SIGKILLs with restarts, {wall:.0f} s, method {method}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"  budget {budget}: completed {len(complete)}, failed evaluations {failed_eval} "
          f"(evaluations {len(complete) + failed_eval})")
    print(f"  lost {lost} (of {len(seen)} complete trials seen during the run), duplicated {duplicated}, "
          f"stuck RUNNING {states[TrialState.RUNNING]}, WAITING {states[TrialState.WAITING]}")
    print(f"  interrupted by the kills {interrupted}, retried {retried}; last processes' exit codes "
          f"{[p.returncode for p in procs]}{' (non-zero!)' if bad_exits else ''}")


def span(url: str, name: str) -> float:
    ts = trials(url, name)
    start = min(t.datetime_start for t in ts if t.datetime_start)
    end = max(t.datetime_complete for t in ts if t.datetime_complete)
    return (end - start).total_seconds()


def _one(make_url, folder: Path, method: str, n: int, label: str, tag: str) -> tuple[float, float, float]:
    """(trial span, command wall time, load average, CPU seconds of the processes) of one configuration."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    name = f"speed_{tag}"
    url = make_url(name)
    path = study_file(folder, name, method, n)
    t0 = time.monotonic()
    if label.startswith("2 drivers"):
        run = spawn("study", "run", str(path), "--storage", url, "--no-progress")
        while True:   # the worker joins as soon as the study exists
            try:
                trials(url, name)
                break
            except Exception:
                time.sleep(0.2)
        worker = spawn("study", "worker", name, "--storage", url, "--no-progress")
        run.wait()
        worker.wait()
    else:
        workers = "2" if label.endswith("2") else "1"
        spawn("study", "run", str(path), "--storage", url, "--no-progress", "--workers", workers).wait()
    assert len(trials(url, name)) >= n
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return span(url, name), time.monotonic() - t0, os.getloadavg()[0], cpu


def speedup(make_url, folder: Path, method: str, n: int, repeat: int) -> None:
    labels = ("1 driver, --workers 1", "1 driver, --workers 2", "2 drivers (run + worker)")
    runs = {label: [] for label in labels}
    for r in range(repeat):   # interleaved, so a burst of other load hits every configuration alike
        for k, label in enumerate(labels):
            runs[label].append(_one(make_url, folder, method, n, label, f"{r}_{k}"))
    best = {label: (min(x[0] for x in rs), min(x[1] for x in rs)) for label, rs in runs.items()}
    base_span, base_wall = best[labels[0]]
    loads = [x[2] for rs in runs.values() for x in rs]
    print(f"speedup on {n} rig evaluations ({method}), {os.cpu_count()} cores, best of {repeat} interleaved runs "
          f"(load average {min(loads):.1f} to {max(loads):.1f}):")
    for label in labels:
        s, w = best[label]
        spans = ", ".join(f"{x[0]:.1f}" for x in runs[label])
        cpu = min(x[3] for x in runs[label]) / n
        print(f"  {label:26s}: trials {s:6.1f} s (runs {spans}), command {w:6.1f} s  "
              f"speedup {base_span / s:4.2f}x (trials), {base_wall / w:4.2f}x (command); "
              f"{1e3 * cpu:.0f} ms CPU per trial")
    print("  (a load average above the core count means other processes share the cores: the speedup is then "
          "bounded by the share the workers get, not by the study; equal CPU per trial means the work scales)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--url", help="base URL of a PostgreSQL server (postgresql://user@host:port); default: start one")
    ap.add_argument("--workers", type=int, default=3)
    ap.add_argument("--budget", type=int, default=300)
    ap.add_argument("--kills", type=int, default=8)
    ap.add_argument("--speed-trials", type=int, default=120)
    ap.add_argument("--method", default="optuna-random")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill schedule")
    ap.add_argument("--no-soak", action="store_true", help="only the speedup")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved runs of each speedup configuration (best kept)")
    args = ap.parse_args(argv)
    from tests.pgserver import create_database, postgres_server

    with tempfile.TemporaryDirectory() as tmp, postgres_server() as server:
        base = args.url or (server.base_url if server else None)
        if base is None:
            print("no PostgreSQL server: give --url or install the PostgreSQL binaries")
            return 1
        if not args.no_soak:
            soak(create_database(base, "soak"), Path(tmp), args.method, args.workers, args.budget, args.kills,
                 args.seed)
        speedup(lambda name: create_database(base, name), Path(tmp), args.method, args.speed_trials, args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
