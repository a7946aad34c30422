"""Withheld-effect benchmark of the gap diagnosis (issues 10 and 16): randomized twin rigs, a calibration
split on which the verdict's thresholds are chosen once, and a test split that is never used to
choose anything.

Cases (:func:`draw_cases`, seeded per split): *in-library* effects, each a twin built in higher
fidelity than any candidate (:mod:`model.rig.effects.twins`) at a random location, amount and
variant, in the range where the effect is of its category and no new mode of the twin's own enters
the band (a frame clamped to a beam table is stiff: its own modes at 200-1200 Hz; a softer one adds
modes no single candidate has, and is a case for ``unexplained``) -- a ring with inertia on a seat
at the hub, the caliper or the disc (answer added_mass); a frame under every ground attachment on
four clamps, or a console on a frame piece (compliant_mount:
the candidates are a massless spring under one console and a massless-spring foundation of fixed
mass); a pad friction layer with mass (pad_compliance); a member group thinner in section, mass
kept (structural_stiffness: the candidates scale a group's or a body's stiffness); a piston seal
whose drag grows with sqrt(pressure) (pressure_calibration: the candidate is affine); rubber
hysteresis in every bushing (structural_damping: the candidate scales damping); *outside* effects
(guide-pin and ball-joint compliance, a compliance in series with the wire, a loose part resonating
in the band) that should come out ``unexplained`` or as an ambiguous set that makes no wrong single
claim; and *nulls* (nothing withheld; two bushing sets, the modal cut-off 400 or 800 Hz -- a
numerically different but equivalent model --, random preload and sensor noise).

Conditions: training 6, 8, 10 bar at 4 mm/s and 8 bar at 8 mm/s; held out 12 bar at 6 mm/s; 6 s
each at 12.5 kHz through the virtual sensor chain, the switch law (the ADAMS law is ~10x slower).
Every "measured" run starts from a static state with its wire preload perturbed by a seeded draw
(relative sd 3e-4): one realisation of an irregular stick-slip.

Printed per split: per case the answer, the ranking's top-1 category, the verdict and its claim,
the winner's held-out shrink and whether its 95 % interval covers the truth's equivalent amount
(:func:`equivalent_amount`); then the ranking's top-1 accuracy (in-library), the verdict's accuracy
per class (in-library right, nulls ``no_significant_gap``, outside ``unexplained`` or an ambiguous
set without a wrong single claim), held-out shrink and coverage of the right winners, with counts.
The calibration split chooses the catch-all prior and the claim probability
(:func:`choose_thresholds`, re-scoring the stored evidences, no new runs) and prints the grid; the
test split is scored with the library's thresholds (:data:`calib.gap.likelihood.CATCH_ALL_PRIOR`,
:data:`calib.gap.likelihood.CLAIM_PROBABILITY`), which must be the calibration's choice: the run
says whether they are.

Labels reconciled (:data:`SAME_PHYSICS`): a softer console body (``stiffness@con1/2/3``) is the
compliance between the suspension and ground that a compliant mount is, and the tie rod is in series
with its console's mount (JOINT_9) on one load path to ground (the same physics below the rod's own
bending modes; added after the calibration split named a rig frame by the tie rod's stiffness), so a
rig-frame or console twin named by one of them is right; an ambiguous set that contains the answer
counts as right for the verdict.

The ``pairs`` split (issue 17 item 3, :data:`PAIR_KINDS`, seed 7000): seven two-effect twins, each two
higher-fidelity twins of different categories drawn as above and applied together (answer "A+B"),
interleaved with five single-effect twins of the test split (:data:`PAIR_SINGLES`, the same twins
and data seeds). Printed (:func:`score_pairs`): the right pair of categories among the ranking's
first three entries (each member right by :func:`_right`), and single-effect cases with no pair
reported; the pair thresholds are :mod:`calib.gap.pairs`' (chosen before any case ran).

Data go to ``OUT/data/<split>/<case>/<condition>``, the answers to ``OUT/labels_<split>.json``
(apart from the data), results to ``OUT/results_<split>.json`` (a rerun resumes) and every
diagnosis's JSON document to ``OUT/diagnoses/<split>/<case>.json``.

Run: ``python bench/gap_suite.py [--out out/gap_suite] [--split calibration test] [--cases NAME ...] [--workers 2]
[--scheduler ADDRESS]`` (``--scheduler`` or ``$CALIB_SCHEDULER``: the diagnoses' simulations on a dask cluster,
:mod:`calib.common.executor`; start its workers from the repository root with this checkout installed).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from model.rig.effects.base import Effect  # noqa: E402

TRAIN = ((6e5, 4e-3), (8e5, 4e-3), (10e5, 4e-3), (8e5, 8e-3))
HOLDOUT = ((12e5, 6e-3),)
DURATION = 6.0
PRELOAD_SPREAD = 3e-4
SPLITS = {"calibration": {"seed": 1000, "in_library": 5, "null": 20, "outside": 3},
          "test": {"seed": 5000, "in_library": 3, "null": 10, "outside": 3},
          "pairs": {"seed": 7000}}
# the pairs split (issue 17 item 3): two-effect twins, each pair of kinds of different categories drawn
# from the split's seed, and single-effect cases reused from the test split (the same twins and data seeds)
PAIR_KINDS = (("bearing", "section"), ("bearing", "console"), ("section", "frame"), ("bearing", "layer"),
              ("layer", "section"), ("console", "section"), ("bearing", "seal"))
PAIR_SINGLES = ("bearing_0", "section_0", "console_0", "frame_0", "layer_0")
IN_LIBRARY = ("bearing", "frame", "console", "layer", "section", "seal", "loss")
OUTSIDE = ("guide_pins", "drive", "ball_joints", "resonator")
SECTIONS = {"knuckle_upright": ("knuckle", (("hub", "s_top"), ("s_top", "top"), ("hub", "s_bot"))),
            "knuckle_carrier": ("knuckle", (("hub", "pin_top"), ("hub", "pin_bot"))),
            "lca_arms": ("lca", (("b3", "b5"), ("b4", "b5"))),
            "uca": ("uca", (("b1", "arm"), ("arm", "bj"), ("b2", "bj")))}
# categories that are the same physics for a given answer (module docstring): (answer, category, location prefix)
SAME_PHYSICS = (("compliant_mount", "structural_stiffness", ("con1", "con2", "con3", "tierod")),)
PRIOR_GRID = (0.5, 0.1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8, 1e-10)
CLAIM_GRID = (0.5, 0.7, 0.8, 0.9, 0.95, 0.99)


@dataclass(frozen=True)
class Case:
    """name; bushings; friction law; twin (None: null); answer (category, "outside" or "none");
    cutoff_hz of the data's simulation; seed of the data."""
    name: str
    bushings: str
    friction: str
    twin: Effect | None
    answer: str
    cutoff_hz: float = 400.0
    seed: int = 0
    note: str = field(default="", compare=False)
    second: Effect | None = None

    @property
    def effects(self) -> tuple:
        return tuple(e for e in (self.twin, self.second) if e is not None)


