"""Resource limits of a request, checked before any work starts.

A simulated duration implies a number of stored samples (memory) and a computing time. Both are
estimated from rates measured on the 2-core reference machine (noted where each rate is defined)
and refused, with the number and the limit, when they exceed :func:`memory_limit_bytes` (a quarter of
the machine's memory: results are copied by the analyses and plots) or :data:`TIME_LIMIT_S`.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from core.errors import InputError

TIME_LIMIT_S = 3600.0   # one hour of computing for one command


def memory_limit_bytes() -> float:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 4
    except (ValueError, OSError, AttributeError):
        return 4 * 2 ** 30


@dataclass(frozen=True)
class Rate:
    """Cost of one simulated second: ``samples`` stored, ``bytes_per_sample``, ``wall_s`` of computing."""

    samples: float
    bytes_per_sample: float
    wall_s: float


def _size(n: float) -> str:
    for unit, scale in (("GiB", 2 ** 30), ("MiB", 2 ** 20), ("KiB", 2 ** 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def check_duration(element: str, duration: float, rate: Rate, what: str) -> None:
    """Refuse a simulated ``duration`` (s) whose memory or computing time exceeds the limits."""
    memory = duration * rate.samples * rate.bytes_per_sample
    seconds = duration * rate.wall_s
    limit = memory_limit_bytes()
    if memory <= limit and seconds <= TIME_LIMIT_S:
        return
    longest = min(limit / (rate.samples * rate.bytes_per_sample), TIME_LIMIT_S / rate.wall_s)
    raise InputError(element, f"must fit the resource limits: {duration:g} s of {what} implies {_size(memory)} of "
                     f"results and ~{seconds:.3g} s of computing (limits {_size(limit)} and {TIME_LIMIT_S:g} s)",
                     f"{duration:g} s", f"give at most {longest:.4g} s")


# Counts a user gives (study files and options), each with its reason; a larger number is a typo, and
# one beyond 64 bits would reach the storage (SQLite and PostgreSQL integers are 64-bit) or numpy.
MAX_EVALUATIONS = 1_000_000
MAX_EVALUATIONS_WHY = "a million evaluations of the rig model (~2 s each) is about 3 weeks of one core"
MAX_SEED = 2 ** 32 - 1
MAX_SEED_WHY = "numpy's RandomState, which Optuna's samplers use, takes 32-bit seeds"
MAX_WORKERS = 64
MAX_WORKERS_WHY = "each worker is a process with its own model on this machine; more machines join with calib study worker"
MAX_SAMPLES = 100_000
MAX_SAMPLES_WHY = "a Morris or Sobol design of more samples implies millions of model evaluations"
MAX_SWEEP_POINTS = 100_000
MAX_SWEEP_POINTS_WHY = "one eigenvalue problem per point; 100000 points resolve any sweep"
