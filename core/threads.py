"""BLAS threads: the rig's matrices are ~50-400 square, where OpenBLAS's threads cost more than they
give (measured on 2 cores: compile 1.9 s -> 0.05 s, complex modes 1.5 s -> 0.04 s with one thread,
and 22 s vs 1 s for one test inside a loaded run). The model layer's entry points run with one BLAS
thread; the limit is a context (restored on return), never a global setting changed at import."""
from __future__ import annotations

import functools

from threadpoolctl import threadpool_limits


def one_blas_thread(func):
    """Decorator: run ``func`` with BLAS limited to one thread (nested calls are cheap no-ops)."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with threadpool_limits(1, user_api="blas"):
            return func(*args, **kwargs)
    return wrapper
