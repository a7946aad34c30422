"""Where independent jobs run: this process, a local process pool, or a dask.distributed cluster.

A job is a module-level function of picklable arguments whose result depends on those arguments only:
its seeds are among them, nothing is taken from the worker (no global random state, no worker id or
count). So every engine gives the same results, returned in the order of the jobs. One
:class:`Engine` serves every pool of the project: the simulated datasets of the gap diagnosis
(:mod:`calib.gap.jobs`), the Morris / Sobol samples (:mod:`calib.sensitivity`), the evaluations of a
population optimizer (:mod:`calib.optimize.pool`) and the suite benchmark (``bench/gap_suite.py``).

* **in-process** (one worker, no scheduler): the jobs run one after another in the calling process,
  with one BLAS thread (:func:`core.threads.blas_single`).
* **processes** (the default with more than one worker): a local pool
  (:class:`concurrent.futures.ProcessPoolExecutor`), spawned, or forked (``start="fork"``) so that
  ``shared`` - e.g. a compiled problem that does not pickle - is inherited instead of pickled. Every
  worker runs with one BLAS thread for its life (:func:`core.threads.limit_this_process`), ignores
  Ctrl-C (the caller stops the run), lives in its own session (Linux's autogroup scheduler shares
  the CPU per session: K workers in the caller's session would get the share of one process when
  other sessions are busy) and dies with the caller (``PR_SET_PDEATHSIG``). A worker that dies
  (killed, out of memory) breaks the pool: the pool is started again and the jobs without a result
  are submitted again, at most ``retries`` times in one :meth:`Engine.map`.
* **dask** (``scheduler`` = an address, or ``$CALIB_SCHEDULER``): a :class:`distributed.Client` of
  a running scheduler (``dask scheduler``; workers ``dask worker ADDRESS --nthreads 1`` on any
  machine with this package installed: README). ``shared`` is sent to every worker once (it must
  pickle). A worker lost in the middle costs its jobs, not the run: the scheduler gives them to
  the other workers (dask's ``distributed.scheduler.allowed-failures``, 3 per job). Every worker is
  given one BLAS thread and its own session (a worker plugin, :mod:`calib.common.dask_plugin`; :mod:`calib.common.session`), whatever
  its shell says: ``dask worker --nworkers 2`` starts both in one session, where autogroup
  scheduling would give the two the CPU share of one on a busy machine.
"""
from __future__ import annotations

import contextlib
import os
import signal
from concurrent.futures import FIRST_COMPLETED, wait
from typing import Callable, Sequence

from calib.common.session import own_session
from core.errors import EvaluationFailure, InputError

SCHEDULER_VARIABLE = "CALIB_SCHEDULER"
CONNECT_TIMEOUT_S = 20      # s to reach a scheduler
WORKER_WAIT_S = 60          # s to wait for a scheduler's first worker
ENGINES = ("in-process", "processes", "dask")

_SHARED = None              # what a pool worker's jobs receive first (set by its initializer)
_NOTHING = object()


def scheduler_address(option: str | None = None) -> str | None:
    """The dask scheduler to use: ``option`` (``--scheduler``), else ``$CALIB_SCHEDULER``, else None
    (local). ``"local"`` forces the local engine even when the variable is set."""
    address = option if option is not None else os.environ.get(SCHEDULER_VARIABLE) or None
    if address is None or address == "local":
        return None
    address = address.strip()
    if not address or any(c.isspace() for c in address):
        raise InputError("--scheduler" if option is not None else f"${SCHEDULER_VARIABLE}",
                         "must be a dask scheduler address", address, "give e.g. tcp://10.0.0.5:8786 or 'local'")
    return address


def _worker_start(initializer, initargs, shared) -> None:
    """Initializer of a local pool worker (module docstring)."""
    global _SHARED
    from core.threads import limit_this_process

    limit_this_process()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    own_session()
    _SHARED = shared
    if initializer is not None:
        initializer(*initargs)


def _noop() -> None:
    return None


