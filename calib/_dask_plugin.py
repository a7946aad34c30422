"""The dask worker plugin of :mod:`calib.executor` (its own module: importing it imports distributed)."""
from __future__ import annotations

from distributed.diagnostics.plugin import WorkerPlugin


class OneBlasThread(WorkerPlugin):
    """One BLAS thread in every worker process, for its life (:func:`core.threads.limit_this_process`),
    registered by the client on connect, so workers that join or restart later get it too."""

    name = "calib-one-blas-thread"

    def setup(self, worker) -> None:
        from core.threads import limit_this_process

        limit_this_process()
