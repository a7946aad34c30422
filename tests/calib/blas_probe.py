"""Probes for tests/calib/test_blas_threads.py: record the BLAS thread count *inside* the work (at the
ERA of a feature extraction, at the entry of a rig simulation called by a job), importable by pool workers."""
from __future__ import annotations

SEEN: list = []


def blas_threads() -> int:
    from threadpoolctl import threadpool_info

    return max(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")


def install() -> None:
    """Wrap ``signals.era.free_decay_poles`` and ``model.rig.sim.simulate.simulate_rig`` (both looked up
    by their callers at call time) to record the thread count when they run."""
    import model.rig.sim.simulate as sim
    import signals.era as era

    for module, name in ((era, "free_decay_poles"), (sim, "simulate_rig")):
        real = getattr(module, name)
        if getattr(real, "probed", False):
            continue

        def probe(*args, _real=real, _name=name, **kwargs):
            SEEN.append((_name, blas_threads()))
            return _real(*args, **kwargs)

        probe.probed = True
        setattr(module, name, probe)


def probed_job(job):
    """A gap-diagnosis job (:func:`calib.gap.jobs.run_job`) with the probes in: (failure, SEEN)."""
    from calib.gap.jobs import run_job

    install()
    SEEN.clear()
    result = run_job(job)
    return result.failure, list(SEEN)


def small_job(seed: int = 1):
    """1.5 s of the thesis rig at 8 bar, 4 mm/s (three stick-slip cycles after the transient)."""
    from calib.data.features import FeatureSettings
    from calib.gap.jobs import SimJob

    return SimJob("thesis", "thesis-calibrated", "switch", (), (), 8e5, 4e-3, 1.5, 12_500.0, 0, seed,
                  FeatureSettings(transient_s=0.3))