def _log_uniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _twin(kind: str, rng):
    from model.rig.effects.structural import FramedMount
    from model.rig.effects.twins import (BallJointCompliance, BearingBody, BushingLossFactor, DriveCompliance,
                                         GuidePinCompliance, PadLayer, Resonator, RigFrame, SealDrag, SectionScale)

    if kind == "bearing":
        node = ["knuckle.hub", "caliper", "disc"][rng.integers(3)]
        return BearingBody("bearing", node, rng.uniform(0.4, 3.0), rng.uniform(0.03, 0.06), _log_uniform(rng, 1e8, 1e9))
    if kind == "frame":
        return RigFrame("rig_frame", rng.uniform(20.0, 80.0), _log_uniform(rng, 3e7, 3e8), rng.uniform(500.0, 3000.0))
    if kind == "console":
        k = _log_uniform(rng, 2e7, 2e8)
        return FramedMount("console", ["JOINT_13", "JOINT_14", "JOINT_9"][rng.integers(3)], rng.uniform(0.5, 3.0), k,
                           k * 0.01 * rng.uniform(0.5, 2.0))
    if kind == "layer":
        return PadLayer("pad_layer", _log_uniform(rng, 6e6, 3e7), rng.uniform(100.0, 400.0), rng.uniform(0.005, 0.03))
    if kind == "section":
        label = list(SECTIONS)[rng.integers(len(SECTIONS))]
        body, members = SECTIONS[label]
        scale = rng.uniform(0.7, 0.92) if rng.uniform() < 0.75 else rng.uniform(1.1, 1.3)
        return SectionScale(f"section_{label}", body, members, scale)
    if kind == "seal":
        return SealDrag("seal", rng.uniform(80.0, 400.0))
    if kind == "loss":
        return BushingLossFactor("rubber_bushings", rng.uniform(0.1, 0.4), rng.uniform(30.0, 60.0))
    if kind == "guide_pins":
        return GuidePinCompliance("guide_pins", _log_uniform(rng, 5e6, 5e7), _log_uniform(rng, 500.0, 5000.0))
    if kind == "drive":
        return DriveCompliance("drive_compliance", _log_uniform(rng, 5e5, 5e6))
    if kind == "ball_joints":
        return BallJointCompliance("ball_joints", _log_uniform(rng, 1e7, 1e8))
    if kind == "resonator":
        return Resonator("resonator", ["caliper", "knuckle.steer", "lca.b5"][rng.integers(3)], rng.uniform(0.1, 0.5),
                         rng.uniform(40.0, 150.0))
    raise ValueError(kind)