def _chunk(fn, items, with_shared):
    """Run a chunk of jobs in a pool worker (``with_shared``: ``fn(_SHARED, item)``)."""
    from core.threads import blas_single

    with blas_single():
        if with_shared:
            return [fn(_SHARED, item) for item in items]
        return [fn(item) for item in items]


def _chunk_dask(fn, with_shared, shared, items):
    """Run a chunk of jobs in a dask worker (``shared``: the scattered object, resolved by dask)."""
    from core.threads import blas_single

    with blas_single():
        if with_shared:
            return [fn(shared, item) for item in items]
        return [fn(item) for item in items]


class Engine:
    """Runs independent jobs (module docstring). A context manager; :meth:`map` may be called many times.

    Parameters
    ----------
    workers : local processes (None: :func:`default_workers`); 1 runs in this process; ignored with
        a scheduler (the cluster's workers run the jobs)
    scheduler : dask scheduler address (see :func:`scheduler_address`; None reads ``$CALIB_SCHEDULER``)
    shared : an object every job receives as its first argument (``fn(shared, item)``), e.g. a problem;
        forked pools inherit it, spawned pools and dask pickle it once per worker
    start : "spawn" or "fork" (local pools)
    initializer, initargs : run once in every local pool worker after the engine's own start-up
    retries : times a broken local pool is started again within one map
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None, *, shared=_NOTHING,
                 start: str = "spawn", initializer: Callable | None = None, initargs: tuple = (), retries: int = 2):
        if start not in ("spawn", "fork"):
            raise InputError("start method", "must be spawn or fork", start, "use spawn")
        self.address = scheduler_address(scheduler)
        self.workers = default_workers() if workers is None else max(int(workers), 1)
        self.kind = "dask" if self.address else ("in-process" if self.workers == 1 else "processes")
        self.shared = shared
        self.start = start
        self.initializer, self.initargs = initializer, tuple(initargs)
        self.retries = int(retries)
        self._pool = None
        self._client = None
        self._shared_future = _NOTHING
        self.pool_restarts = 0
        if self.kind == "processes" and start == "fork":
            self._local_pool()      # fork now, before the caller starts threads (heartbeats, progress)

    # -- context
    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.close(abort=exc_type is not None)

    def close(self, abort: bool = False) -> None:
        """Stop the workers (``abort``: without waiting for running jobs) and disconnect."""
        if self._pool is not None:
            self._stop_pool(abort)
        if self._client is not None:
            with contextlib.suppress(Exception):
                self._client.close()
            self._client = None

    def describe(self) -> str:
        """One line: which engine, how many workers."""
        if self.kind == "dask":
            n = len(self._dask().scheduler_info().get("workers", {}))
            return f"dask scheduler {self.address} ({n} workers)"
        return "this process" if self.kind == "in-process" else f"{self.workers} local processes"

    # -- local pool
    def _local_pool(self):
        if self._pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            shared = None if self.shared is _NOTHING else self.shared
            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context(self.start),
                                             initializer=_worker_start,
                                             initargs=(self.initializer, self.initargs, shared))
            if self.start == "fork":
                self._pool.submit(_noop).result()
        return self._pool

    def _stop_pool(self, abort: bool) -> None:
        pool, self._pool = self._pool, None
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=not abort, cancel_futures=True)
        if abort:
            for p in procs:
                with contextlib.suppress(Exception):
                    p.terminate()
            for p in procs:
                with contextlib.suppress(Exception):
                    p.join(5)

    def _map_local(self, fn, chunks, on_chunk) -> dict:
        from concurrent.futures.process import BrokenProcessPool

        done: dict[int, list] = {}
        breaks = 0
        with_shared = self.shared is not _NOTHING
        while len(done) < len(chunks):
            pool = self._local_pool()
            futures = {pool.submit(_chunk, fn, chunks[i], with_shared): i for i in range(len(chunks)) if i not in done}
            broken = False
            pending = set(futures)
            while pending and not broken:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    exc = f.exception()
                    if isinstance(exc, BrokenProcessPool):
                        broken = True
                        continue
                    if exc is not None:
                        raise exc
                    done[futures[f]] = f.result()
                    on_chunk(futures[f], done[futures[f]])
            if broken:
                for f in pending:           # results that made it before the pool broke are kept
                    if f.done() and f.exception() is None and futures[f] not in done:
                        done[futures[f]] = f.result()
                        on_chunk(futures[f], done[futures[f]])
                self._stop_pool(abort=True)
                breaks += 1
                self.pool_restarts += 1
                if breaks > self.retries:
                    raise EvaluationFailure(f"a worker process died {breaks} times while running "
                                            f"{len(chunks) - len(done)} jobs (out of memory? killed?); stopped")
        return done

    # -- dask
    def _dask(self):
        if self._client is None:
            try:
                from distributed import Client
            except ImportError:
                raise InputError("--scheduler", "needs dask.distributed", self.address,
                                 "install it: pip install 'creepgroan-calib[dask]'") from None
            try:
                client = Client(self.address, timeout=f"{CONNECT_TIMEOUT_S}s", set_as_default=False)
            except (OSError, TimeoutError) as exc:
                raise InputError("--scheduler", "no dask scheduler answers at this address", self.address,
                                 f"start one ('dask scheduler') or unset ${SCHEDULER_VARIABLE} ({exc})") from None
            from calib.common.dask_plugin import OneBlasThread

            client.register_plugin(OneBlasThread(), name="calib-one-blas-thread")
            try:
                client.wait_for_workers(1, timeout=WORKER_WAIT_S)
            except TimeoutError:
                client.close()
                raise InputError("--scheduler", f"has no worker (waited {WORKER_WAIT_S} s)", self.address,
                                 "start workers: dask worker ADDRESS --nthreads 1") from None
            self._client = client
        return self._client

    def _map_dask(self, fn, chunks, on_chunk) -> dict:
        from distributed import as_completed

        client = self._dask()
        if self._shared_future is _NOTHING and self.shared is not _NOTHING:
            self._shared_future = client.scatter(self.shared, broadcast=True, hash=False)
        with_shared = self._shared_future is not _NOTHING
        shared = self._shared_future if with_shared else None
        futures = [client.submit(_chunk_dask, fn, with_shared, shared, chunk, pure=False, retries=0) for chunk in chunks]
        index = {f.key: i for i, f in enumerate(futures)}
        done = {}
        try:
            for f, result in as_completed(futures, loop=client.loop, with_results=True):
                done[index[f.key]] = result
                on_chunk(index[f.key], result)
        finally:
            if len(done) < len(futures):
                client.cancel(futures)
        return done

    # -- the one entry
    def map(self, fn: Callable, items: Sequence, *, chunksize: int = 1,
            on_result: Callable[[int, object], None] | None = None) -> list:
        """``[fn(item) for item in items]`` (``fn(shared, item)`` with ``shared``), in order, on this engine.

        ``fn`` must be a module-level function (pickled by reference); ``chunksize`` jobs travel
        together (cheap jobs); ``on_result(i, result)`` is called as each result arrives (any order).
        A job that raises stops the map with its exception."""
        items = list(items)
        if not items:
            return []
        chunksize = max(int(chunksize), 1)
        chunks = [items[i:i + chunksize] for i in range(0, len(items), chunksize)]
        out = [None] * len(items)

        def on_chunk(c, results):
            for k, r in enumerate(results):
                out[c * chunksize + k] = r
                if on_result is not None:
                    on_result(c * chunksize + k, r)

        if self.kind == "in-process":
            from core.threads import blas_single

            with blas_single():
                for c, chunk in enumerate(chunks):
                    on_chunk(c, [fn(x) if self.shared is _NOTHING else fn(self.shared, x) for x in chunk])
        elif self.kind == "processes":
            self._map_local(fn, chunks, on_chunk)
        else:
            self._map_dask(fn, chunks, on_chunk)
        return out


def default_workers() -> int:
    """Local processes to use: 2 on a machine with 2 or more cores (the benchmarks measured that 2 pay), else 1."""
    return 2 if (os.cpu_count() or 1) >= 2 else 1
