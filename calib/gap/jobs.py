"""Simulated datasets of model variants at measured conditions, run in worker processes.

One :class:`SimJob` is one driven run of the rig (``rig`` file, bushing set, friction law) with
parameter ``overrides`` and ``effects``, at one operating condition (brake pressure -> chamber
force of the rig's own chamber, speed -> drive speed: :func:`calib.data.rig_sim.operating_overrides`),
for the measured record's duration and sample rate, through the same virtual sensor chain and the
same feature extraction (:func:`calib.data.features.extract_features`) as the measurement.

``replicate`` r != 0 starts the run from a static state with the wire preload drawn at random at a
physical nuisance scale (:func:`preload_factor`: relative sd :data:`PRELOAD_NUISANCE`, a seeded draw
per replicate number, so a job is deterministic and cacheable): the rig's preload is set by hand
and read by a load cell, and the draw moves the irregular stick-slip of the thesis rig onto
another cycle sequence. The spread of a few replicates is the model's own cycle-to-cycle (regime)
variability, the ``sigma_sim`` of the diagnosis. Replicate 0 is the nominal preload.

:class:`Runner` maps jobs over a :class:`calib.common.executor.Engine` (``workers`` local processes,
spawned once and reused, or the workers of a dask scheduler) with a tqdm bar on stderr; a job that
fails (integrator, no stick-slip, an effect that does not fit the rig) returns its reason instead
of features. A job is deterministic in its fields (the sensor noise has its seed), so the engine
does not change a result.
"""
from __future__ import annotations

import dataclasses
import functools
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from calib.common.baseline import BASELINE
from calib.data.features import DatasetFeatures, FeatureSettings
from calib.common.executor import Engine, default_workers
from core.errors import CalibError
from core.threads import one_blas_thread

PERTURBATION = 1e-4      # relative preload step of calib.gap.three_numbers' replicates (0.1 N of 1000 N)
# relative sd of a replicate's wire preload: 2 N of ~1000 N, a load cell's 0.2 % accuracy class and the
# hand-set preload's repeatability (ESTIMATE); deterministic 1e-4 steps made replicates agree among
# themselves where a 3e-4 change flipped the regime (docs/gap_diagnosis.md, the ADAMS-law null)
PRELOAD_NUISANCE = 2e-3


def preload_factor(replicate: int) -> float:
    """The wire-preload factor of replicate ``replicate`` (1 for 0; else a seeded normal draw)."""
    if not replicate:
        return 1.0
    return float(1.0 + PRELOAD_NUISANCE * np.random.default_rng([int(replicate), 4099]).standard_normal())


@dataclass(frozen=True)
class SimJob:
    """One simulated dataset (module docstring). overrides : ((path, SI value), ...) applied before
    the operating condition; effects : effect instances; pressure Pa, speed m/s, duration s,
    sample_rate Hz; seed : sensor-noise seed; directions : the measured channels' sensing axes (the
    simulated sensors point the same way)."""

    rig: str
    bushings: str
    friction: str
    overrides: tuple
    effects: tuple
    pressure: float
    speed: float
    duration: float
    sample_rate: float
    replicate: int = 0
    seed: int = 1
    settings: FeatureSettings = field(default_factory=FeatureSettings)
    cutoff_hz: float = BASELINE.cutoff_hz
    directions: tuple = ()     # ((channel, (3,)), ...) the measurement's sensing axes


@dataclass(frozen=True, eq=False)
class SimResult:
    """features (None on failure); failure : the reason; wall_s : the job's wall time."""

    job: SimJob
    features: DatasetFeatures | None
    failure: str | None
    wall_s: float


@functools.lru_cache(maxsize=8)
def _spec(rig: str, bushings: str):
    from model.rig.spec.load import load_rig

    return load_rig(rig, bushings)