def draw_cases(split: str) -> tuple[Case, ...]:
    """The cases of ``split`` (module docstring), drawn from the split's own seed."""
    conf = SPLITS[split]
    rng = np.random.default_rng(conf["seed"])
    out = []
    if split == "pairs":
        for i, (ka, kb) in enumerate(PAIR_KINDS):
            a, b = _twin(ka, rng), _twin(kb, rng)
            b = type(b)(**{**{f: getattr(b, f) for f in b.__dataclass_fields__}, "name": f"{b.name}_2"}) \
                if b.name == a.name else b
            answer = "+".join(sorted((getattr(a, "answer", a.category), getattr(b, "answer", b.category))))
            out.append(Case(f"pair_{ka}_{kb}", "thesis-calibrated", "switch", a, answer, seed=int(rng.integers(1 << 30)),
                            second=b))
        singles = [c for c in draw_cases("test") if c.name in PAIR_SINGLES]
        mixed = [c for i in range(len(out)) for c in (out[i], singles[i] if i < len(singles) else None) if c]
        return tuple(mixed)       # interleaved: a run stopped early has measured both kinds
    for kind in IN_LIBRARY:
        for i in range(conf["in_library"]):
            t = _twin(kind, rng)
            out.append(Case(f"{kind}_{i}", "thesis-calibrated", "switch", t, getattr(t, "answer", t.category),
                            seed=int(rng.integers(1 << 30))))
    for kind in OUTSIDE:
        for i in range(conf["outside"]):
            t = _twin(kind, rng)
            out.append(Case(f"{kind}_{i}", "thesis-calibrated", "switch", t, "outside", seed=int(rng.integers(1 << 30))))
    for i in range(conf["null"]):
        bushings = "thesis-calibrated" if i % 2 == 0 else "nominal"
        cutoff = 1000.0 if i % 4 in (1, 2) else 400.0
        out.append(Case(f"null_{i}", bushings, "switch", None, "none", cutoff, int(rng.integers(1 << 30)),
                        f"cut-off {cutoff:g} Hz"))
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
    simulate_twin_dataset(path, p, v, seed, bushings=case.bushings, effects=case.effects, friction=case.friction,
                          cutoff_hz=case.cutoff_hz)


