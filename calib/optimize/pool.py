"""Evaluations in parallel processes: ``with evaluation_pool(problem, workers) as pool: pool.map(f, xs)``.

Processes, not threads: an evaluation is Python and numpy on small matrices, which threads run one at
a time (``--workers 2`` with threads gave 1.03-1.5x on 2 cores). The children are forked, so the
problem (compiled model, cached structure) is shared without pickling; they ignore Ctrl-C (the
driver stops at a batch boundary), die with the driver (``PR_SET_PDEATHSIG``) and never touch the
driver's database connections (``engine.dispose(close=False)``). Each child runs in its own session
(``setsid``), as a worker started from its own shell would: with the kernel's autogroup scheduling
(Debian's default) the CPU is shared per session, so K children in the driver's session would get
the share of one process when other sessions are busy. One worker evaluates in-process.
"""
from __future__ import annotations

import contextlib
import ctypes
import gc
import multiprocessing
import os
import signal

_PROBLEM = None


def _child_start(problem) -> None:
    global _PROBLEM
    _PROBLEM = problem
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):
        os.setsid()   # its own session: Linux's autogroup scheduler shares the CPU per session, not per process
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    if os.getppid() == 1:   # the driver died before the line above
        os._exit(1)
    import sqlalchemy

    for obj in gc.get_objects():   # connections inherited from the driver stay the driver's
        if isinstance(obj, sqlalchemy.engine.Engine):
            obj.dispose(close=False)


def _child_call(args):
    fn, x = args
    return fn(_PROBLEM, x)


class _InProcess:
    def __init__(self, problem):
        self.problem = problem

    def map(self, fn, xs):
        return [fn(self.problem, x) for x in xs]


@contextlib.contextmanager
def evaluation_pool(problem, workers: int):
    """``pool.map(fn, xs) -> [fn(problem, x) for x in xs]`` in ``workers`` processes (in order)."""
    if workers <= 1:
        yield _InProcess(problem)
        return
    pool = multiprocessing.get_context("fork").Pool(workers, initializer=_child_start, initargs=(problem,))

    class _Pool:
        def map(self, fn, xs):
            return pool.map(_child_call, [(fn, x) for x in xs], chunksize=1)

    try:
        yield _Pool()
    finally:
        pool.terminate()
        pool.join()
