"""The gap diagnosis: where the sim-to-real gap lies, which unmodelled effect causes it, how far it shrinks.

:func:`diagnose` (``calib diagnose``) compares measured rig datasets with the baseline model
simulated at the same conditions through the same sensor chain and feature extraction
(:mod:`calib.gap.jobs`, :mod:`calib.data.features`), then:

1. **where** -- the baseline's residual per feature x condition x sensor with its uncertainty
   (:mod:`calib.gap.compare`: the model's run-to-run spread from ``replicates`` runs per condition at
   random wire preloads, t quantiles for spreads from few runs, a detection floor that covers a
   numerically different but equivalent model -- the modal cut-off 400 -> 1000 Hz, one run per
   condition -- and stick-slip presence as a binary row); the gap test decides whether there is a
   gap at all. No gap: the diagnosis stops there (a null costs the baseline runs).
2. **which** -- every candidate effect (:mod:`calib.gap.candidates`) whose ``reaches`` touch the
   significant rows is fitted over its whole physical range: first on the stick modes, from the
   compiled stick state's eigen-analysis along its amount (:mod:`calib.gap.modal`, modes tracked by
   continuation, the ERA-vs-eigen bias from the baseline's runs), candidates whose modal signature
   is weak or absent (friction, pressure: :data:`TIME_DESIGNED`) on a fixed design of driven runs
   over their range (shared by every diagnosis of the same baseline). The candidates that can still
   win (:func:`_survivors`: the best of every category whose evidence, with every non-modal row
   explained, could still reach the best) are run at their optimum, ``replicates`` times at every
   condition (training and held out), and refitted on all rows (:mod:`calib.gap.search`). Scores are
   marginal likelihoods with a model-form discrepancy (:mod:`calib.gap.likelihood`: ``z ~ N(0, C +
   tau^2 D)``, tau marginalized, Laplace Occam factor over the physical range); ``2 ln B`` against
   the baseline and against the catch-all ``M0`` beside them;
3. **how far** -- the gap before and after each confirmed candidate on the training rows and on the
   held-out conditions (``shrink``: :func:`shrink`, over every row, on the engineering scale of
   noise and model-form floor), the fitted parameters with 95 % intervals (Laplace, the same point).

Verdict (:func:`calib.gap.likelihood.verdict_from`): ``no_significant_gap`` when the gap test passes;
``effect`` when one category, or a set of up to three the data cannot separate (``ambiguous_with``),
holds the posterior mass the calibration split chose against the catch-all and the winner does not
make the held-out conditions worse; else ``unexplained``, with what the residual looks like.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from calib.data.features import FRF_CHANNELS, FeatureSettings, extract_features
from calib.gap import likelihood as LK
from calib.gap import pairs as PR
from calib.gap import stats as ST
from calib.gap.candidates import Candidate, select_candidates
from calib.gap.compare import (DETECTION_FRACTION, FLOORS, NEEDS_CYCLES, PRESENCE, RELATIVE_NAMES, SUPPORTING,
                               condition_label, decisive, ensemble, family, floor, measured_values, pooled_dof,
                               pooled_spread, presence_log_likelihood, presence_probability, presence_row, rows_for,
                               simulated_values, spread_correlation)
from calib.gap.fit import _floor_group, build_layout
from calib.gap.inputs import CALIBRATED_PRIOR, check_conditions, load_baseline, load_measurements
from calib.gap.jobs import Runner, SimJob
from calib.gap.search import (CandidateModel, Predictor, fit, interval_95, modal_links, null_evidence, parse_modal,
                              time_emulator)
from calib.inputs.rig_inputs import RigSelection

VERDICTS = ("effect", "no_significant_gap", "unexplained")
# kinds fitted on a fixed design of driven runs (their stick-mode signature is absent or ~1e-4: friction
# acts only in slip, the chamber force only through the pads' contact stiffness)
TIME_DESIGNED = ("friction_levels", "slip_velocity_decay", "pressure_calibration", "pressure_law")
DESIGN_POINTS = {"two_sided": (-4.0, -1.5, 1.5, 4.0), "one_sided": (1.0, 3.0)}
WIN_MARGIN = math.log(100.0)     # a candidate whose best case is 100x below the best cannot win
MAX_SURVIVORS = 3
HOLDOUT_MARGIN = math.log(20.0)  # held-out ln likelihood below the baseline's by more: "makes it worse"
VARIANT_CUTOFF_HZ = 1000.0       # the model variant of the detection floor (the runs' modal cut-off is 400 Hz; 800 Hz made the
# exact switch path refuse a reduced rig, "must have M = I", at 8 bar 8 mm/s on the nominal bushings)


@dataclass(frozen=True)
class DiagnosisSettings:
    """replicates : baseline runs per condition (the model's spread); confirm_replicates : runs per
    condition of a candidate at its optimum (at the baseline's first preloads: common random numbers); max_survivors :
    candidates run at their optimum; calibrated_step : finite-difference step (ln) of the calibrated
    parameters; seed : sensor noise seed of the simulated datasets; features : the extraction (the
    same for both sides); variants : run the model-variant ensemble of the detection floor; catch_all_prior,
    claim : the verdict's thresholds (:mod:`calib.gap.likelihood`)."""

    replicates: int = 3
    confirm_replicates: int = 2
    max_survivors: int = MAX_SURVIVORS
    calibrated_step: float = math.log(1.2)
    seed: int = 101
    features: FeatureSettings = field(default_factory=FeatureSettings)
    variants: bool = True
    catch_all_prior: float = LK.CATCH_ALL_PRIOR
    claim: float = LK.CLAIM_PROBABILITY
    # forward selection of a second effect (calib.gap.pairs), asked for with `calib diagnose --pairs`: off by
    # default while it misses its acceptance (issue 17 item 3) and more than doubles a diagnosis (the README
    # walkthrough's step 8 went from 270 s to beyond 600 s wall)
    pairs: bool = False


@dataclass
class Ranked:
    """One candidate in the ranking (see :meth:`to_dict` for the JSON keys). ``stage``: "confirmed"
    (run at its optimum and refitted on every row), "modal" (fitted on the stick modes, other rows the
    baseline's), "design" (fitted on a fixed design of runs), "not_reached" (its paths do not touch a
    significant row: the baseline's evidence)."""

    candidate: Candidate
    stage: str
    s: np.ndarray
    sd_s: np.ndarray
    log_evidence: float
    evidence: float
    chi2: float
    aic: float
    bic: float
    y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    log_likelihood: float = math.nan
    log_occam: float = 0.0
    tau: dict = field(default_factory=dict)
    at_bound: tuple = ()
    log_grid: tuple = ()
    calibrated: tuple = ()
    calibrated_values: dict = field(default_factory=dict)
    shrink_train: float | None = None
    shrink_holdout: float | None = None
    holdout_worse: bool | None = None
    holdout_log_ratio: float | None = None
    gap_after: ST.GapTest | None = None
    rows_train: list = field(default_factory=list)
    rows_holdout: list = field(default_factory=list)
    n_runs: int = 0
    probability: float | None = None
    ensembles: dict = field(default_factory=dict, repr=False)
    model: CandidateModel | None = field(default=None, repr=False)
    assignment: dict | None = field(default=None, repr=False)

    def parameters(self) -> dict:
        return self.candidate.parameters_at(self.s)

    def intervals(self) -> dict:
        return interval_95(self.candidate, self.s, self.sd_s, self.log_grid or (False,) * len(self.s))

    def bounds_hit(self) -> list:
        """The fitted parameters that ended on a physical bound."""
        return [a.parameter for k, axes in enumerate(self.candidate.directions) if k < len(self.at_bound)
                and self.at_bound[k] for a in axes]

    def to_dict(self) -> dict:
        c = self.candidate
        return {"effect": c.name, "kind": c.effect.kind, "category": c.category, "location": c.location,
                "parameters": self.parameters(), "intervals_95": self.intervals(),
                "units": {f"effect.{c.name}.{p.name}": p.unit for p in c.effect.parameters()},
                "at_bound": self.bounds_hit(),
                "calibrated_shifts": self.calibrated_values,
                "evidence": self.evidence, "evidence_kind": "2 ln B against the baseline (marginal likelihoods: "
                "noise + model-form discrepancy, tau marginalized; Laplace over the physical range)",
                "log_evidence": self.log_evidence, "log_likelihood": self.log_likelihood,
                "log_occam": self.log_occam, "discrepancy_tau": self.tau, "category_probability": self.probability,
                "chi2": self.chi2, "aic": self.aic, "bic": self.bic, "stage": self.stage,
                "shrink_train": self.shrink_train, "shrink_holdout": self.shrink_holdout,
                "consistent_after_fit": None if self.gap_after is None else not self.gap_after.significant,
                "holdout_worse": self.holdout_worse, "holdout_log_ratio": self.holdout_log_ratio,
                "gap_after": None if self.gap_after is None else self.gap_after.to_dict(),
                "story": c.effect.story, "n_runs": self.n_runs}


@dataclass
class Diagnosis:
    """What :func:`diagnose` found (module docstring); :meth:`to_dict` is the ``--json`` document."""

    verdict: str
    winner: Ranked | None
    ranking: list
    rows_train: list
    rows_holdout: list
    gap_train: ST.GapTest
    gap_holdout: ST.GapTest | None
    baseline: dict
    conditions: list
    ambiguous: list
    separating: list
    residual: str
    notes: list
    timing: dict
    category_posterior: dict = field(default_factory=dict)
    ambiguous_categories: list = field(default_factory=list)
    log_evidence_baseline: float | None = None
    log_evidence_catch_all: float | None = None
    log_evidence_spans: dict = field(default_factory=dict)
    thresholds: dict = field(default_factory=dict)
    measured: dict = field(default_factory=dict, repr=False)
    simulated: dict = field(default_factory=dict, repr=False)
    files: dict = field(default_factory=dict)
    pairs: list = field(default_factory=list)

    def where(self) -> list:
        return self._rows(self.rows_train + self.rows_holdout, self.gap_train.z_crit)

    def _rows(self, rows, crit) -> list:
        return [{"feature": r.feature, "condition": r.condition, "sensor": r.sensor, "key": r.key, "unit": r.unit,
                 "measured": r.measured, "simulated": r.simulated, "uncertainty": r.uncertainty, "z": r.z,
                 "z_normal": r.z_normal, "significant": bool(abs(r.z_normal) > crit), "holdout": r.holdout,
                 "decisive": r.feature not in SUPPORTING}
                for r in rows]

    def best(self) -> Ranked | None:
        """The winner, else the best confirmed candidate (what the report shows after the fit)."""
        return self.winner or next((r for r in self.ranking if r.stage == "confirmed"), None)

    def to_dict(self) -> dict:
        best = self.best()
        after = None if best is None else {"effect": best.candidate.name,
                                           "rows": self._rows(best.rows_train + best.rows_holdout, self.gap_train.z_crit)}
        return {"verdict": self.verdict, "winner": None if self.winner is None else self.winner.to_dict(),
                "category_posterior": self.category_posterior,
                "ambiguous_with": self.ambiguous, "ambiguous_categories": self.ambiguous_categories,
                "where_after": after,
                "ranking": [r.to_dict() for r in self.ranking], "where": self.where(),
                "gap": {"train": self.gap_train.to_dict(),
                        "holdout": None if self.gap_holdout is None else self.gap_holdout.to_dict()},
                "log_evidence": {"baseline": self.log_evidence_baseline, "catch_all": self.log_evidence_catch_all,
                                 "category_span": self.log_evidence_spans},
                "separating_measurements": self.separating,
                "residual": self.residual, "baseline": self.baseline, "conditions": self.conditions,
                "floors": {k: {"kind": v[0], "value": v[1], "why": v[2]} for k, v in FLOORS.items()},
                "thresholds": self.thresholds, "pairs_tried": self.pairs, "notes": self.notes, "timing": self.timing, "files": self.files}


# ----------------------------------------------------------------------------- helpers
def _job(baseline, m, *, effects=(), overrides=None, replicate=0, friction=None, settings, seed, cutoff=400.0):
    ds = m.dataset
    dirs = tuple((c.name, tuple(float(x) for x in c.direction)) for c in ds.channels if c.quantity == "acceleration")
    return SimJob(baseline.rig, baseline.bushings, friction or baseline.friction,
                  tuple(sorted({**baseline.overrides, **(overrides or {})}.items())), tuple(effects),
                  ds.condition.brake_pressure, ds.condition.ramp_speed, ds.duration, ds.sample_rate, replicate, seed,
                  settings.features, cutoff_hz=cutoff, directions=dirs)


def _ensembles(results, mfeat, fsettings) -> dict:
    """{label: Ensemble} of (result, measurement) pairs grouped per measurement."""
    out, per = {}, {}
    for res, m in results:
        vals, fails, spectra, pres, feats = per.setdefault(m.label, ([], [], [], [], []))
        if res.features is None:
            fails.append(res.failure)
        else:
            vals.append(simulated_values(mfeat[m.label], res.features, fsettings))
            spectra.append(res.features.spectrum)
            pres.append(res.features.cycles.has_cycles)
            feats.append(res.features)
    for label, (vals, fails, spectra, pres, feats) in per.items():
        out[label] = ensemble(vals, fails, spectra[0] if spectra else None, pres)
    return out


def _features_of(results) -> dict:
    """{label: [DatasetFeatures]} of the runs that worked."""
    out = {}
    for res, m in results:
        if res.features is not None:
            out.setdefault(m.label, []).append(res.features)
    return out


def shrink(z_before: np.ndarray, z_after: np.ndarray) -> float | None:
    """Fraction of the gap closed, ``1 - sqrt(sum z_after^2 - n) / sqrt(sum z_before^2 - n)`` over the
    rows given (the noise, one per row, is no gap); None when the baseline is within the noise there.
    The diagnosis gives it the rows of the quantities the *training* gap test found significant
    (:func:`_gap_rows`: chosen on the training data, so the held-out shrink is not selected on the
    data it scores), z on the scale the data resolve (noise and detection floor)."""
    n = z_before.size
    if n == 0:
        return None
    b = float(z_before @ z_before) - n
    if b <= 0:
        return None
    a = max(float(z_after @ z_after) - n, 0.0)
    return float(1.0 - math.sqrt(a / b))


def _gap_rows(rows, significant_groups) -> np.ndarray:
    """Indices of ``rows`` whose quantity (:func:`calib.gap.fit._floor_group`: the key, a mode by its
    frequency) is among ``significant_groups``."""
    return np.array([i for i in range(len(rows)) if _floor_group(rows, i) in significant_groups], int)


def _describe_residual(rows, crit, scale="its uncertainty") -> str:
    bad = [r for r in rows if abs(r.z_normal) > crit]
    if not bad:
        return f"no feature is beyond {scale}"
    groups = {}
    for r in bad:
        groups.setdefault(r.feature, []).append(r)
    parts = []
    for feat, rs in sorted(groups.items(), key=lambda kv: -max(abs(r.z) for r in kv[1])):
        conds = sorted({r.condition for r in rs})
        sensors = sorted({r.sensor for r in rs})
        signs = {np.sign(r.z) for r in rs}
        if len(signs) == 1:
            direction = "measured above the model" if signs == {1.0} else "measured below the model"
        else:
            direction = "both above and below the model"
        rel = [abs(r.measured - r.simulated) / abs(r.simulated) for r in rs
               if r.measured is not None and r.simulated not in (None, 0)]
        size = f", by up to {100 * max(rel):.2g} %" if rel and "band_level" not in feat and feat != PRESENCE else ""
        if any(r.measured is None or r.simulated is None for r in rs):
            direction = "present on one side only"
            size = ""
        if feat == PRESENCE:
            direction = "stick-slip " + ("measured, rare in the model's runs" if rs[0].measured else
                                         "absent in the measurement, present in the model's runs")
        parts.append(f"{feat} ({', '.join(sensors)}) {direction}{size} at {'; '.join(conds)}")
    return "; ".join(parts)


def _row_paths(row, friction: str) -> set:
    """The analysis paths (model.rig.effects.ANALYSIS_PATHS) whose change can move ``row``."""
    if row.feature.startswith("stick_mode"):
        return {"stick_modes"}
    run = "switch_run" if friction == "switch" else "adams_run"
    out = {run}
    if row.feature == "peak_rod_force":
        out.add("break_away")
    return out


def _variant_floors(mvals, base_ens, var_ens, sigma_ens, R) -> dict:
    """{(condition, key): detection floor} from the model-variant runs (module docstring): per key for
    the stick modes (deterministic: the variant's difference itself), pooled per family otherwise
    (the difference's rms beyond what the run-to-run spread explains)."""
    out, pooled = {}, {}
    for cond, ens in var_ens.items():
        b = base_ens.get(cond)
        if b is None:
            continue
        for k, v in ens.mean.items():
            if k not in b.mean or k not in mvals[cond]:
                continue
            m = mvals[cond][k]
            d = v - b.mean[k]
            if m.name.startswith("stick_mode"):
                out[(cond, k)] = abs(d)
                continue
            s = np.nan_to_num(sigma_ens.get((cond, k), 0.0))
            rel = m.name in RELATIVE_NAMES and b.mean[k] != 0
            scale = abs(b.mean[k]) if rel else 1.0
            pooled.setdefault(family(m.name), []).append(((d / scale) ** 2, (s / scale) ** 2 * (1 + 1 / R)))
    fam = {f: math.sqrt(max(np.mean([a for a, _ in v]) - np.mean([b for _, b in v]), 0.0)) for f, v in pooled.items()}
    for cond, ms in mvals.items():
        b = base_ens.get(cond)
        for k, m in ms.items():
            if (cond, k) in out or family(m.name) not in fam:
                continue
            rel = m.name in RELATIVE_NAMES
            ref = abs(b.mean.get(k, m.value)) if (rel and b is not None) else 1.0
            out[(cond, k)] = fam[family(m.name)] * ref
    return out


def _design_points(c: Candidate) -> list:
    """The fixed design of a time-designed candidate: per direction, points along it (others at 0)."""
    if c.effect.kind == "slip_velocity_decay":     # ~20 s per run on the switch law: one point
        return [np.array([2.0])]
    out = []
    for k in range(c.n_directions):
        for st in DESIGN_POINTS["one_sided" if c.one_sided(k) else "two_sided"]:
            lo, hi = c.s_bounds()[k]
            s = np.zeros(c.n_directions)
            s[k] = min(max(st, lo), hi)
            out.append(s)
    return out


def _survivors(fits: dict, gain_time: float, max_n: int) -> list:
    """Names of the candidates to run at their optimum (module docstring)."""
    if not fits:
        return []
    best = max(f["log_evidence"] for f in fits.values())
    can = {n: f for n, f in fits.items() if f["log_evidence"] + (0.0 if f["designed"] else gain_time) >= best - WIN_MARGIN}
    order = sorted(can, key=lambda n: -can[n]["log_evidence"])
    chosen, cats = [], set()
    for n in order:           # the best of every category that can still win first
        if can[n]["category"] not in cats:
            chosen.append(n)
            cats.add(can[n]["category"])
    for n in order:
        if n not in chosen:
            chosen.append(n)
    return chosen[:max_n]


# ----------------------------------------------------------------------------- the front door
def diagnose(datasets, *, selection: RigSelection = RigSelection(), friction: str = "switch", holdout=(),
             candidates=None, workers: int | None = None, progress: bool = True,
             settings: DiagnosisSettings = DiagnosisSettings(), report: str | None = None,
             runner: Runner | None = None, scheduler: str | None = None) -> Diagnosis:
    """Diagnose the gap between ``datasets`` and the baseline (module docstring).

    Parameters
    ----------
    datasets, holdout : dataset directories (one operating condition each), trained on / held out
    selection : the baseline's rig file or packaged name, its bushing set, a parameter-set file or
        stored study, ``--set`` overrides, ``--si`` and storage (:class:`calib.inputs.rig_inputs.RigSelection`)
    friction : "switch" (exact closed-form path) or "adams" (eq. 5.2, CVODES)
    candidates : candidate names (default: every candidate of the rig)
    workers : simulation processes (default 2 on >= 2 cores)
    report : directory for the HTML report and its figures (:mod:`calib.gap.report`)
    runner : a :class:`~calib.gap.jobs.Runner` to use (and its cache, e.g. across a benchmark's
        diagnoses); default a new one with ``workers``, ``scheduler`` and ``progress``, closed on return
    scheduler : a dask scheduler address for the simulations (None: ``$CALIB_SCHEDULER``, else
        ``workers`` local processes; :mod:`calib.common.executor`); the result does not depend on it

    Raises
    ------
    InputError for bad input (another rig's dataset, repeated or trained-on held-out conditions, an
    unknown candidate, contradictory options).
    """
    t0 = time.perf_counter()

    def say(text):
        if progress:
            print(f"calib diagnose: {text}", file=sys.stderr, flush=True)

    if report:
        from core.outputs import check_output_path

        check_output_path(report, "--report")      # refused before any work, nothing half-written
    baseline = load_baseline(selection, friction)
    train = load_measurements(datasets, baseline.spec)
    hold = load_measurements(holdout, baseline.spec, holdout=True)
    check_conditions(train, hold)
    from calib.common.limits import Rate, check_duration

    for m in train + hold:   # each condition is simulated several times for as long as it was measured
        check_duration(f"dataset {m.path}", m.dataset.duration,
                       Rate(m.dataset.sample_rate, 800, 0.1 if friction == "switch" else 6.0), "the rig simulation")
    cands = select_candidates(baseline.spec, candidates)
    say(f"{len(train)} training and {len(hold)} held-out datasets, {len(cands)} candidates")
    fs = settings.features
    everything = train + hold
    from tqdm import tqdm

    mfeat = {}
    for m in tqdm(everything, desc="features of the measured datasets", disable=not progress, file=sys.stderr,
                  dynamic_ncols=True):
        mfeat[m.label] = extract_features(m.dataset, fs)
    mvals = {label: measured_values(f) for label, f in mfeat.items()}
    notes = [f"{m.label}: {n}" for m in everything for n in mfeat[m.label].notes]
    R = max(settings.replicates, 2)
    Rc = max(min(settings.confirm_replicates, R), 1)
    own = runner is None
    runner = Runner(workers, progress, scheduler=scheduler) if own else runner
    jobs0, simulated0, wall0 = runner.n_jobs, runner.n_simulated, runner.wall_s
    thresholds = {"alpha": ST.ALPHA, "catch_all_prior": settings.catch_all_prior, "claim_probability": settings.claim,
                  "max_ambiguous": LK.MAX_AMBIGUOUS, "win_margin_ln": WIN_MARGIN, "holdout_margin_ln": HOLDOUT_MARGIN,
                  "source": "chosen on the calibration split of bench/gap_suite.py (docs/gap_diagnosis.md)"}
    try:
        def run(pairs, desc):
            return list(zip(runner.run([j for j, _ in pairs], desc), [m for _, m in pairs]))

        def runs_of(effect, ms, reps, *, overrides=None, cutoff=400.0, desc=""):
            eff = () if effect is None else (effect,)
            pairs = [(_job(baseline, m, effects=eff, overrides=overrides, replicate=r, settings=settings,
                           seed=settings.seed + r, cutoff=cutoff), m) for m in ms for r in range(reps)]
            return run(pairs, desc)

        # 1. the baseline at every condition, replicated at random preloads; the model-variant runs
        base_res = runs_of(None, everything, R, desc="baseline runs")
        base_ens = _ensembles(base_res, mfeat, fs)
        failed = [lab for lab, e in base_ens.items() if not e.mean]
        if failed:
            from core.errors import EvaluationFailure

            raise EvaluationFailure(f"the baseline could not be simulated at {failed}: {base_ens[failed[0]].failures[:1]}")
        sigma_ens = pooled_spread(mvals, base_ens)
        dof = pooled_dof(mvals, base_ens)
        detection = {}
        if settings.variants:
            var_res = runs_of(None, everything, 1, cutoff=VARIANT_CUTOFF_HZ, desc="model-variant runs (cut-off)")
            detection = _variant_floors(mvals, base_ens, _ensembles(var_res, mfeat, fs), sigma_ens, R)
        spread = spread_correlation(base_ens, [k for k in mvals[train[0].label] if "#" not in k])

        def rows_of(ms, ens, ho, **kw):
            return [r for m in ms for r in rows_for(m.label, mvals[m.label], ens[m.label], sigma_ens, ho,
                                                    detection=detection, dof=dof, **kw)]

        rows_tr_all, rows_ho_all = rows_of(train, base_ens, False), rows_of(hold, base_ens, True)
        meas_present = {m.label: mfeat[m.label].cycles.has_cycles for m in everything}
        pres_tr = [presence_row(m.label, meas_present[m.label], base_ens[m.label], False) for m in train]
        pres_ho = [presence_row(m.label, meas_present[m.label], base_ens[m.label], True) for m in hold]
        rows_tr, rows_ho = decisive(rows_tr_all), decisive(rows_ho_all)
        lay_tr = build_layout(rows_tr, {m.label: mfeat[m.label] for m in train}, spread)
        lay_ho = build_layout(rows_ho, {m.label: mfeat[m.label] for m in hold}, spread) if hold else None
        zn_tr = np.array([r.z_normal for r in rows_tr])
        gap_tr = ST.gap_test(zn_tr, lay_tr.whiten(zn_tr), z_extra=[r.z for r in pres_tr])
        gap_ho = None
        if hold:
            zn_ho = np.array([r.z_normal for r in rows_ho])
            gap_ho = ST.gap_test(zn_ho, lay_ho.whiten(zn_ho), z_extra=[r.z for r in pres_ho])
        crit = gap_tr.z_crit
        shown_tr, shown_ho = rows_tr_all + pres_tr, rows_ho_all + pres_ho

        conditions = [{"condition": m.label, "dataset": m.path, "holdout": m.holdout,
                       "brake_pressure_pa": m.dataset.condition.brake_pressure,
                       "ramp_speed_m_per_s": m.dataset.condition.ramp_speed, "duration_s": m.dataset.duration}
                      for m in everything]

        def timing():
            return {"wall_s": time.perf_counter() - t0, "simulations": runner.n_jobs - jobs0,
                    "simulated": runner.n_simulated - simulated0, "simulation_wall_s": runner.wall_s - wall0,
                    "workers": runner.workers}

        if not gap_tr.significant:
            say("no significant gap: the diagnosis stops after the gap test")
            result = Diagnosis("no_significant_gap", None, [], shown_tr, shown_ho, gap_tr, gap_ho, baseline.describe(),
                               conditions, [], [], "the baseline agrees with every feature within its uncertainty",
                               notes, timing(), thresholds=thresholds, measured=mfeat,
                               simulated={"baseline": base_ens})
            return _finish(result, report)

        # 2. the calibrated parameters' sensitivities (every row; regularized in every fit)
        cal_J, cal_sigma = None, None
        base_vals_tr = np.array([base_ens[c].mean.get(k, np.nan) for c, k in lay_tr.entries])
        if baseline.calibrated:
            from model.rig.spec.params import get_parameter

            pairs = []
            for p in baseline.calibrated:
                v = get_parameter(baseline.spec, p)[0] * math.exp(settings.calibrated_step)
                pairs += [(_job(baseline, m, overrides={p: v}, settings=settings, seed=settings.seed), m) for m in train]
            res = run(pairs, "calibrated-parameter sensitivities")
            nom = _ensembles(runs_of(None, train, 1, desc="calibrated-parameter reference"), mfeat, fs)
            ref = np.array([nom[c].mean.get(k, np.nan) for c, k in lay_tr.entries])
            cal_J = np.zeros((lay_tr.n, len(baseline.calibrated)))
            for j, p in enumerate(baseline.calibrated):
                ens = _ensembles(res[j * len(train):(j + 1) * len(train)], mfeat, fs)
                v = np.array([ens[c].mean.get(k, np.nan) for c, k in lay_tr.entries])
                cal_J[:, j] = np.nan_to_num((v - ref) / settings.calibrated_step)
            cal_sigma = np.full(len(baseline.calibrated), CALIBRATED_PRIOR)

        # 3. which candidates can reach the significant rows (gate by path)
        sig_paths = set()
        for r in rows_tr:
            if abs(r.z_normal) > crit:
                sig_paths |= _row_paths(r, baseline.friction)
        if any(abs(r.z) > crit for r in pres_tr):
            sig_paths.add("switch_run" if baseline.friction == "switch" else "adams_run")
        if gap_tr.p_value < ST.ALPHA / 2 and not sig_paths:      # a gap of many small rows: every path
            for r in rows_tr:
                sig_paths |= _row_paths(r, baseline.friction)
        reached = [c for c in cands if set(c.effect.reaches) & sig_paths]
        time_sig = any(abs(r.z_normal) > crit for r in rows_tr if parse_modal(r.key) is None) or \
            any(abs(r.z) > crit for r in pres_tr)

        # 4. modal curves of the candidates that reach the stick modes (cached per baseline)
        from calib.gap import modal as MD

        dirs = {c.name: tuple(float(x) for x in c.direction) for c in train[0].dataset.channels
                if c.name in FRF_CHANNELS}
        projection = MD.ods_projection(baseline.spec, dirs)
        key = (baseline.rig, baseline.bushings, tuple(sorted(baseline.overrides.items())),
               projection.round(12).tobytes())
        null = MD.null_modes(baseline.spec, projection, key)
        modal_cands = [c for c in reached if "stick_modes" in c.effect.reaches]
        todo = [(baseline.rig, baseline.bushings, tuple(sorted(baseline.overrides.items())), c, k, projection)
                for c in modal_cands for k in range(c.n_directions) if (key, c.name, repr(c.effect), k) not in MD._CACHE]
        if todo:
            say(f"modal search: {len(todo)} candidate directions over their physical range")
            for (_, _, _, c, k, _), cur in zip(todo, runner.map(_curve_job, todo, "modal curves")):
                MD._CACHE[(key, c.name, repr(c.effect), k)] = cur
        models = {}
        for c in reached:
            curves = [MD.modal_curve(baseline.spec, c, k, projection, key) if c in modal_cands else None
                      for k in range(c.n_directions)]
            models[c.name] = CandidateModel(c, curves)
        links = modal_links(null, _features_of(base_res), mfeat)
        base_pred_tr = _modal_base(lay_tr.entries, base_vals_tr, links, null)
        pred_tr = Predictor("train", lay_tr.entries, base_pred_tr, links, cal_J)
        disc_tr = LK.make_grouped(_correlation(lay_tr), _d_matrix(rows_tr, lay_tr), [LK.row_group(f) for f in lay_tr.names])
        z_base = _zv(lay_tr, base_pred_tr)
        log_e_base = null_evidence(pred_tr, lay_tr, disc_tr, cal_sigma)[0] + _presence_ll(meas_present, base_ens, train)
        if lay_ho is not None:
            base_vals_ho = np.array([base_ens[c].mean.get(k, np.nan) for c, k in lay_ho.entries])
            base_pred_ho = _modal_base(lay_ho.entries, base_vals_ho, links, null)
            pred_ho = Predictor("holdout", lay_ho.entries, base_pred_ho, links, None)
            disc_ho = LK.make_grouped(_correlation(lay_ho), _d_matrix(rows_ho, lay_ho),
                                      [LK.row_group(f) for f in lay_ho.names])
        for mdl in models.values():
            mdl.time["train"] = time_emulator(mdl.candidate.n_directions, base_vals_tr, R)
            if lay_ho is not None:
                mdl.time["holdout"] = time_emulator(mdl.candidate.n_directions, base_vals_ho, R)

        # 5. the time-designed candidates' fixed design of runs (shared by every diagnosis of this baseline)
        designed = [c for c in reached if c.effect.kind in TIME_DESIGNED] if time_sig else []
        if designed:
            pairs, owners = [], []
            for c in designed:
                for s in _design_points(c):
                    eff = c.at(s)
                    for m in train:
                        pairs.append((_job(baseline, m, effects=(eff,) if eff else (), settings=settings,
                                           seed=settings.seed), m))
                    owners.append((c, s))
            res = run(pairs, f"design runs of {len(designed)} candidates")
            for i, (c, s) in enumerate(owners):
                ens = _ensembles(res[i * len(train):(i + 1) * len(train)], mfeat, fs)
                v = np.array([ens[cl].mean.get(k, np.nan) for cl, k in lay_tr.entries])
                models[c.name].time["train"].add(s, v, 1.0)

        # 6. the first fit of every reached candidate
        say(f"fitting {len(reached)} candidates")
        fits = {}
        for c in reached:
            f = fit(models[c.name], pred_tr, lay_tr, disc_tr, cal_sigma)
            fits[c.name] = {"fit": f, "log_evidence": f.log_evidence + _presence_ll(meas_present, base_ens, train),
                            "category": c.category, "designed": c in designed}
        # the most any candidate could gain on the rows only driven runs see
        z_perfect = z_base.copy()
        z_perfect[pred_tr.time_rows] = 0.0
        gain_time = max(disc_tr.log_marginal(z_perfect) - disc_tr.log_marginal(z_base), 0.0) if time_sig else 0.0
        # rows only driven runs see are within the noise: the runs at the optimum confirm the two best at most
        chosen = _survivors(fits, gain_time, settings.max_survivors if time_sig else min(2, settings.max_survivors))

        # 7. the survivors at their optimum, replicated at every condition; refit on every row
        ranked = {}
        sig_groups = {_floor_group(rows_tr, i) for i, r in enumerate(rows_tr) if abs(r.z_normal) > crit}
        sel_tr = _gap_rows(rows_tr, sig_groups)
        sel_ho = _gap_rows(rows_ho, sig_groups) if hold else np.zeros(0, int)
        if chosen:
            pairs, owners = [], []
            for name in chosen:
                c, f = models[name].candidate, fits[name]["fit"]
                eff = c.at(f.s)
                ov = _calibrated_overrides(baseline, f.y)
                for m in everything:
                    for r in range(Rc):
                        pairs.append((_job(baseline, m, effects=(eff,) if eff else (), overrides=ov, replicate=r,
                                           settings=settings, seed=settings.seed + r), m))
                owners.append(name)
            res = run(pairs, f"confirming {len(chosen)} candidates at their optimum")
            per = len(everything) * Rc
            for i, name in enumerate(owners):
                chunk = res[i * per:(i + 1) * per]
                ens = _ensembles(chunk, mfeat, fs)
                mdl, f0 = models[name], fits[name]["fit"]
                v_tr = np.array([ens[cl].mean.get(k, np.nan) if cl in ens else np.nan for cl, k in lay_tr.entries])
                if cal_J is not None:
                    v_tr = v_tr - cal_J @ f0.y          # the emulator holds the candidate's own change
                mdl.time["train"].add(f0.s, v_tr, Rc)
                if lay_ho is not None:
                    v_ho = np.array([ens[cl].mean.get(k, np.nan) if cl in ens else np.nan for cl, k in lay_ho.entries])
                    mdl.time["holdout"].add(f0.s, v_ho, Rc)
                pres_ll = _presence_ll(meas_present, ens, train)
                f = fit(mdl, pred_tr, lay_tr, disc_tr, cal_sigma, start_s=[f0.s])
                r = _ranked(mdl.candidate, "confirmed", f, f.log_evidence + pres_ll, log_e_base, lay_tr, baseline)
                r.n_runs = len(chunk)
                r.ensembles = ens
                r.model = mdl
                r.rows_train = rows_of(train, ens, False)
                r.rows_holdout = rows_of(hold, ens, True) if hold else []
                after_ff = [x for m in train for x in rows_for(m.label, mvals[m.label], ens[m.label], sigma_ens, False,
                                                                floor_fraction=1.0, dof=dof)]
                zc = np.array([x.z_normal for x in decisive(after_ff)])
                r.gap_after = ST.gap_test(zc)
                _how_far(r, pred_tr, lay_tr, sel_tr, base_pred_tr)
                if lay_ho is not None:
                    _held_out(r, pred_ho, lay_ho, sel_ho, base_pred_ho, disc_ho, meas_present, base_ens, ens, hold)
                ranked[name] = r
        for name, d in fits.items():
            if name not in ranked:
                ranked[name] = _ranked(models[name].candidate, "design" if d["designed"] else "modal", d["fit"],
                                       d["log_evidence"], log_e_base, lay_tr, baseline)
        pairs_tried = []
        if settings.pairs:      # 7b. two effects when one is not enough (calib.gap.pairs)
            held = {} if lay_ho is None else dict(pred_ho=pred_ho, lay_ho=lay_ho, disc_ho=disc_ho, base_pred_ho=base_pred_ho)
            ctx = PR.PairContext(
                models, pred_tr, lay_tr, disc_tr, cal_sigma, cal_J, log_e_base, base_pred_tr, sel_tr, sel_ho, baseline.spec,
                projection, train, hold, everything, base_ens, Rc, run=run, shrink=shrink, rows_of=rows_of, say=say,
                job=lambda effs, m, ov, r: _job(baseline, m, effects=effs, overrides=ov, replicate=r, settings=settings,
                                                seed=settings.seed + r),
                ensembles=lambda res: _ensembles(res, mfeat, fs), overrides=lambda y: _calibrated_overrides(baseline, y),
                presence=lambda ens, ms: _presence_ll(meas_present, ens, ms), holdout_margin=HOLDOUT_MARGIN,
                floor_rows=lambda ens: [x for m in train for x in rows_for(m.label, mvals[m.label], ens[m.label], sigma_ens,
                                                                           False, floor_fraction=1.0, dof=dof)], **held)
            found, pairs_tried, pair_notes = PR.forward_selection(ctx, ranked, settings)
            notes += pair_notes
            ranked.update({p.candidate.name: p for p in found})
        for c in cands:
            if c.name not in ranked:
                ranked[c.name] = Ranked(c, "not_reached", np.zeros(c.n_directions), np.full(c.n_directions, np.inf),
                                        log_e_base, 0.0, math.nan, math.nan, math.nan)
                ranked[c.name].tau = {}

        # 8. the catch-all, the category posterior, the verdict
        fitted = [r for r in ranked.values() if r.stage != "not_reached" and not PR.is_pair(r)]
        deltas = np.column_stack([z_base - r_z for r_z in (_zv(lay_tr, pred_tr.values(r.model or models[r.candidate.name],
                                                                                       r.s, r.y, r.assignment))
                                                           for r in fitted)]) if fitted else np.zeros((lay_tr.n, 0))
        base_presence = _presence_ll(meas_present, base_ens, train)
        log_e_m0 = LK.catch_all_evidence(disc_tr, z_base, deltas) + base_presence
        spans = {c: le + base_presence for c, le in
                 LK.category_span_evidences(disc_tr, z_base, deltas, [r.candidate.category for r in fitted]).items()}
        entries = [(r.candidate.category, PR.posterior_log_evidence(r)) for r in ranked.values()] + list(spans.items())
        posterior = LK.category_posterior(entries, log_e_m0, settings.catch_all_prior)
        for r in ranked.values():
            r.probability = posterior.get(r.candidate.category)
        ranking = sorted(ranked.values(), key=lambda r: -r.log_evidence)
        verdict, claimed = LK.verdict_from(posterior, settings.claim)
        winner, ambiguous, amb_cats, separating = None, [], [], []
        if verdict == "effect":
            best_of = {}
            for r in ranking:
                best_of.setdefault(r.candidate.category, r)
            winner = best_of[claimed[0]]
            if winner.holdout_worse:
                notes.append(f"unexplained: {winner.candidate.name} makes the held-out conditions worse "
                             f"(ln likelihood {winner.holdout_log_ratio:+.1f} against the baseline's)")
                verdict, winner = "unexplained", None
            elif len(claimed) > 1:
                amb_cats = list(claimed)
                ambiguous = [best_of[k].candidate.name for k in claimed]
                a, b = best_of[claimed[0]], best_of[claimed[1]]
                if a.stage == "confirmed" and b.stage == "confirmed":
                    separating = separating_measurements(runner, baseline, a, b, train, mfeat, sigma_ens, settings)
        if verdict == "unexplained":
            notes.append("unexplained: " + _why(posterior, settings, ranking))
        best = winner or next((r for r in ranking if r.stage == "confirmed"), None)
        if best is not None and best.rows_train:
            after_ff = [x for m in train for x in rows_for(m.label, mvals[m.label], best.ensembles[m.label], sigma_ens,
                                                            False, floor_fraction=1.0, dof=dof)]
            crit_after = ST.z_critical(max(len(decisive(after_ff)), 1))
            tail = _describe_residual(decisive(after_ff), crit_after, "its model-form floor")
            residual = (f"after the fit of {best.candidate.name}: {tail}" + ("" if winner else
                        "; before (the baseline): " + _describe_residual(rows_tr, crit)))
        else:
            residual = "the baseline: " + _describe_residual(rows_tr, crit)
    finally:
        if own:
            runner.close()
    result = Diagnosis(verdict, winner, ranking, shown_tr, shown_ho, gap_tr, gap_ho, baseline.describe(), conditions,
                       ambiguous, separating, residual, notes, timing(), category_posterior=posterior,
                       ambiguous_categories=amb_cats, log_evidence_baseline=log_e_base, log_evidence_catch_all=log_e_m0,
                       log_evidence_spans=spans, pairs=pairs_tried,
                       thresholds=thresholds, measured=mfeat,
                       simulated={"baseline": base_ens, **{r.candidate.name: r.ensembles for r in ranking
                                                           if r.stage == "confirmed"}})
    return _finish(result, report)


def _finish(result: Diagnosis, report):
    if report:
        from calib.gap.report import write_report

        result.files.update(write_report(result, report))
    return result


def _curve_job(args):
    """One modal curve in a worker (module-level for the process pool)."""
    from calib.gap.jobs import _spec
    from calib.gap.modal import modal_curve
    from model.rig.spec.params import with_values

    rig, bushings, overrides, c, k, projection = args
    spec = with_values(_spec(rig, bushings), dict(overrides))
    return modal_curve(spec, c, k, projection, None)


def _zv(layout, values: np.ndarray) -> np.ndarray:
    return layout.z({e: v for e, v in zip(layout.entries, values) if np.isfinite(v)})


def _modal_base(entries, base_vals, links, null) -> np.ndarray:
    """The baseline's values with its stick-mode rows through the eigen route (bias-corrected eigen
    frequency, :mod:`calib.gap.search`), the model every candidate is compared with at s = 0."""
    out = np.array(base_vals, float)
    for r, (cond, key) in enumerate(entries):
        p = parse_modal(key)
        if p is None:
            continue
        j = links.assign.get((cond, p[1]))
        if j is None:
            continue
        if p[0] == "frequency":
            out[r] = float(null.frequency[j]) * links.ratio(cond, j)
        else:
            out[r] = float(null.damping[j]) + links.offset(cond, j)
    return out


def _correlation(layout) -> np.ndarray:
    """The layout's noise correlation C (its whitening W = L^-1: C = (W^T W)^-1)."""
    W = layout.W
    if W.size == 0:
        return np.zeros((0, 0))
    L = np.linalg.inv(W)
    return L @ L.T


def _d_matrix(rows, layout) -> np.ndarray:
    groups = [_floor_group(rows, i) for i in range(len(rows))]
    return LK.discrepancy_matrix(rows, groups, layout.sigma, lambda r: floor(r.feature, r.measured))


def _presence_ll(meas_present: dict, ens: dict, ms) -> float:
    return float(sum(presence_log_likelihood(meas_present[m.label], presence_probability(ens[m.label]))
                     for m in ms if m.label in ens))


def _calibrated_overrides(baseline, y) -> dict:
    """{path: SI value} of the calibrated parameters shifted by ``y`` (internal: ln)."""
    from model.rig.spec.params import get_parameter

    return {p: get_parameter(baseline.spec, p)[0] * math.exp(float(v)) for p, v in zip(baseline.calibrated, y)}


def _ranked(c: Candidate, stage: str, f, log_e: float, log_e_base: float, layout, baseline) -> Ranked:
    zw = layout.whiten(f.z)
    chi2 = float(zw @ zw)
    ic = ST.information_criteria(chi2, c.n_directions, layout.n)
    log_grid = tuple(c.one_sided(k) for k in range(c.n_directions))
    cal = {p: v for p, v in _calibrated_overrides(baseline, f.y).items()} if len(f.y) else {}
    return Ranked(c, stage, np.array(f.s, float), np.array(f.sd_s, float), log_e, 2.0 * (log_e - log_e_base), chi2,
                  ic["aic"], ic["bic"], y=np.array(f.y, float), log_likelihood=f.log_likelihood, log_occam=f.log_occam,
                  tau=f.tau, at_bound=f.at_bound, log_grid=log_grid, calibrated=tuple(baseline.calibrated),
                  calibrated_values=cal, assignment=f.assignment)


def _how_far(r: Ranked, pred, layout, sel, base_pred):
    v = pred.values(r.model, r.s, r.y, r.assignment)
    r.shrink_train = shrink(_zv(layout, base_pred)[sel], _zv(layout, v)[sel])


def _held_out(r: Ranked, pred, layout, sel, base_pred, disc, meas_present, base_ens, ens, hold):
    v = pred.values(r.model, r.s, None, r.assignment)
    r.shrink_holdout = shrink(_zv(layout, base_pred)[sel], _zv(layout, v)[sel])
    ll_c = disc.log_marginal(_zv(layout, v)) + _presence_ll(meas_present, ens, hold)
    ll_b = disc.log_marginal(_zv(layout, base_pred)) + _presence_ll(meas_present, base_ens, hold)
    r.holdout_log_ratio = float(ll_c - ll_b)
    r.holdout_worse = bool(ll_c < ll_b - HOLDOUT_MARGIN)


def _why(posterior: dict, settings, ranking) -> str:
    top = [(k, p) for k, p in posterior.items() if k != "catch_all"][:3]
    parts = [f"the catch-all (some mixture of the candidates' changes) holds {posterior.get('catch_all', 0):.0%}"]
    parts.append("the best categories: " + ", ".join(f"{k} {p:.0%}" for k, p in top))
    parts.append(f"an effect needs {settings.claim:.0%} on at most {LK.MAX_AMBIGUOUS} categories")
    return "; ".join(parts)


def separating_measurements(runner, baseline, a: Ranked, b: Ranked, train, mfeat, sigma_ens, settings,
                            n_best: int = 5) -> list:
    """Where two fitted candidates differ most, in sigma, at conditions the data do not have: brake
    pressure 0.75x the lowest and 1.25x the highest measured, speed 0.5x the lowest and 2x the highest
    (one run each), compared feature by feature with the sigma the baseline's spread and floors give."""
    import dataclasses

    from calib.data.dataset import OperatingCondition

    ps = [m.dataset.condition.brake_pressure for m in train]
    vs = [m.dataset.condition.ramp_speed for m in train]
    probes = [(0.75 * min(ps), 0.5 * min(vs)), (1.25 * max(ps), 2.0 * max(vs)), (0.75 * min(ps), 2.0 * max(vs)),
              (1.25 * max(ps), 0.5 * min(vs))]
    ref = train[0]
    pairs = []
    for p, v in probes:
        ds = dataclasses.replace(ref.dataset, condition=OperatingCondition(p, v))
        mm = dataclasses.replace(ref, dataset=ds, label=condition_label(ds.condition))
        for r in (a, b):
            pairs.append(_job(baseline, mm, effects=PR.effects_of(r.candidate, r.s), settings=settings,
                              seed=settings.seed))
    res = runner.run(pairs, "separating measurement")
    out = []
    rel = {}
    for (cond, key), s in sigma_ens.items():
        m = mfeat[cond].by_key().get(key)
        if m is not None and np.isfinite(s) and m.value:
            rel.setdefault(key, []).append(s / abs(m.value))
    from calib.gap.compare import measured_values as mv, simulated_values as sv

    for i, (p, v) in enumerate(probes):
        fa, fb = res[2 * i].features, res[2 * i + 1].features
        if fa is None or fb is None:
            continue
        va, vb = mv(fa), sv(fa, fb, settings.features)
        for k, m in va.items():
            if k not in vb or m.name in SUPPORTING or m.name in ("stick_mode_mac",):
                continue
            s_rel = np.mean(rel.get(k, [0.0]))
            sigma = math.sqrt(2 * (s_rel * abs(m.value)) ** 2 + 2 * m.sigma ** 2 + floor(m.name, m.value) ** 2)
            if sigma > 0:
                out.append({"condition": condition_label(OperatingCondition(p, v)), "feature": m.name,
                            "sensor": m.sensor, a.candidate.name: m.value, b.candidate.name: vb[k],
                            "difference_sigma": abs(m.value - vb[k]) / sigma})
    out.sort(key=lambda d: -d["difference_sigma"])
    return out[:n_best]


__all__ = ["DETECTION_FRACTION", "NEEDS_CYCLES", "Diagnosis", "DiagnosisSettings", "Ranked", "VERDICTS", "diagnose",
           "separating_measurements", "shrink"]
