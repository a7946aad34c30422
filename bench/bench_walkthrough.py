"""Wall and CPU time of the README walkthrough, command by command, on a clean clone.

Clones the committed tree into a temporary folder (as ``tests/test_walkthrough.py`` does), links this
interpreter's environment as its ``.venv`` and runs every command of the README's walkthrough block
as written. Prints, in the same run:

- per command: wall time, CPU time of the command's processes (user + system, from the operating
  system's accounting of the finished children), and the ratio against the baseline;
- baseline: the start-up of the CLI alone (``calib --version``, median of 3), so the ratio says how
  many start-ups of work a command does;
- the total, and the machine's load average (1 min) before and after: on a shared machine the wall
  time waits for a core, the CPU time does not.

Usage: ``python bench/bench_walkthrough.py`` (about 2 min of CPU; run it under ``nice`` on a shared machine)
"""
from __future__ import annotations

import os
import re
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def walkthrough_commands(readme: Path) -> list[str]:
    """The commands of the README's walkthrough block (comments and blank lines left out)."""
    block = re.search(r"<!-- walkthrough:start -->\s*```sh\n(.*?)```\s*<!-- walkthrough:end -->",
                      readme.read_text(encoding="utf-8"), re.S)
    if block is None:
        raise SystemExit("README.md has no walkthrough block")
    return [line for line in block.group(1).splitlines() if line.strip() and not line.lstrip().startswith("#")]


def timed(argv: list[str], cwd: Path, env: dict) -> tuple[float, float, int]:
    """(wall s, CPU s of the finished children, exit code) of one command."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode:
        print(f"FAILED ({done.returncode}): {' '.join(argv)}\n{done.stderr[-1500:]}", file=sys.stderr)
    return wall, cpu, done.returncode


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="bench-walk-") as tmp:
        clone = Path(tmp) / "clone"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        (clone / ".venv").symlink_to(Path(sys.prefix))
        env = {**os.environ, "PYTHONPATH": str(clone), "CALIB_DISPLAY_UNITS": ""}
        load0 = os.getloadavg()[0]
        base = statistics.median(timed([".venv/bin/calib", "--version"], clone, env)[0] for _ in range(3))
        print(f"baseline: calib --version (CLI start-up) {base:.2f} s wall, median of 3")
        total_wall = total_cpu = 0.0
        failed = 0
        for line in walkthrough_commands(clone / "README.md"):
            wall, cpu, code = timed(shlex.split(line), clone, env)
            total_wall, total_cpu, failed = total_wall + wall, total_cpu + cpu, failed + (code != 0)
            print(f"{wall:7.1f} s wall {cpu:7.1f} s CPU {wall / base:6.1f} x start-up  {line[:90]}")
        load1 = os.getloadavg()[0]
    print(f"walkthrough: {total_wall:.0f} s wall, {total_cpu:.0f} s CPU ({total_wall / base:.0f} x start-up); "
          f"{failed} commands failed; load average (1 min) {load0:.1f} before, {load1:.1f} after, "
          f"{os.cpu_count()} cores")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