def simulate_twin_dataset(path, p, v, seed, *, bushings, effects, friction, cutoff_hz, duration=DURATION,
                          rig="thesis"):
    """A "measured" dataset at ``path``: the ``rig`` with ``bushings`` and the withheld ``effects`` at ``p``
    Pa, ``v`` m/s, its wire preload perturbed by a seeded :data:`PRELOAD_SPREAD`, through the sensor chain
    (the parameter-bias benchmark's data too, bench/bias_suite.py)."""
    from calib.data.dataset import save_dataset
    from calib.data.rig_sim import operating_overrides, trajectory_dataset
    from model.rig.compile import compile_rig
    from model.rig.friction import rig_friction_law
    from model.rig.sim.simulate import simulate_rig
    from model.rig.spec.load import load_rig

    spec = load_rig(rig, bushings)
    rng = np.random.default_rng(seed)
    ov = {**operating_overrides(spec, p, v), "wire.preload": spec.wire.preload * (1 + PRELOAD_SPREAD * rng.normal())}
    model = compile_rig(spec, ov, effects=effects)
    traj = simulate_rig(model, duration, rig_friction_law(model.spec, friction, model.effects), cutoff_hz=cutoff_hz)
    save_dataset(trajectory_dataset(traj, model.spec, seed=seed, provenance={"friction": friction}), path)


def generate(split: str, chosen, out: Path, workers: int) -> dict:
    """Write every dataset of ``chosen`` (cached on disk) and the labels; {case: (train, holdout) paths}."""
    jobs, paths = [], {}
    for case in chosen:
        tr, ho = [], []
        for j, (p, v) in enumerate(TRAIN + HOLDOUT):
            path = out / "data" / split / case.name / _cond_name(p, v)
            (tr if (p, v) in TRAIN else ho).append(str(path))
            if not (path / "dataset.toml").exists():
                jobs.append((case, p, v, case.seed + j, path))
        paths[case.name] = (tr, ho)
    failed = {}
    if jobs:
        t0 = time.perf_counter()
        with ProcessPoolExecutor(workers) as ex:
            for job, err in zip(jobs, ex.map(_generate, jobs)):
                if err:
                    failed[job[0].name] = err
        print(f"generated {len(jobs)} datasets in {time.perf_counter() - t0:.0f} s", flush=True)
    for name, err in failed.items():
        print(f"{name}: skipped, its data could not be generated ({err})", flush=True)
        paths.pop(name, None)
    labels = {c.name: {"answer": c.answer, "twin": None if c.twin is None else c.twin.describe(), "note": c.note,
                       "second": None if c.second is None else c.second.describe(),
                       "bushings": c.bushings, "friction": c.friction, "cutoff_hz": c.cutoff_hz} for c in chosen}
    (out / f"labels_{split}.json").write_text(json.dumps(labels, indent=2, default=str))
    return paths


def equivalent_amount(case: Case, cand_name: str):
    """The truth's equivalent amount in candidate ``cand_name``'s parameters: the amount along its first
    direction whose stick-state modes (eigen-analysis at the rig file's pressure, noise-free) are
    closest to the twin's, least squares of ln f over the modes in 15-220 Hz the two share (matched by
    MAC and frequency); {path: SI value}, or None when no mode matches."""
    from calib.gap.candidates import select_candidates
    from calib.gap.compare import _assign
    from calib.gap.modal import modal_curve, ods_projection, stick_eigenmodes
    from model.rig.compile import compile_rig
    from model.rig.spec.load import load_rig
    from scipy import optimize

    spec = load_rig("thesis", case.bushings)
    proj = ods_projection(spec)
    c = next(x for x in select_candidates(spec) if x.name == cand_name)
    truth = stick_eigenmodes(compile_rig(spec, effects=(case.twin,)), proj)
    band = [(f, sh, -i) for i, (f, sh) in enumerate(zip(truth.frequency, truth.ods_shape)) if 15.0 <= f <= 220.0]
    if not band or "stick_modes" not in c.effect.reaches:
        return None
    key = ("bench", case.bushings, proj.round(12).tobytes())
    cur = modal_curve(spec, c, 0, proj, key)

    def cost(u):
        s = math.exp(u) if cur.log_grid else u
        modes = cur.modes_near(s)
        got = _assign(band, [(f, sh, t) for t, f, z, sh in modes])
        if not got:
            return 1e9
        return sum(math.log(band[i][0] / modes[[m[0] for m in modes].index(t)][1]) ** 2 for i, (t, _) in got.items()) \
            + 0.1 * (len(band) - len(got))

    us = sorted({u for u, _ in cur.points})
    vals = [cost(u) for u in us]
    i = int(np.argmin(vals))
    lo, hi = us[max(i - 1, 0)], us[min(i + 1, len(us) - 1)]
    res = optimize.minimize_scalar(cost, bounds=(lo, hi), method="bounded") if hi > lo else None
    u = float(res.x) if res is not None and res.fun <= vals[i] else us[i]
    s = np.zeros(c.n_directions)
    s[0] = math.exp(u) if cur.log_grid else u
    return c.parameters_at(s)


