"""Withheld-effect benchmark of the gap diagnosis (issue 10 item 4): twin rigs whose effect is built in
higher fidelity than any candidate, datasets at five conditions, the labels kept apart from the data.

Cases (``CASES``): null rigs (nothing withheld: the baseline itself, two bushing sets, both friction laws); single
in-library effects at two strengths, each a *twin* (``model.rig.effects.twins``: ``bearing_body``
(a ring with inertia on a bearing seat, not a point mass), ``rig_frame`` (one frame body on clamps
under every ground attachment, not a spring under one console), ``pad_layer`` (a friction-layer
body per pad, not the stick spring), ``stribeck_friction`` (eq. 5.2's rise with a Stribeck drop and
a viscous rise, ADAMS law only), and two written here: ``knuckle_upright`` (the knuckle's upright
arms thinner, not a stiffness scale of the whole knuckle: answer structural_stiffness) and
``seal_friction`` (the piston seal takes a fixed force off the clamp, not a calibration factor:
answer pressure_calibration); and effects outside the library (``bushing_loss_factor``,
``guide_pin_compliance``, ``drive_compliance`` and ``carrier_arms``: the caliper carrier arms
thinner, in series with the pads' shear), which should come out ``unexplained``.

Conditions: training 6, 8, 10 bar at 4 mm/s and 8 bar at 8 mm/s; held out 12 bar at 6 mm/s; 6 s
each at 12.5 kHz, through the virtual sensor chain. Every "measured" run starts from a static state
with its wire preload perturbed by 3e-4 (relative, a seeded draw): a measurement is one realisation
of an irregular stick-slip, not the diagnosis' own replicate.

Data go to ``OUT/data/<case>/<condition>``, the answers to ``OUT/labels.json`` (apart), results to
``OUT/results.json`` and every diagnosis's JSON document to ``OUT/diagnoses/<case>.json``. Printed: per case the verdict, the winner and its held-out shrink; then top-1
category accuracy on the in-library cases, null accuracy, the rate of out-of-library cases called
``unexplained`` (and how many got a confident wrong category), the held-out shrink of the right
winners, and the wall times (the diagnoses share one run cache: the baseline and screening runs of a
bushing set are simulated once).

Run: ``python bench/gap_suite.py [--out out/gap_suite] [--cases NAME ...] [--no-adams] [--workers 2]
[--scheduler ADDRESS]`` (``--scheduler`` or ``$CALIB_SCHEDULER``: the datasets and the simulations on a dask
cluster, :mod:`calib.executor`; the workers need this checkout importable, e.g. ``pip install -e .``,
and ``bench/`` on their path for the suite's own twins: start them from the repository root).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from model.rig.effects.base import STRUCTURAL_PATHS, Effect  # noqa: E402
from model.rig.effects.twins import (BearingBody, BushingLossFactor, DriveCompliance, GuidePinCompliance,  # noqa: E402
                                     PadLayer, RigFrame, StribeckFriction, Twin)

TRAIN = ((6e5, 4e-3), (8e5, 4e-3), (10e5, 4e-3), (8e5, 8e-3))
HOLDOUT = ((12e5, 6e-3),)
DURATION = 6.0
PRELOAD_SPREAD = 3e-4
SUITE_CANDIDATES = ("mass@knuckle.hub", "mass@disc", "mass@caliper", "mount@JOINT_13", "mount@JOINT_14",
                    "mount@JOINT_9", "stiffness@knuckle", "stiffness@lca", "stiffness@uca", "friction_levels",
                    "pad_compliance", "pressure_centroid", "wire_damping", "pressure_calibration")


@dataclass(frozen=True)
class CarrierArms(Twin):
    """The knuckle's caliper carrier arms (members hub -> pin_top, hub -> pin_bot) with their section
    scaled by ``section_scale`` in both dimensions (bending stiffness ~ scale^4). Outside the library:
    no candidate softens part of a body; the arms sit in series with the pads' shear in the caliper
    loop, so pad compliance mimics them in part (a confident pad_compliance would be a wrong answer)."""
    name: str
    section_scale: float

    kind = "carrier_arms"
    category = "joint_compliance"
    answer = "outside"
    story = "thesis sec. 5.1.2: the flexible bodies come from CAD the thesis did not make; the carrier is part of the knuckle"
    parameter_fields = ("section_scale",)
    units = {"section_scale": ""}
    bounds = {"section_scale": (0.3, 2.0)}
    reaches: ClassVar[tuple] = STRUCTURAL_PATHS

    @property
    def location(self) -> str:
        return "knuckle"

    def transform_spec(self, spec):
        return _scaled_members(spec, "knuckle", (("hub", "pin_top"), ("hub", "pin_bot")), self.section_scale)


@dataclass(frozen=True)
class KnuckleUpright(Twin):
    """The knuckle's upright (members hub -> s_top -> top and hub -> s_bot, the arms to the ball
    joints) with their section scaled by ``section_scale`` (bending ~ scale^4): part of a flexible
    body softer, which a scale of the whole knuckle approximates."""
    name: str
    section_scale: float

    kind = "knuckle_upright"
    category = "structural_stiffness"
    answer = "structural_stiffness"
    story = "thesis sec. 5.1.2: the flexible bodies come from CAD the thesis did not make"
    parameter_fields = ("section_scale",)
    units = {"section_scale": ""}
    bounds = {"section_scale": (0.3, 2.0)}
    reaches: ClassVar[tuple] = STRUCTURAL_PATHS
    MEMBERS: ClassVar[tuple] = (("hub", "s_top"), ("s_top", "top"), ("hub", "s_bot"))

    @property
    def location(self) -> str:
        return "knuckle"

    def transform_spec(self, spec):
        return _scaled_members(spec, "knuckle", self.MEMBERS, self.section_scale)


def _scaled_members(spec, body_name, members, scale):
    from types import MappingProxyType

    body = spec.flex[body_name]
    new = tuple(dataclasses.replace(m, dims=tuple((k, v * scale) for k, v in m.dims)) if (m.a, m.b) in members else m
                for m in body.members)
    return dataclasses.replace(spec, flex=MappingProxyType({**spec.flex, body_name: dataclasses.replace(body, members=new)}))


@dataclass(frozen=True)
class SealFriction(Twin):
    """The piston seal takes ``drag`` N off the chamber force at every pressure (force = p A - drag),
    where a calibration error would scale it; the transducer still reads p."""
    name: str
    drag: float

    kind = "seal_friction"
    category = "pressure_calibration"
    answer = "pressure_calibration"
    story = "thesis sec. 3.1: the pressure is set by screwing a pin into the brake pipe; the piston seal holds some back"
    parameter_fields = ("drag",)
    units = {"drag": "N"}
    bounds = {"drag": (0.0, 1000.0)}
    scales = {"drag": "lin"}
    reaches: ClassVar[tuple] = ("stick_modes", "slip_modes", "break_away", "adams_run", "switch_run")

    @property
    def location(self) -> str:
        return "chamber"

    def transform_spec(self, spec):
        ch = spec.chamber
        return dataclasses.replace(spec, chamber=dataclasses.replace(ch, force=ch.force - self.drag))


@dataclass(frozen=True)
class Case:
    """name; bushings; friction law; twin (None: null); answer (category, "outside" or "none")."""
    name: str
    bushings: str
    friction: str
    twin: Effect | None
    answer: str


def cases() -> tuple[Case, ...]:
    cal, nom = "thesis-calibrated", "nominal"
    out = [Case("null_calibrated", cal, "switch", None, "none"), Case("null_nominal", nom, "switch", None, "none"),
           Case("null_calibrated_b", cal, "switch", None, "none")]
    strong = {"bearing": BearingBody("hub_bearing", "knuckle.hub", 3.0, 0.04, 2e8),
              "frame": RigFrame("rig_frame", 80.0, 1e7, 2000.0), "layer": PadLayer("pad_layer", 4e6, 250.0, 0.02),
              "upright": KnuckleUpright("upright", 0.75), "seal": SealFriction("seal", 300.0)}
    mild = {"bearing": BearingBody("hub_bearing", "knuckle.hub", 1.2, 0.04, 2e8),
            "frame": RigFrame("rig_frame", 40.0, 5e7, 2000.0), "layer": PadLayer("pad_layer", 1.14e7, 250.0, 0.02),
            "upright": KnuckleUpright("upright", 0.88), "seal": SealFriction("seal", 120.0)}
    for key in ("bearing", "frame", "layer", "upright", "seal"):
        for label, twin in (("mild", mild[key]), ("strong", strong[key])):
            out.append(Case(f"{key}_{label}", cal, "switch", twin, twin.answer))
    for label, twin in (("mild", StribeckFriction("stribeck", 2e-3, 0.05)),
                        ("strong", StribeckFriction("stribeck", 5e-3, 0.3))):
        out.append(Case(f"stribeck_{label}", cal, "adams", twin, twin.answer))
    for label, (a, b, c) in (("mild", (BushingLossFactor("rubber_bushings", 0.15, 40.0), GuidePinCompliance(
            "guide_pins", 2e7, 2000.0), DriveCompliance("drive_compliance", 2e6))),
                             ("strong", (BushingLossFactor("rubber_bushings", 0.4, 40.0), GuidePinCompliance(
                                 "guide_pins", 1e7, 1000.0), DriveCompliance("drive_compliance", 7e5)))):
        out += [Case(f"loss_factor_{label}", cal, "switch", a, "outside"),
                Case(f"guide_pins_{label}", cal, "switch", b, "outside"),
                Case(f"drive_{label}", cal, "switch", c, "outside"),
                Case(f"arms_{label}", cal, "switch", CarrierArms("carrier_arms", 0.85 if label == "mild" else 0.7),
                     "outside")]
    out.append(Case("null_adams", cal, "adams", None, "none"))   # last: the seeds of the others stay as they were
    return tuple(out)


def _cond_name(p, v) -> str:
    return f"p{p / 1e5:g}bar_v{v * 1e3:g}mms"


def _generate(args):
    """One 'measured' dataset of a case at one condition (worker process)."""
    case, p, v, seed, path = args
    from core.errors import CalibError

    try:
        _simulate_case(case, p, v, seed, path)
    except CalibError as exc:
        return f"{case.name} at {p / 1e5:g} bar, {v * 1e3:g} mm/s: {exc}"
    return None


def _simulate_case(case, p, v, seed, path):
    from calib.data.dataset import save_dataset
    from calib.data.rig_sim import operating_overrides, trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", case.bushings)
    rng = np.random.default_rng(seed)
    ov = {**operating_overrides(spec, p, v), "wire.preload": spec.wire.preload * (1 + PRELOAD_SPREAD * rng.normal())}
    model = compile_rig(spec, ov, effects=() if case.twin is None else (case.twin,))
    traj = simulate_rig(model, DURATION, rig_friction_law(model.spec, case.friction, model.effects))
    save_dataset(trajectory_dataset(traj, model.spec, seed=seed, provenance={"friction": case.friction}), path)


def generate(chosen, out: Path, workers: int, scheduler: str | None = None) -> dict:
    """Write every dataset of ``chosen`` (cached on disk) and the labels; {case: (train, holdout) paths}."""
    jobs, paths = [], {}
    index = {c.name: i for i, c in enumerate(cases())}   # a case's seeds do not depend on which cases are run
    for case in chosen:
        i = index[case.name]
        tr, ho = [], []
        for j, (p, v) in enumerate(TRAIN + HOLDOUT):
            path = out / "data" / case.name / _cond_name(p, v)
            (tr if (p, v) in TRAIN else ho).append(str(path))
            if not (path / "dataset.toml").exists():
                jobs.append((case, p, v, 1000 * i + j + 7, path))
        paths[case.name] = (tr, ho)
    failed = {}
    if jobs:
        t0 = time.perf_counter()
        from calib.executor import Engine

        with Engine(workers, scheduler) as engine:
            for job, err in zip(jobs, engine.map(_generate, jobs)):
                if err:
                    failed[job[0].name] = err
        print(f"generated {len(jobs)} datasets in {time.perf_counter() - t0:.0f} s", flush=True)
    for name, err in failed.items():
        print(f"{name}: skipped, its data could not be generated ({err})", flush=True)
        paths.pop(name, None)
    labels = json.loads((out / "labels.json").read_text()) if (out / "labels.json").exists() else {}
    labels |= {c.name: {"answer": c.answer, "twin": None if c.twin is None else c.twin.describe(),
                        "bushings": c.bushings, "friction": c.friction} for c in chosen}
    (out / "labels.json").write_text(json.dumps(labels, indent=2, default=str))
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/gap_suite")
    ap.add_argument("--cases", nargs="+", help="run only these cases")
    ap.add_argument("--no-adams", action="store_true", help="skip the ADAMS-law cases (stribeck)")
    ap.add_argument("--workers", type=int, default=2, help="local processes")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="a dask scheduler (default $CALIB_SCHEDULER, else local)")
    ap.add_argument("--all-candidates", action="store_true", help="every candidate of the rig (default: SUITE_CANDIDATES)")
    args = ap.parse_args(argv)
    from calib.gap.diagnose import diagnose
    from calib.gap.jobs import Runner

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    chosen = [c for c in cases() if (not args.cases or c.name in args.cases) and not (args.no_adams and c.friction == "adams")]
    t0 = time.perf_counter()
    paths = generate(chosen, out, args.workers, args.scheduler)
    t_gen = time.perf_counter() - t0
    results = json.loads((out / "results.json").read_text()) if (out / "results.json").exists() else {}
    cache: dict = {}
    with Runner(args.workers, progress=False, cache=cache, scheduler=args.scheduler) as runner:
        for case in chosen:
            if case.name not in paths:
                continue
            tr, ho = paths[case.name]
            t1 = time.perf_counter()
            d = diagnose(tr, rig="thesis", bushings=case.bushings, friction=case.friction, holdout=ho,
                         candidates=None if args.all_candidates else list(SUITE_CANDIDATES), runner=runner,
                         progress=False)
            doc = d.to_dict()
            (out / "diagnoses").mkdir(exist_ok=True)
            from calib.jsonout import to_json_ready

            (out / "diagnoses" / f"{case.name}.json").write_text(json.dumps(to_json_ready(doc), indent=1))
            w = doc["winner"]
            results[case.name] = {"answer": case.answer, "verdict": doc["verdict"],
                                  "winner": None if w is None else w["effect"],
                                  "category": None if w is None else w["category"],
                                  "parameters": None if w is None else w["parameters"],
                                  "shrink_train": None if w is None else w["shrink_train"],
                                  "shrink_holdout": None if w is None else w["shrink_holdout"],
                                  "best": [(r["effect"], r["category"], r["evidence"], r["stage"]) for r in doc["ranking"][:3]],
                                  "gap": doc["gap"]["train"], "ambiguous_with": doc["ambiguous_with"],
                                  "residual": doc["residual"], "notes": doc["notes"],
                                  "wall_s": time.perf_counter() - t1, "simulated": doc["timing"]["simulated"]}
            r = results[case.name]
            print(f"{case.name:22s} answer {case.answer:22s} verdict {r['verdict']:18s} "
                  f"{(r['winner'] or '-'):20s} {(r['category'] or '-'):22s} shrink held out "
                  f"{'-' if r['shrink_holdout'] is None else format(r['shrink_holdout'], '.0%'):>5s} "
                  f"({r['wall_s']:.0f} s, {r['simulated']} runs)", flush=True)
            (out / "results.json").write_text(json.dumps(results, indent=2, default=str))
    t_all = time.perf_counter() - t0
    score(results, t_gen, t_all)
    return 0


def score(results: dict, t_gen: float = float("nan"), t_all: float = float("nan")) -> dict:
    inlib = {k: r for k, r in results.items() if r["answer"] not in ("none", "outside")}
    null = {k: r for k, r in results.items() if r["answer"] == "none"}
    outside = {k: r for k, r in results.items() if r["answer"] == "outside"}
    right = [r for r in inlib.values() if r["verdict"] == "effect" and r["category"] == r["answer"]]
    top1 = len(right) / len(inlib) if inlib else float("nan")
    null_ok = sum(r["verdict"] == "no_significant_gap" for r in null.values()) / len(null) if null else float("nan")
    unexpl = sum(r["verdict"] == "unexplained" for r in outside.values()) / len(outside) if outside else float("nan")
    wrong = sum(r["verdict"] == "effect" for r in outside.values())
    shrinks = [r["shrink_holdout"] for r in right if r["shrink_holdout"] is not None]
    summary = {"top1_category_in_library": top1, "n_in_library": len(inlib), "null_no_significant_gap": null_ok,
               "n_null": len(null), "outside_unexplained": unexpl, "n_outside": len(outside),
               "outside_confident_wrong": wrong, "heldout_shrink_mean": float(np.mean(shrinks)) if shrinks else None,
               "heldout_shrink_min": float(np.min(shrinks)) if shrinks else None}
    print(f"top-1 category, in-library single effects: {top1:.0%} ({len(right)}/{len(inlib)}; target >= 90 %)")
    print(f"null cases -> no_significant_gap: {null_ok:.0%} (of {len(null)}; target >= 95 %)")
    print(f"out-of-library -> unexplained: {unexpl:.0%} (of {len(outside)}; {wrong} confident wrong; target >= 80 %)")
    if shrinks:
        print(f"held-out gap shrink, right winners: mean {np.mean(shrinks):.0%}, min {np.min(shrinks):.0%} "
              f"(target >= 80 %)")
    print(f"wall: datasets {t_gen:.0f} s, all {t_all:.0f} s")
    return summary


if __name__ == "__main__":
    raise SystemExit(main())
