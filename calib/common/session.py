"""A worker process's own session (shared by the local pool's workers and the dask plugin)."""
from __future__ import annotations

import contextlib
import ctypes
import os
import signal


def own_session(die_with_parent: bool = True) -> None:
    """Put this worker process in its own session (its own autogroup: a CPU share like a process started
    from its own shell) and, ``die_with_parent``, have it killed when its parent dies
    (``PR_SET_PDEATHSIG``; a dask worker has its own watch of its nanny)."""
    with contextlib.suppress(OSError):
        os.setsid()
    if not die_with_parent:
        return
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    if os.getppid() == 1:   # the parent died before the line above
        os._exit(1)