def run_split(split: str, out: Path, workers: int, names=None, scheduler: str | None = None) -> dict:
    from calib.gap.diagnose import DiagnosisSettings, diagnose
    from calib.gap.jobs import Runner
    from calib.inputs.rig_inputs import RigSelection
    from calib.present.jsonout import to_json_ready

    chosen = [c for c in draw_cases(split) if not names or c.name in names]
    t0 = time.perf_counter()
    paths = generate(split, chosen, out, workers)
    t_gen = time.perf_counter() - t0
    rfile = out / f"results_{split}.json"
    results = json.loads(rfile.read_text()) if rfile.exists() else {}
    (out / "diagnoses" / split).mkdir(parents=True, exist_ok=True)
    with Runner(workers, progress=False, cache={}, scheduler=scheduler) as runner:
        for case in chosen:
            if case.name not in paths or case.name in results:
                continue
            tr, ho = paths[case.name]
            t1 = time.perf_counter()
            # forward selection of a second effect is opt-in in the product (calib diagnose --pairs); the pairs
            # split measures it, the other splits measure the default diagnosis
            d = diagnose(tr, selection=RigSelection("thesis", case.bushings), friction=case.friction, holdout=ho, runner=runner,
                         progress=False, settings=DiagnosisSettings(pairs=split == "pairs"))
            doc = to_json_ready(d.to_dict())
            (out / "diagnoses" / split / f"{case.name}.json").write_text(json.dumps(doc, indent=1))
            w = doc["winner"]
            rec = {"answer": case.answer, "verdict": doc["verdict"], "winner": None if w is None else w["effect"],
                   "category": None if w is None else w["category"], "ambiguous_categories": doc["ambiguous_categories"],
                   "top1": _top1(doc), "category_posterior": doc["category_posterior"],
                   "candidates": [(r["effect"], r["category"], r["location"], r["log_evidence"], r["holdout_worse"])
                                  for r in doc["ranking"]],
                   "log_evidence_catch_all": doc["log_evidence"]["catch_all"],
                   "log_evidence_spans": doc["log_evidence"].get("category_span", {}),
                   "shrink_holdout": None if w is None else w["shrink_holdout"],
                   "parameters": None if w is None else w["parameters"], "intervals_95": None if w is None else
                   w["intervals_95"], "gap": doc["gap"]["train"], "wall_s": time.perf_counter() - t1,
                   "simulated": doc["timing"]["simulated"], "note": case.note,
                   "twin": None if case.twin is None else case.twin.describe(),
                   "ranking_categories": [r.get("categories") or [r["category"]] for r in doc["ranking"][:5]],
                   "ranking_locations": [[m["location"] for m in r.get("members", [r])] for r in doc["ranking"][:5]],
                   "pairs_tried": [{k: t[k] for k in ("effects", "log_evidence_vs_best_single", "occam_cost",
                                                      "closes_what_the_single_leaves", "shares", "reported", "why",
                                                      "stage", "parameters")} for t in doc.get("pairs_tried", [])],
                   "pair_reported": any(r.get("kind") == "pair" for r in doc["ranking"])}
            best = w or next((r for r in doc["ranking"] if r["stage"] == "confirmed"), None)
            if case.second is None and case.twin is not None and best is not None and best["category"] == case.answer:
                try:
                    eq = equivalent_amount(case, best["effect"])
                except Exception as exc:     # the benchmark goes on; the reason is kept
                    eq = {"error": f"{type(exc).__name__}: {exc}"}
                rec["equivalent"] = {"effect": best["effect"], "amount": eq, "intervals_95": best["intervals_95"],
                                     "shrink_holdout": best["shrink_holdout"]}
            results[case.name] = rec
            print(_line(case.name, rec), flush=True)
            rfile.write_text(json.dumps(results, indent=1, default=str))
    print(f"{split}: datasets {t_gen:.0f} s, all {time.perf_counter() - t0:.0f} s", flush=True)
    return results


