"""BLAS threads: one per process that does numerical work, set once.

The rig's matrices are ~50-400 square, where OpenBLAS's threads cost more than they give (measured
on 2 cores: compile 1.9 s -> 0.05 s, complex modes 1.5 s -> 0.04 s with one thread, 22 s vs 1 s for
one test inside a loaded run, and a measured dataset's features 37-109 s vs 2.7-3.7 s, issue 19).

Two ways in, both cheap after the first:

* :func:`limit_this_process` - for a process that is ours (the ``calib`` command, a pool or dask
  worker): sets ``OPENBLAS_NUM_THREADS`` / ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` = 1 (read by
  a BLAS loaded later, and inherited by child processes) and limits the BLAS libraries already
  loaded, once, for the life of the process. Never called at import.
* :func:`one_blas_thread` (decorator) / :func:`blas_single` (context) - for library entry points
  that may be called from somebody else's process (a notebook, a test): the limit is held for the
  call and restored on return. Nested calls, and calls in a process limited by
  :func:`limit_this_process`, cost nothing (threadpoolctl scans the loaded libraries, ~7.5 ms, on
  every ``threadpool_limits``; issue 19 counted 828 of them in one diagnosis).
"""
from __future__ import annotations

import contextlib
import functools
import os
import threading

THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

_state = threading.local()      # depth of blas_single() contexts entered by this thread
_process_limited = False        # limit_this_process() ran in this process (a fork inherits it: still true)


def limit_this_process() -> None:
    """One BLAS thread for the rest of this process and for the processes it starts (module docstring).

    Overrides thread variables already set: the one-thread rule is the project's, not the shell's."""
    global _process_limited
    if _process_limited:
        return
    os.environ.update({k: "1" for k in THREAD_VARIABLES})
    from threadpoolctl import threadpool_limits

    threadpool_limits(1, user_api="blas")     # the libraries loaded now; later ones read the variables
    _process_limited = True


def process_is_limited() -> bool:
    """Whether :func:`limit_this_process` ran in this process."""
    return _process_limited


@contextlib.contextmanager
def blas_single():
    """Context: BLAS on one thread inside, restored on exit (a no-op when nested or process-limited)."""
    depth = getattr(_state, "depth", 0)
    if depth or _process_limited:
        _state.depth = depth + 1
        try:
            yield
        finally:
            _state.depth = depth
        return
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        _state.depth = 1
        try:
            yield
        finally:
            _state.depth = 0


def one_blas_thread(func):
    """Decorator: run ``func`` inside :func:`blas_single`."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with blas_single():
            return func(*args, **kwargs)
    return wrapper
