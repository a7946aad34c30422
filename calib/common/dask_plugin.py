"""The dask worker plugin of :mod:`calib.common.executor` (its own module: importing it imports distributed)."""
from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin


class OneBlasThread(WorkerPlugin):
    """Every worker process with one BLAS thread for its life (:func:`core.threads.limit_this_process`)
    and in its own session (:func:`calib.common.session.own_session`: Linux's autogroup scheduler shares the
    CPU per session, and a nanny starts its workers in its own), registered by the client on connect,
    so workers that join or restart later get it too."""

    name = "calib-one-blas-thread"

    def setup(self, worker) -> None:
        from calib.common.session import own_session
        from core.threads import limit_this_process

        limit_this_process()
        own_session(die_with_parent=False)   # dask's own watch ends a worker whose nanny died