def _top1(doc) -> str | None:
    post = [(k, p) for k, p in doc["category_posterior"].items() if k != "catch_all"]
    return max(post, key=lambda kv: kv[1])[0] if post else None


def _line(name, r) -> str:
    claim = ",".join(r["ambiguous_categories"]) if r["ambiguous_categories"] else (r["category"] or "-")
    sh = r.get("equivalent", {}).get("shrink_holdout") if r.get("equivalent") else r["shrink_holdout"]
    return (f"{name:18s} answer {r['answer']:22s} top-1 {str(r['top1']):22s} verdict {r['verdict']:18s} {claim:30s} "
            f"shrink held out {'-' if sh is None else format(sh, '.0%'):>5s}  cover {_covers(r)!s:5s} "
            f"({r['wall_s']:.0f} s, {r['simulated']} runs)")


def _right(answer: str, category: str | None, location: str = "") -> bool:
    if category == answer:
        return True
    return any(a == answer and c == category and any(location.startswith(p) or location == p for p in locs)
               for a, c, locs in SAME_PHYSICS)


def _covers(r) -> bool | None:
    """The right winner's 95 % interval covers the truth's equivalent amount (first direction's parameters)."""
    eq = r.get("equivalent")
    if not eq or not isinstance(eq.get("amount"), dict) or "error" in eq["amount"]:
        return None
    iv = eq["intervals_95"]
    keys = [k for k in eq["amount"] if k in iv and iv[k][0] != iv[k][1]]
    if not keys:
        return None
    return all(iv[k][0] <= eq["amount"][k] <= iv[k][1] for k in keys)


def rescore(r: dict, prior: float, claim: float) -> tuple[str, list]:
    """The verdict of a stored result under other thresholds (no new runs): (verdict, claimed categories)."""
    from calib.gap.likelihood import category_posterior, verdict_from

    if r["verdict"] == "no_significant_gap":
        return "no_significant_gap", []
    entries = [(c, le) for _, c, _, le, _ in r["candidates"]] + list(r.get("log_evidence_spans", {}).items())
    post = category_posterior(entries, r["log_evidence_catch_all"], prior)
    v, cats = verdict_from(post, claim)
    if v == "effect":
        best = max((x for x in r["candidates"] if x[1] == cats[0]), key=lambda x: x[3])
        if best[4]:
            return "unexplained", []
    return v, cats


def _location_of(r, category):
    best = max((x for x in r["candidates"] if x[1] == category), key=lambda x: x[3], default=None)
    return "" if best is None else best[2]