@one_blas_thread
def run_job(job: SimJob) -> SimResult:
    """Simulate, pass through the sensor chain, extract features (module docstring)."""
    from calib.data.features import extract_features
    from calib.data.rig_sim import operating_overrides, trajectory_dataset
    from calib.data.sensors import SensorChain
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig

    start = time.perf_counter()
    try:
        spec = _spec(job.rig, job.bushings)
        overrides = dict(job.overrides)
        overrides.update(operating_overrides(spec, job.pressure, job.speed))
        if job.replicate:
            overrides["wire.preload"] = overrides.get("wire.preload", spec.wire.preload) * preload_factor(job.replicate)
        model = compile_rig(spec, overrides, effects=job.effects)
        law = rig_friction_law(model.spec, job.friction, model.effects)
        traj = simulate_rig(model, job.duration, law, sample_rate=job.sample_rate, cutoff_hz=job.cutoff_hz)
        chain = SensorChain(sample_rate=job.sample_rate)
        ds = trajectory_dataset(traj, model.spec, chain=chain, seed=job.seed, directions=dict(job.directions) or None)
        features = extract_features(ds, job.settings)
        # a simulated run is matched by its peaks, never re-estimated: drop the FRF (~2 MB) it carries
        return SimResult(job, dataclasses.replace(features, frf=None), None, time.perf_counter() - start)
    except CalibError as exc:
        return SimResult(job, None, str(exc), time.perf_counter() - start)
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
        return SimResult(job, None, f"{type(exc).__name__}: {exc}", time.perf_counter() - start)


class Runner:
    """Runs jobs on an :class:`~calib.common.executor.Engine` (``workers`` local processes, 1: in this process;
    or the dask ``scheduler``'s workers, default ``$CALIB_SCHEDULER``) with a progress bar on stderr.

    ``cache`` (a dict, e.g. shared by the diagnoses of a benchmark) keeps every result by its job:
    a run is deterministic in its job (the sensor noise has its seed), so the same job is never
    simulated twice. ``n_jobs`` counts the jobs asked for, ``n_simulated`` those actually run."""

    def __init__(self, workers: int | None = None, progress: bool = True, cache: dict | None = None,
                 scheduler: str | None = None):
        self.workers = default_workers() if workers is None else max(int(workers), 1)
        self.progress = progress
        self.scheduler = scheduler
        self._engine = None
        self.cache = cache
        self.n_jobs = 0
        self.n_simulated = 0
        self.wall_s = 0.0

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        self.close(abort=exc_type is not None)

    def close(self, abort: bool = False):
        """Stop the engine's workers (``abort``: without waiting for the jobs they run, e.g. after Ctrl-C)."""
        if self._engine is not None:
            self._engine.close(abort)
            self._engine = None

    @property
    def engine(self) -> Engine:
        """The engine the jobs run on (started on first use)."""
        if self._engine is None:
            self._engine = Engine(self.workers, self.scheduler)
        return self._engine

    def map(self, fn, items: list, desc: str) -> list:
        """``[fn(item) for item in items]`` on the workers (``fn`` a module-level function), with progress."""
        from tqdm import tqdm

        items = list(items)
        out = []
        with tqdm(total=len(items), desc=desc, disable=not self.progress or not items, file=sys.stderr,
                  dynamic_ncols=True) as bar:
            if len(items) == 1 and self.engine.kind == "processes":
                out.append(fn(items[0]))
                bar.update(1)
            else:
                out = list(self.engine.map(fn, items, on_result=lambda i, r: bar.update(1)))
        return out

    def run(self, jobs: list[SimJob], desc: str) -> list[SimResult]:
        """Results of ``jobs`` in order."""
        from tqdm import tqdm

        jobs = list(jobs)
        if not jobs:
            return []
        start = time.perf_counter()
        cache = self.cache if self.cache is not None else {}
        todo = list(dict.fromkeys(j for j in jobs if j not in cache))
        bar = tqdm(total=len(todo), desc=desc, disable=not self.progress or not todo, file=sys.stderr, leave=True,
                   dynamic_ncols=True)
        try:
            if len(todo) == 1 and self.engine.kind == "processes":   # not worth a trip to a worker
                cache[todo[0]] = run_job(todo[0])
                bar.update(1)
            else:
                for j, r in zip(todo, self.engine.map(run_job, todo, on_result=lambda i, r: bar.update(1))):
                    cache[j] = r
        finally:
            bar.close()
        self.n_jobs += len(jobs)
        self.n_simulated += len(todo)
        self.wall_s += time.perf_counter() - start
        return [cache[j] for j in jobs]
