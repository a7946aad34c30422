"""Evaluations in parallel processes: ``with evaluation_pool(problem, workers) as pool: pool.map(f, xs)``.

Processes, not threads: an evaluation is Python and numpy on small matrices, which threads run one at
a time (``--workers 2`` with threads gave 1.03-1.5x on 2 cores). The pool is the project's one
engine (:class:`calib.common.executor.Engine`) with forked workers, so the problem (compiled model, cached
structure) is shared without pickling; like every local worker they ignore Ctrl-C (the driver stops
at a batch boundary), die with the driver, run in their own session and with one BLAS thread; here
they also never touch the driver's database connections (``engine.dispose(close=False)``). One
worker evaluates in-process. A study on many machines shares its database instead (README).
"""
from __future__ import annotations

import contextlib
import gc


def _forget_connections() -> None:
    """In a forked worker: connections inherited from the driver stay the driver's."""
    import sqlalchemy

    for obj in gc.get_objects():
        if isinstance(obj, sqlalchemy.engine.Engine):
            obj.dispose(close=False)


@contextlib.contextmanager
def evaluation_pool(problem, workers: int):
    """``pool.map(fn, xs) -> [fn(problem, x) for x in xs]`` in ``workers`` processes (in order)."""
    from calib.common.executor import Engine

    with Engine(max(int(workers), 1), "local", shared=problem, start="fork",
                initializer=_forget_connections if workers > 1 else None) as engine:
        yield engine