def score(results: dict, prior: float, claim: float, quiet: bool = False) -> dict:
    """Scores of ``results`` under thresholds (``prior``, ``claim``) (module docstring)."""
    inlib = {k: r for k, r in results.items() if r["answer"] not in ("none", "outside")}
    null = {k: r for k, r in results.items() if r["answer"] == "none"}
    outside = {k: r for k, r in results.items() if r["answer"] == "outside"}
    top1 = [k for k, r in inlib.items() if r["top1"] and _right(r["answer"], r["top1"], _location_of(r, r["top1"]))]
    right, shrinks, covers = [], [], []
    for k, r in inlib.items():
        v, cats = rescore(r, prior, claim)
        if v == "effect" and any(_right(r["answer"], c, _location_of(r, c)) for c in cats):
            right.append(k)
            eq = r.get("equivalent") or {}
            if eq.get("shrink_holdout") is not None:
                shrinks.append(eq["shrink_holdout"])
            cv = _covers(r)
            if cv is not None:
                covers.append(cv)
    null_ok = [k for k, r in null.items() if rescore(r, prior, claim)[0] == "no_significant_gap"]
    out_ok = []
    for k, r in outside.items():
        v, cats = rescore(r, prior, claim)
        if v == "unexplained" or (v == "effect" and len(cats) > 1):
            out_ok.append(k)
    s = {"top1": len(top1), "verdict_right": len(right), "n_in_library": len(inlib), "null_ok": len(null_ok),
         "n_null": len(null), "outside_ok": len(out_ok), "n_outside": len(outside),
         "outside_unexplained": sum(rescore(r, prior, claim)[0] == "unexplained" for r in outside.values()),
         "shrink_80": sum(x >= 0.8 for x in shrinks), "n_shrink": len(shrinks), "shrink_mean": float(np.mean(shrinks))
         if shrinks else None, "covered": sum(covers), "n_cover": len(covers)}
    if not quiet:
        def pct(a, b):
            return f"{100 * a / b:.0f} % ({a}/{b})" if b else "- (0)"
        print(f"  ranking top-1 category, in-library twins: {pct(s['top1'], s['n_in_library'])} (target >= 90 %)")
        print(f"  verdict names the right category, in-library: {pct(s['verdict_right'], s['n_in_library'])}")
        print(f"  nulls -> no_significant_gap: {pct(s['null_ok'], s['n_null'])} (target >= 95 %)")
        print(f"  outside -> unexplained or an ambiguous set: {pct(s['outside_ok'], s['n_outside'])} (strictly "
              f"unexplained {s['outside_unexplained']}; target >= 80 %)")
        print(f"  held-out shrink >= 80 % of right winners: {pct(s['shrink_80'], s['n_shrink'])}"
              + (f", mean {s['shrink_mean']:.0%}" if s["shrink_mean"] is not None else "") + " (target >= 80 %)")
        print(f"  95 % interval covers the equivalent amount: {pct(s['covered'], s['n_cover'])} (target >= 80 %)")
    return s


def _right_pair(answer: str, cats: list, locs: list) -> bool:
    """A ranking entry of two categories is the answer's pair (each member right, :func:`_right`)."""
    want = answer.split("+")
    if len(cats) != 2 or len(want) != 2:
        return False
    return any(_right(want[0], cats[i], locs[i]) and _right(want[1], cats[1 - i], locs[1 - i]) for i in (0, 1))


def score_pairs(results: dict) -> dict:
    """The pairs split's acceptance (issue 17): the right pair of categories among the ranking's first
    three entries (two-effect cases); no pair reported (single-effect cases). Prints counts."""
    two = {k: r for k, r in results.items() if "+" in r["answer"]}
    one = {k: r for k, r in results.items() if "+" not in r["answer"] and r["answer"] not in ("none", "outside")}
    top3 = [k for k, r in two.items() if any(_right_pair(r["answer"], c, l) for c, l in
                                             zip(r["ranking_categories"][:3], r["ranking_locations"][:3]))]
    top1 = [k for k, r in two.items() if r["ranking_categories"] and _right_pair(r["answer"], r["ranking_categories"][0],
                                                                                 r["ranking_locations"][0])]
    reported = [k for k, r in two.items() if r["pair_reported"]]
    single_ok = [k for k, r in one.items() if not r["pair_reported"]]
    single_top1 = [k for k, r in one.items() if r["ranking_categories"] and len(r["ranking_categories"][0]) == 1
                   and _right(r["answer"], r["ranking_categories"][0][0], r["ranking_locations"][0][0])]

    def pct(a, b):
        return f"{100 * len(a) / b:.0f} % ({len(a)}/{b})" if b else "- (0)"
    print(f"  two-effect twins, the right pair of categories in the ranking's top 3: {pct(top3, len(two))} "
          f"(target >= 70 %); first: {pct(top1, len(two))}; a pair reported: {pct(reported, len(two))}")
    print(f"  single-effect twins not reported as pairs: {pct(single_ok, len(one))} (target >= 90 %); ranking "
          f"first the right single: {pct(single_top1, len(one))}")
    return {"top3": len(top3), "top1": len(top1), "n_two": len(two), "reported": len(reported),
            "single_ok": len(single_ok), "n_one": len(one), "single_top1": len(single_top1)}


