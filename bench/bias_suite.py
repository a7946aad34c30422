"""Parameter-bias benchmark of the calibrate -> diagnose -> recalibrate loop (issue 17 item 4).

A truth is the rig with its nominal bushings (Table 5.4, the baseline's set) and one or two withheld
effects built in higher fidelity than any candidate (twins of ``model.rig.effects.twins``: a bearing body,
``SectionScale`` of the knuckle's upright, ``SealDrag``). Its "measured" datasets are
simulated at the training conditions and one held-out condition, through the sensor chain, each with
its wire preload perturbed by a seeded 3e-4 (one realisation of an irregular stick-slip). The
answers (the twins, the true bushings) go to ``OUT/labels.json``, apart from the data
(``OUT/data/<case>/<condition>``); nothing below reads them until the scoring.

Per case, with the product's own commands' functions:

1. **bushings alone**: a study of the rig (baseline bushing set, dataset features) that frees every
   translational bushing stiffness (B2 tied to B1, as the shipped studies), fitted to the training
   datasets' stick-mode frequencies (``calib data targets``) that the baseline can be compared with: a
   measured mode the baseline's simulated run has no mode for (:func:`calib.problem.preflight.unmatched_targets`,
   e.g. the low mode ERA finds in a softer knuckle) is left out, and the suite prints which (``calib study
   run`` would refuse the study with it); the bushings absorb the missing effect;
2. **diagnose** that calibration (``calib diagnose DATASET... --holdout ... --parameters STUDY``,
   ``--candidates`` :data:`CANDIDATES`);
3. **recalibrate**: write the study the diagnosis implies (``--emit-study``: the effect found, the
   bushings the data identify) and run it.

Printed per case: the effect the diagnosis added, the identified bushings and their bias
|ln(k / k_true)| before (step 1) and after (step 3), the bias-reduction ratio ||ln k_after - ln
k_true|| / ||ln k_before - ln k_true|| over them, whether all of them are within 10 % of the truth
after, the coverage of the recalibration's 95 % intervals (linearized, calib.sensitivity.local; the
bushings, and the effect amounts whose truth the twin defines), and the held-out prediction error
(RMS of the held-out stick-mode frequencies in their uncertainties, over the targets both calibrations
can be compared with) of step 1 and step 3. Then the
acceptance numbers (median ratio <= 0.3; within 10 % in >= 80 % of cases; coverage >= 80 %;
held-out error down >= 3x) with counts, wall and CPU times and the machine load.

Run: ``nice python bench/bias_suite.py [--out out/bias_suite] [--cases NAME ...] [--workers 2]``
(cases run in ``--workers`` processes, each one diagnosis process; a case whose step already ran is
not rerun unless ``--fresh``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from model.rig.effects.twins import BearingBody, PadLayer, RigFrame, SealDrag, SectionScale  # noqa: E402

UPRIGHT = (("hub", "s_top"), ("s_top", "top"), ("hub", "s_bot"))   # the knuckle's upright (the arms to the ball joints)


def KnuckleUpright(name: str, section_scale: float) -> SectionScale:
    """The knuckle's upright members with their section scaled (bending ~ scale^4): part of a flexible
    body softer, which a scale of the whole knuckle approximates (the gap suite's former twin)."""
    return SectionScale(name, "knuckle", UPRIGHT, section_scale)

TRAIN = ((6e5, 4e-3), (8e5, 4e-3), (10e5, 4e-3))
HOLDOUT = ((12e5, 6e-3),)
DURATION = 4.0          # s per dataset: ~10 stick phases at the nominal rig's 2.7 Hz, enough for ERA
BUSHINGS = "nominal"
# the diagnosis' candidates: the right kind of every twin below and as many that are not
CANDIDATES = ("mass@knuckle.hub", "mass@caliper", "mount@JOINT_13", "stiffness@knuckle", "stiffness@lca",
              "pad_compliance", "pressure_law", "wire_damping")
WITHIN = 0.10
TARGETS = {"ratio_median": 0.3, "within_10pct": 0.8, "coverage": 0.8, "holdout_down": 3.0}


@dataclass(frozen=True)
class Case:
    """name; twins (the withheld effects); answer (their categories); truth_amounts {candidate
    parameter name: true value} where a twin has the candidate's own quantity (a bearing's mass)."""
    name: str
    twins: tuple
    answer: tuple
    truth_amounts: dict


def cases() -> tuple[Case, ...]:
    return (
        Case("bearing_mild", (BearingBody("hub_bearing", "knuckle.hub", 1.2, 0.04, 2e8),), ("added_mass",),
             {"mass": 1.2}),
        Case("bearing_strong", (BearingBody("hub_bearing", "knuckle.hub", 3.0, 0.04, 2e8),), ("added_mass",),
             {"mass": 3.0}),
        Case("upright_mild", (KnuckleUpright("upright", 0.88),), ("structural_stiffness",), {}),
        Case("upright_strong", (KnuckleUpright("upright", 0.75),), ("structural_stiffness",), {}),
        Case("frame_mild", (RigFrame("rig_frame", 40.0, 5e7, 2000.0),), ("compliant_mount",), {}),
        Case("layer_strong", (PadLayer("pad_layer", 4e6, 250.0, 0.02),), ("pad_compliance",), {}),
        Case("seal_strong", (SealDrag("seal", 300.0),), ("pressure_calibration",), {}),
        Case("bearing_upright", (BearingBody("hub_bearing", "knuckle.hub", 1.2, 0.04, 2e8),
                                 KnuckleUpright("upright", 0.88)), ("added_mass", "structural_stiffness"),
             {"mass": 1.2}),
    )


DEFAULT_CASES = ("bearing_mild", "bearing_strong", "upright_mild", "upright_strong", "frame_mild", "bearing_upright")


def _cond(p, v) -> str:
    return f"p{p / 1e5:g}bar_v{v * 1e3:g}mms"


# ----------------------------------------------------------------------------- data (labels apart)
def _simulate(case: Case, p: float, v: float, seed: int, path: Path) -> None:
    from calib.common.baseline import BASELINE
    from gap_suite import simulate_twin_dataset

    simulate_twin_dataset(path, p, v, seed, bushings=BUSHINGS, effects=case.twins, friction=BASELINE.friction,
                          cutoff_hz=BASELINE.cutoff_hz, duration=DURATION, rig=BASELINE.rig)


def generate(case: Case, out: Path, index: int) -> tuple[list, list]:
    tr, ho = [], []
    for j, (p, v) in enumerate(TRAIN + HOLDOUT):
        path = out / "data" / case.name / _cond(p, v)
        (tr if (p, v) in TRAIN else ho).append(str(path))
        if not (path / "dataset.toml").exists():
            _simulate(case, p, v, 1000 * index + j + 11, path)
    return tr, ho


def labels(chosen, out: Path) -> None:
    from calib.common.baseline import BASELINE
    from model.rig.spec.load import load_rig
    from model.rig.spec.params import get_parameter

    spec = load_rig(BASELINE.rig, BUSHINGS)
    truth_k = {f"bushing.{b}.k.{a}": get_parameter(spec, f"bushing.{b}.k.{a}")[0] for b in spec.bushings for a in "xyz"}
    path = out / "labels.json"
    doc = json.loads(path.read_text()) if path.exists() else {}
    for c in chosen:
        doc[c.name] = {"answer": list(c.answer), "twins": [t.describe() for t in c.twins], "bushings": BUSHINGS,
                       "true_bushings_si": truth_k, "true_amounts_si": c.truth_amounts}
    path.write_text(json.dumps(doc, indent=1, default=str))


# ----------------------------------------------------------------------------- the three steps
def bushings_study(case: Case, train: list, folder: Path, storage: str) -> tuple[Path, dict]:
    """Step 1's study file: every translational bushing stiffness free, the stick modes the baseline can be
    compared with as targets; returns (the file, {target name: why} of the measured modes left out)."""
    from calib.common.baseline import BASELINE
    from calib.tasks.measured_targets import dataset_feature_targets
    from calib.problem.preflight import unmatched_targets
    from calib.study.spec import read_study_file
    from model.rig.spec.load import load_rig

    spec = load_rig(BASELINE.rig, BUSHINGS)
    targets = dataset_feature_targets(train, folder / f"{case.name}_targets.toml", name=case.name)
    use = [t["name"] for t in targets.targets if t["feature"] == "stick_mode_frequency"]
    f = folder / f"{case.name}_bushings.toml"
    f.write_text(_bushings_text(case, storage, use, spec))
    left_out = unmatched_targets(read_study_file(f).problem)
    if left_out:
        f.write_text(_bushings_text(case, storage, [u for u in use if u not in left_out], spec))
    return f, left_out


def _bushings_text(case: Case, storage: str, use: list, spec) -> str:
    from calib.common.baseline import BASELINE
    from calib.present.display import display_units
    from calib.tasks.emit_study import BUSHING_BOUNDS, _quantity
    from model.rig.spec.params import get_parameter

    d = display_units()
    lines = ["[study]", f'name = "{case.name}_bushings"', f'storage = "{storage}"', "seed = 1", "",
             "[model]", 'name = "rig"', f'parameter_set = "{BUSHINGS}"',
             f'options = {{ dataset_features = true, friction = "{BASELINE.friction}", duration = "{DURATION:g} s" }}',
             "", "[targets]", f'file = "{case.name}_targets.toml"', "use = [" + ", ".join(f'"{u}"' for u in use) + "]"]
    ties = {}
    for b in spec.bushings:
        for a in "xyz":
            path = f"bushing.{b}.k.{a}"
            if b == "B2":
                ties[path] = f"bushing.B1.k.{a}"
                continue
            v, unit = get_parameter(spec, path)
            lines += ["", "[[parameters]]", f'path = "{path}"',
                      f"bounds = [{_quantity(BUSHING_BOUNDS[0] * v, unit, d)}, {_quantity(BUSHING_BOUNDS[1] * v, unit, d)}]"]
    lines += ["", "[ties]"] + [f'"{f}" = "{lead}"' for f, lead in ties.items()]
    lines += ["", "[regularization]", "weight = 0.01", 'relative_sigma = "50 percent"', "",
              "[optimizer]", 'method = "least_squares"', "n_trials = 60",
              "settings = { multi_start = 1, diff_step = 1e-2, ftol = 1e-3 }"]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Done:
    """What a study run left: best_values {path: SI}, best_x (internal), best_cost, best_residuals."""
    best_values: dict
    best_x: tuple
    best_cost: float
    best_residuals: tuple


def run_study_file(path: Path, reuse: bool = True):
    """(best values {path: SI}, the study spec, :class:`Done`) of a study run in this process (``calib
    study run``); a study already complete in its storage from the same file text is read back
    (``reuse``), else run again."""
    import optuna

    from calib.study.runner import run_study
    from calib.study.storage import best_trial
    from calib.study.spec import read_study_file

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    spec = read_study_file(path)
    try:
        study = optuna.load_study(study_name=spec.name, storage=spec.storage)
    except KeyError:
        study = None
    if study is not None:
        last = study.user_attrs.get("last_result")
        same = study.user_attrs.get("spec_text") == Path(path).read_text(encoding="utf-8")
        if reuse and same and last and last.get("status") != "interrupted" and best_trial(study) is not None:
            return last["best_values"], spec, Done(last["best_values"], tuple(last["best_x"]), last["best_cost"],
                                                   tuple(last["best_residuals"]))
        optuna.delete_study(study_name=spec.name, storage=spec.storage)
    _, result = run_study(spec, workers=1, progress=False)
    return result.best_values, spec, Done(result.best_values, tuple(result.best_x), result.best_cost,
                                          tuple(result.best_residuals))


def intervals(spec, result) -> dict:
    """{path: (low, high)} 95 % linearized intervals of the recalibration (calib.sensitivity.local at its
    optimum), and the same widened by the Birge ratio sqrt(chi2 / dof) of the fit (a misfit model's
    intervals are too narrow by about that)."""
    from calib.sensitivity.local import analyze

    res = analyze(spec.problem, np.asarray(result.best_x))
    r = np.asarray(result.best_residuals, float)
    dof = max(r.size - len(res.paths), 1)
    birge = max(1.0, math.sqrt(float(r @ r) / dof))
    out = {}
    for j, p in enumerate(res.paths):
        v = res.values[p]
        lo, hi = res.ci_low[j], res.ci_high[j]
        prm = spec.problem.space[p]
        if prm.scale == "log" and lo > 0 and math.isfinite(hi):
            wl, wh = math.log(v / lo) * birge, math.log(hi / v) * birge
            wide = (v * math.exp(-wl), v * math.exp(wh))
        else:
            wide = (v - (v - lo) * birge, v + (hi - v) * birge)
        out[p] = {"ci95": (float(lo), float(hi)), "ci95_birge": (float(wide[0]), float(wide[1])), "birge": birge}
    return out


def holdout_z(values: dict, effects: tuple, holdout: list, folder: Path, tag: str) -> tuple[dict, dict]:
    """({target name: (model - measured) / sigma}, {target name: why left out}) of the held-out datasets'
    stick-mode frequencies against the model at ``values`` with ``effects``, in their uncertainties
    (measured sigma (+) the model-form floor), one run per condition; a measured mode the model has no
    simulated mode for (:func:`calib.problem.preflight.unmatched_targets`' rule) is left out with why."""
    from calib.common.baseline import BASELINE
    from calib.tasks.measured_targets import dataset_feature_targets
    from calib.models.rig import RigCalibrationModel
    from calib.problem.targets import bind_targets, load_targets

    t = dataset_feature_targets(holdout, folder / f"holdout_{tag}.toml", name=f"holdout_{tag}")
    rig_values = {k: v for k, v in values.items() if not k.startswith("effect.")}
    eff_values = {k: v for k, v in values.items() if k.startswith("effect.")}
    model = RigCalibrationModel.from_parameter_set(BUSHINGS, {"dataset_features": True, "friction": BASELINE.friction,
                                                              "duration": f"{DURATION:g} s"},
                                                   effects=effects, values=rig_values)
    ts = load_targets(t.out)
    use = [r["name"] for r in t.targets if r["feature"] == "stick_mode_frequency"]
    bound = bind_targets(ts, model.features, use, None)
    lacking = model.for_targets(bound).unmatched_targets(eff_values)
    left_out = {n: lacking[k] for n, k in zip(bound.names, bound.features) if k in lacking}
    bound = bind_targets(ts, model.features, [u for u in use if u not in left_out], None)
    f = model.for_targets(bound).evaluate(eff_values)
    z = {n: (f[k] - y) / s for n, k, y, s in zip(bound.names, bound.features, bound.values, bound.sigmas)}
    return z, left_out


def holdout_errors(before: tuple, after: tuple, hold: list, folder: Path) -> tuple[float, float, dict]:
    """(RMS before, RMS after, {target: why} left out) of :func:`holdout_z` for the calibrations ``before``
    and ``after`` ((values, effects) each), over the held-out targets both can be compared with."""
    z1, out1 = holdout_z(*before, hold, folder, "before")
    z3, out3 = holdout_z(*after, hold, folder, "after")
    both = [n for n in z1 if n in z3]
    left_out = {**{n: f"before: {w}" for n, w in out1.items()}, **{n: f"after: {w}" for n, w in out3.items()}}

    def rms(z):
        return float(math.sqrt(np.mean([z[n] ** 2 for n in both]))) if both else float("nan")
    return rms(z1), rms(z3), left_out


def run_case(args) -> dict:
    """Steps 1-3 of one case (module docstring); every intermediate file under OUT/cases/<case>/."""
    case, out, index, fresh = args
    from calib.gap.diagnose import diagnose
    from calib.inputs.rig_inputs import RigSelection
    from calib.tasks.emit_study import emit_study
    from calib.present.jsonout import to_json_ready
    from calib.study.spec import read_study_file

    t0, c0 = time.perf_counter(), time.process_time()
    folder = out / "cases" / case.name
    folder.mkdir(parents=True, exist_ok=True)
    record_path = folder / "record.json"
    if record_path.exists() and not fresh:
        return json.loads(record_path.read_text())
    db = folder / "studies.db"
    if fresh:
        for f in folder.glob("studies.db*"):
            f.unlink()
        (folder / "diagnosis.json").unlink(missing_ok=True)
    storage = f"sqlite:///{db}"
    times = {}
    train, hold = generate(case, out, index)
    times["data_s"] = time.perf_counter() - t0
    # 1. bushings alone
    t = time.perf_counter()
    study1, left_out1 = bushings_study(case, train, folder, storage)
    step1, spec1, res1 = run_study_file(study1)
    times["bushings_only_s"] = time.perf_counter() - t
    # 2. diagnose that calibration
    t = time.perf_counter()
    if (folder / "diagnosis.json").exists():     # a rerun after a later step failed: the diagnosis is kept
        doc = json.loads((folder / "diagnosis.json").read_text())
    else:
        d = diagnose(train, holdout=hold, selection=RigSelection(parameters=f"{case.name}_bushings", storage=storage),
                     candidates=list(CANDIDATES), workers=1, progress=False)
        doc = to_json_ready(d.to_dict())
        (folder / "diagnosis.json").write_text(json.dumps(doc, indent=1))
    times["diagnosis_s"] = time.perf_counter() - t
    # 3. the emitted study, run
    t = time.perf_counter()
    made = emit_study(doc, folder / f"{case.name}_with.toml", parameters=f"{case.name}_bushings", storage=storage)
    step3, spec3, res3 = run_study_file(Path(made.path))
    ci = intervals(spec3, res3)
    times["recalibration_s"] = time.perf_counter() - t
    effects3 = read_study_file(made.path).problem.model.effects
    err1, err3, left_out_hold = holdout_errors((step1, ()), (step3, effects3), hold, folder)
    times["wall_s"] = time.perf_counter() - t0
    times["cpu_s"] = time.process_time() - c0
    rec = {"case": case.name, "verdict": doc["verdict"],
           "winner": None if doc["winner"] is None else doc["winner"]["effect"],
           "ranking_top3": [(r["effect"], r["category"], r["evidence"], r["stage"]) for r in doc["ranking"][:3]],
           "effects_added": [e["effect"] for e in made.effects], "categories_added": [e["category"] for e in made.effects],
           "effects_from": made.source, "freed": list(made.freed),
           "left_out_bushings_only": left_out1, "left_out_recalibration": dict(made.left_out),
           "left_out_holdout": left_out_hold,
           "identifiability": made.identifiability.to_dict() if made.identifiability else None,
           "bushings_only_si": step1, "recalibrated_si": step3, "intervals_si": ci,
           "holdout_error_before": err1, "holdout_error_after": err3,
           "bushings_only_cost": res1.best_cost, "recalibrated_cost": res3.best_cost,
           "recalibrated_effect_values_si": {k: v for k, v in step3.items() if k.startswith("effect.")},
           "times": times}
    record_path.write_text(json.dumps(to_json_ready(rec), indent=1))
    return rec


# ----------------------------------------------------------------------------- scoring (reads the labels)
def score_case(rec: dict, label: dict) -> dict:
    truth = label["true_bushings_si"]
    ident = [p for p in rec["freed"] if p.startswith("bushing.")]
    before = np.array([math.log(rec["bushings_only_si"][p] / truth[p]) for p in ident])
    after = np.array([math.log(rec["recalibrated_si"][p] / truth[p]) for p in ident])
    ratio = float(np.linalg.norm(after) / np.linalg.norm(before)) if ident and np.linalg.norm(before) > 0 else None
    within = bool(ident) and bool(np.all(np.abs(np.exp(after) - 1) <= WITHIN))
    cover, cover_b, n_cover = 0, 0, 0
    for p in ident:
        lo, hi = rec["intervals_si"][p]["ci95"]
        blo, bhi = rec["intervals_si"][p]["ci95_birge"]
        n_cover += 1
        cover += lo <= truth[p] <= hi
        cover_b += blo <= truth[p] <= bhi
    for p, v in rec["recalibrated_effect_values_si"].items():
        name = p.rsplit(".", 1)[1]
        if name in label["true_amounts_si"] and p in rec["intervals_si"]:
            t = label["true_amounts_si"][name]
            lo, hi = rec["intervals_si"][p]["ci95"]
            blo, bhi = rec["intervals_si"][p]["ci95_birge"]
            n_cover += 1
            cover += lo <= t <= hi
            cover_b += blo <= t <= bhi
    e1, e3 = rec["holdout_error_before"], rec["holdout_error_after"]
    right = sorted(rec["categories_added"]) == sorted(label["answer"])
    return {"identified": ident, "bias_before": np.abs(before).tolist(), "bias_after": np.abs(after).tolist(),
            "ratio": ratio, "within_10pct": within, "covered": cover, "covered_birge": cover_b, "n_intervals": n_cover,
            "holdout_down": (e1 / e3) if e3 and e3 > 0 else None, "right_categories": right}


def report(records: dict, lab: dict, wall: float) -> dict:
    rows = {}
    print(f"\n{'case':16s} {'added (answer)':40s} {'bias |ln k/k_true| before -> after (identified)':52s} ratio  10%  "
          f"cover  held-out err")
    for name, rec in records.items():
        s = score_case(rec, lab[name])
        rows[name] = s
        added = ",".join(rec["effects_added"]) or "-"
        bias = " ".join(f"{p.split('.', 1)[1]} {b:.3f}->{a:.3f}" for p, b, a in
                        zip(s["identified"], s["bias_before"], s["bias_after"])) or "no bushing identified"
        print(f"{name:16s} {(added + ' (' + '+'.join(lab[name]['answer']) + ')'):40s} {bias:52s} "
              f"{'-' if s['ratio'] is None else format(s['ratio'], '.2f'):>5s}  {'yes' if s['within_10pct'] else 'no':3s}  "
              f"{s['covered']}/{s['n_intervals']} ({s['covered_birge']})  "
              f"{rec['holdout_error_before']:.2f} -> {rec['holdout_error_after']:.2f} sd"
              f"  [{rec['verdict']}; {rec['times']['wall_s']:.0f} s]")
    ratios = [s["ratio"] for s in rows.values() if s["ratio"] is not None]
    n = len(rows)
    within = sum(s["within_10pct"] for s in rows.values())
    cov = sum(s["covered"] for s in rows.values())
    cov_b = sum(s["covered_birge"] for s in rows.values())
    n_int = sum(s["n_intervals"] for s in rows.values())
    downs = [s["holdout_down"] for s in rows.values() if s["holdout_down"] is not None]
    right = sum(s["right_categories"] for s in rows.values())
    summary = {"n_cases": n, "ratio_median": float(np.median(ratios)) if ratios else None, "n_ratio": len(ratios),
               "within_10pct": within / n if n else None, "coverage": cov / n_int if n_int else None,
               "coverage_birge": cov_b / n_int if n_int else None, "n_intervals": n_int,
               "holdout_down_median": float(np.median(downs)) if downs else None,
               "holdout_down_ge3": sum(d >= 3 for d in downs), "right_categories": right, "wall_s": wall}
    print(f"\nmedian bias-reduction ratio: {summary['ratio_median'] if ratios else float('nan'):.2f} over {len(ratios)} "
          f"cases with identified bushings (target <= {TARGETS['ratio_median']})")
    print(f"identified bushings all within 10 % after: {within}/{n} cases (target >= {TARGETS['within_10pct']:.0%})")
    print(f"95 % intervals covering the truth: {cov}/{n_int} (with the Birge ratio: {cov_b}/{n_int}; target >= "
          f"{TARGETS['coverage']:.0%})")
    print(f"held-out error down: median {summary['holdout_down_median'] or float('nan'):.2f}x, >= 3x in "
          f"{summary['holdout_down_ge3']}/{len(downs)} cases (target >= {TARGETS['holdout_down']:g}x)")
    print(f"effects added of the right categories: {right}/{n}")
    for name, rec in records.items():
        for step, key in (("bushings alone", "left_out_bushings_only"), ("recalibration", "left_out_recalibration"),
                          ("held-out error", "left_out_holdout")):
            for target, why in (rec.get(key) or {}).items():
                print(f"left out of {name}'s {step}: {target}: {why}")
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/bias_suite")
    ap.add_argument("--cases", nargs="+", help=f"cases to run (default {' '.join(DEFAULT_CASES)}; all: "
                                                f"{' '.join(c.name for c in cases())})")
    ap.add_argument("--workers", type=int, default=2, help="cases run at once (each one process)")
    ap.add_argument("--fresh", action="store_true", help="rerun cases that have a record")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    index = {c.name: i for i, c in enumerate(cases())}
    names = args.cases or DEFAULT_CASES
    unknown = sorted(set(names) - set(index))
    if unknown:
        ap.error(f"unknown cases {unknown}")
    chosen = [c for c in cases() if c.name in names]
    labels(chosen, out)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    records = {}
    jobs = [(c, out, index[c.name], args.fresh) for c in chosen]
    if args.workers > 1 and len(jobs) > 1:
        import multiprocessing as mp

        with ProcessPoolExecutor(args.workers, mp_context=mp.get_context("fork")) as ex:
            for rec in ex.map(run_case, jobs):
                records[rec["case"]] = rec
                print(f"{rec['case']}: done ({rec['times']['wall_s']:.0f} s wall, {rec['times']['cpu_s']:.0f} s CPU)",
                      flush=True)
    else:
        for job in jobs:
            rec = run_case(job)
            records[rec["case"]] = rec
            print(f"{rec['case']}: done ({rec['times']['wall_s']:.0f} s wall, {rec['times']['cpu_s']:.0f} s CPU)",
                  flush=True)
    wall = time.perf_counter() - t0
    lab = json.loads((out / "labels.json").read_text())
    summary = report(records, lab, wall)
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    print(f"wall {wall:.0f} s; CPU {cpu.ru_utime + cpu.ru_stime + ru.ru_utime + ru.ru_stime:.0f} s; load average "
          f"(1 min) {load0:.1f} before, {os.getloadavg()[0]:.1f} after; {os.cpu_count()} cores")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