def choose_thresholds(results: dict) -> tuple[float, float]:
    """(catch-all prior, claim probability) maximizing the smallest of the verdict's class accuracies
    relative to their targets (in-library 90 %, nulls 95 %, outside 80 %) on ``results``; ties: the
    larger prior (the catch-all's benefit of the doubt), then the larger claim. Prints the grid."""
    best, table = None, []
    for prior in PRIOR_GRID:
        for claim in CLAIM_GRID:
            s = score(results, prior, claim, quiet=True)
            ratios = [s["verdict_right"] / s["n_in_library"] / 0.9 if s["n_in_library"] else 1.0,
                      s["null_ok"] / s["n_null"] / 0.95 if s["n_null"] else 1.0,
                      s["outside_ok"] / s["n_outside"] / 0.8 if s["n_outside"] else 1.0]
            key = (min(ratios), sum(ratios), prior, claim)
            table.append((prior, claim, s, min(ratios)))
            if best is None or key > best[0]:
                best = (key, prior, claim)
    print("  thresholds grid (catch-all prior x claim): in-library right / outside ok / min ratio to target")
    for prior in PRIOR_GRID:
        cells = [f"{s['verdict_right']:2d}/{s['outside_ok']:2d} {m:4.2f}" for p, c, s, m in table if p == prior]
        print(f"    prior {prior:7.0e}: " + "  ".join(cells) + f"   (claims {', '.join(f'{c:g}' for c in CLAIM_GRID)})")
    return best[1], best[2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/gap_suite")
    ap.add_argument("--split", nargs="+", default=["calibration", "test"], choices=list(SPLITS))
    ap.add_argument("--cases", nargs="+", help="run only these cases")
    ap.add_argument("--workers", type=int, default=2, help="local processes")
    ap.add_argument("--scheduler", metavar="ADDRESS",
                    help="the diagnoses' simulations on a dask scheduler (default $CALIB_SCHEDULER, else local)")
    args = ap.parse_args(argv)
    from calib.gap import likelihood as LK
    from calib.gap import pairs as PR

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    chosen = None
    for split in args.split:
        results = run_split(split, out, args.workers, args.cases, args.scheduler)
        if split == "pairs":
            print(f"pairs split ({len(results)} cases), the library's thresholds (calib.gap.pairs: prior odds "
                  f"{PR.PAIR_PRIOR:g}, closes >= {PR.MIN_CLOSE:g}, share >= {PR.MIN_SHARE:g}; chosen before any case ran)")
            score_pairs(results)
        elif split == "calibration":
            prior, claim = choose_thresholds(results)
            chosen = (prior, claim)
            print(f"calibration split ({len(results)} cases): chosen catch-all prior {prior:g}, claim {claim:g}")
            score(results, prior, claim)
            (out / "thresholds.json").write_text(json.dumps({"catch_all_prior": prior, "claim_probability": claim,
                                                             "split": "calibration", "cases": len(results)}))
        else:
            prior, claim = LK.CATCH_ALL_PRIOR, LK.CLAIM_PROBABILITY
            src = json.loads((out / "thresholds.json").read_text()) if (out / "thresholds.json").exists() else None
            same = src is not None and (src["catch_all_prior"], src["claim_probability"]) == (prior, claim)
            print(f"{split} split ({len(results)} cases), the library's thresholds: catch-all prior {prior:g}, claim "
                  f"{claim:g} ({'the calibration split chose them' if same else 'NOT the calibration choice ' + str(src)})")
            score(results, prior, claim)
    del chosen
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
