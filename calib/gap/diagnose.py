"""The gap diagnosis: where the sim-to-real gap lies, which unmodelled effect causes it, how far it shrinks.

:func:`diagnose` (``calib diagnose``) compares measured rig datasets with the baseline model
simulated at the same conditions through the same sensor chain and feature extraction
(:mod:`calib.gap.jobs`, :mod:`calib.data.features`), then:

1. **where** -- the baseline's residual per feature x condition x sensor with its uncertainty
   (:mod:`calib.gap.compare`; the model's own run-to-run spread from ``replicates`` runs per
   condition) and a significance flag (Bonferroni, :mod:`calib.gap.stats`); the gap test decides
   whether there is a gap at all;
2. **which** -- every candidate effect (:mod:`calib.gap.candidates`) is screened: two runs per fit
   direction at the training conditions, a response surface with the baseline as its origin, a
   bounded least-squares fit (:mod:`calib.gap.fit`). The best candidate of each category (``top``
   categories) is refitted: runs around its screening optimum, the surface refitted, ``refit_rounds``
   times, then ``replicates`` runs at the optimum confirm it. Ranking by ``2 ln B`` (Laplace,
   Occam factor over the physical bounds), BIC and AIC beside it;
3. **how far** -- the gap before and after each refitted candidate on the training rows and on the
   held-out conditions (``shrink`` = the fraction of the gap closed over the rows the baseline gets
   wrong there, noise removed: :func:`_shrink`), and the fitted parameters with 95 % intervals.

Verdict: ``no_significant_gap`` when the gap test passes on the training conditions; ``effect`` when
the best refitted candidate earns its keep (``2 ln B >= EVIDENCE_STRONG``), closes at least
``MIN_SHRINK`` of the gap, leaves nothing beyond the model-form floor after its fit, and does not
make the held-out conditions significantly worse; else
``unexplained``, with what the residual looks like. Two candidates within ``EVIDENCE_MARGIN`` are
reported as not separable by these data, with the measurement that would separate them
(:func:`separating_measurements`). With the ADAMS law (~10x slower) the screening runs on the
switch law (the exact closed-form path) and only the refits and confirmations on eq. 5.2.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from calib.data.features import FeatureSettings, extract_features
from calib.gap import stats as ST
from calib.gap.candidates import Candidate, select_candidates
from calib.gap.compare import (FLOORS, SUPPORTING, condition_label, decisive, ensemble, measured_values,
                               pooled_spread, rows_for, simulated_values, spread_correlation)
from calib.gap.fit import Emulator, build_layout, fit_candidate
from calib.gap.inputs import CALIBRATED_PRIOR, check_conditions, load_baseline, load_measurements
from calib.gap.jobs import Runner, SimJob

VERDICTS = ("effect", "no_significant_gap", "unexplained")
# An explanation closes at least half the gap's distance (three quarters of its excess chi-square): a
# gap the data resolve but that sits below the model-form floor leaves every small change "consistent"
# (a wire 15 % softer, outside the library, was "explained" by 0.36 kg at the caliper closing 32 %).
MIN_SHRINK = 0.5


@dataclass(frozen=True)
class DiagnosisSettings:
    """replicates : baseline and confirmation runs per condition (the model's spread); top : categories
    whose best candidate is refitted; refit_rounds : design rounds around a refit's optimum;
    calibrated_step : finite-difference step (ln) of the calibrated parameters; seed : sensor noise
    seed of the simulated datasets; features : the extraction (the same for both sides)."""

    replicates: int = 3
    top: int = 4
    refit_rounds: int = 2
    calibrated_step: float = math.log(1.2)
    seed: int = 101
    features: FeatureSettings = field(default_factory=FeatureSettings)


@dataclass
class Ranked:
    """One candidate in the ranking (see :meth:`Diagnosis.to_dict` for the JSON keys)."""

    candidate: Candidate
    stage: str
    s: np.ndarray
    sd_s: np.ndarray
    evidence: float
    chi2: float
    aic: float
    bic: float
    shrink_train: float | None = None
    shrink_holdout: float | None = None
    consistent: bool | None = None
    holdout_worse: bool | None = None
    gap_after: ST.GapTest | None = None
    rows_train: list = field(default_factory=list)
    rows_holdout: list = field(default_factory=list)
    holdout_chi2: float | None = None
    n_runs: int = 0
    ensembles: dict = field(default_factory=dict, repr=False)

    def parameters(self) -> dict:
        return self.candidate.parameters_at(self.s)

    def intervals(self) -> dict:
        lo = self.candidate.parameters_at(self.s - 2 * np.nan_to_num(self.sd_s, posinf=1e3))
        hi = self.candidate.parameters_at(self.s + 2 * np.nan_to_num(self.sd_s, posinf=1e3))
        return {k: sorted([lo[k], hi[k]]) for k in lo}

    def to_dict(self) -> dict:
        c = self.candidate
        return {"effect": c.name, "kind": c.effect.kind, "category": c.category, "location": c.location,
                "parameters": self.parameters(), "intervals_95": self.intervals(),
                "units": {f"effect.{c.name}.{p.name}": p.unit for p in c.effect.parameters()},
                "evidence": self.evidence, "evidence_kind": "2 ln B (Laplace) against the baseline",
                "chi2": self.chi2, "aic": self.aic, "bic": self.bic, "stage": self.stage,
                "shrink_train": self.shrink_train, "shrink_holdout": self.shrink_holdout,
                "consistent_after_fit": self.consistent, "holdout_worse": self.holdout_worse,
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
    measured: dict = field(default_factory=dict, repr=False)
    simulated: dict = field(default_factory=dict, repr=False)
    files: dict = field(default_factory=dict)

    def where(self) -> list:
        return self._rows(self.rows_train + self.rows_holdout, self.gap_train.z_crit)

    def _rows(self, rows, crit) -> list:
        return [{"feature": r.feature, "condition": r.condition, "sensor": r.sensor, "key": r.key, "unit": r.unit,
                 "measured": r.measured, "simulated": r.simulated, "uncertainty": r.uncertainty, "z": r.z,
                 "significant": bool(abs(r.z) > crit), "holdout": r.holdout, "decisive": r.feature not in SUPPORTING}
                for r in rows]

    def to_dict(self) -> dict:
        best = self.winner or (self.ranking[0] if self.ranking and self.ranking[0].stage == "refit" else None)
        after = None if best is None else {"effect": best.candidate.name,
                                           "rows": self._rows(best.rows_train + best.rows_holdout, self.gap_train.z_crit)}
        return {"verdict": self.verdict, "winner": None if self.winner is None else self.winner.to_dict(),
                "where_after": after,
                "ranking": [r.to_dict() for r in self.ranking], "where": self.where(),
                "gap": {"train": self.gap_train.to_dict(),
                        "holdout": None if self.gap_holdout is None else self.gap_holdout.to_dict()},
                "ambiguous_with": self.ambiguous, "separating_measurements": self.separating,
                "residual": self.residual, "baseline": self.baseline, "conditions": self.conditions,
                "floors": {k: {"kind": v[0], "value": v[1], "why": v[2]} for k, v in FLOORS.items()},
                "thresholds": {"alpha": ST.ALPHA, "evidence_strong": ST.EVIDENCE_STRONG,
                               "evidence_margin": ST.EVIDENCE_MARGIN},
                "notes": self.notes, "timing": self.timing, "files": self.files}


# ----------------------------------------------------------------------------- helpers
def _job(baseline, m, *, effects=(), overrides=None, replicate=0, friction=None, settings, seed):
    ds = m.dataset
    dirs = tuple((c.name, tuple(float(x) for x in c.direction)) for c in ds.channels if c.quantity == "acceleration")
    return SimJob(baseline.rig, baseline.bushings, friction or baseline.friction,
                  tuple(sorted({**baseline.overrides, **(overrides or {})}.items())), tuple(effects),
                  ds.condition.brake_pressure, ds.condition.ramp_speed, ds.duration, ds.sample_rate, replicate, seed,
                  settings.features, directions=dirs)


def _ensembles(results, measurements, mfeat, fsettings) -> dict:
    """{label: Ensemble} of results grouped per measurement (in the order the jobs were made)."""
    out = {}
    per = {}
    for res, m in results:
        per.setdefault(m.label, ([], [], []))
        if res.features is None:
            per[m.label][1].append(res.failure)
        else:
            per[m.label][0].append(simulated_values(mfeat[m.label], res.features, fsettings))
            per[m.label][2].append(res.features.spectrum)
    for label, (vals, fails, spectra) in per.items():
        out[label] = ensemble(vals, fails, spectra[0] if spectra else None)
    return out


def _shrink(before: np.ndarray, after: np.ndarray, crit: float) -> float | None:
    """Fraction of the gap closed over the rows the baseline gets significantly wrong (None: none):
    ``1 - sqrt(sum z_after^2 - n) / sqrt(sum z_before^2 - n)`` (the noise, one per row, is no gap)."""
    sel = np.abs(before) > crit
    if not sel.any():
        return None
    n = int(sel.sum())
    b = max(float(before[sel] @ before[sel]) - n, 1e-12)
    a = max(float(after[sel] @ after[sel]) - n, 0.0)
    return float(1.0 - np.sqrt(a / b))


def _describe_residual(rows, crit) -> str:
    bad = [r for r in rows if abs(r.z) > crit]
    if not bad:
        return "no feature is beyond its uncertainty"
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
        size = f", by up to {100 * max(rel):.1f} %" if rel and "band_level" not in feat and "mac" not in feat else ""
        if any(r.measured is None or r.simulated is None for r in rs):
            direction = "present on one side only"
            size = ""
        parts.append(f"{feat} ({', '.join(sensors)}) {direction}{size} at {'; '.join(conds)}")
    return "; ".join(parts)


# ----------------------------------------------------------------------------- the front door
def diagnose(datasets, *, rig: str = "thesis", bushings: str | None = None, parameters: str | None = None,
             friction: str = "switch", holdout=(), candidates=None, workers: int | None = None,
             progress: bool = True, settings: DiagnosisSettings = DiagnosisSettings(), report: str | None = None,
             runner: Runner | None = None, storage: str | None = None, overrides: dict | None = None,
             si: bool = False, scheduler: str | None = None) -> Diagnosis:
    """Diagnose the gap between ``datasets`` and the baseline (module docstring).

    Parameters
    ----------
    datasets, holdout : dataset directories (one operating condition each), trained on / held out
    rig : rig file or packaged name; bushings : its bushing set; parameters : a parameter-set file
        or a stored study (excludes ``bushings``)
    friction : "switch" (exact closed-form path) or "adams" (eq. 5.2, CVODES)
    candidates : candidate names (default: every candidate of the rig)
    workers : simulation processes (default 2 on >= 2 cores)
    report : directory for the HTML report and its figures (:mod:`calib.gap.report`)
    runner : a :class:`~calib.gap.jobs.Runner` to use (and its cache, e.g. across a benchmark's
        diagnoses); default a new one with ``workers``, ``scheduler`` and ``progress``, closed on return
    scheduler : a dask scheduler address for the simulations (None: ``$CALIB_SCHEDULER``, else
        ``workers`` local processes; :mod:`calib.executor`); the result does not depend on it

    Raises
    ------
    InputError for bad input (another rig's dataset, repeated or trained-on held-out conditions, an
    unknown candidate, contradictory options).
    """
    t0 = time.perf_counter()
    if report:
        from core.outputs import check_output_path

        check_output_path(report, "--report")      # refused before any work, nothing half-written
    baseline = load_baseline(rig, bushings, parameters, friction, storage, overrides, si)
    train = load_measurements(datasets, baseline.spec)
    hold = load_measurements(holdout, baseline.spec, holdout=True)
    check_conditions(train, hold)
    from calib.limits import Rate, check_duration

    for m in train + hold:   # each condition is simulated several times for as long as it was measured
        check_duration(f"dataset {m.path}", m.dataset.duration,
                       Rate(m.dataset.sample_rate, 800, 0.1 if friction == "switch" else 6.0), "the rig simulation")
    cands = select_candidates(baseline.spec, candidates)
    fs = settings.features
    everything = train + hold
    mfeat = {m.label: extract_features(m.dataset, fs) for m in everything}
    mvals = {label: measured_values(f) for label, f in mfeat.items()}
    notes = [f"{m.label}: {n}" for m in everything for n in mfeat[m.label].notes]
    R = max(settings.replicates, 2)
    own = runner is None
    runner = Runner(workers, progress, scheduler=scheduler) if own else runner
    jobs0, simulated0, wall0 = runner.n_jobs, runner.n_simulated, runner.wall_s
    try:
        def run(pairs, desc):
            jobs = [j for j, _ in pairs]
            return list(zip(runner.run(jobs, desc), [m for _, m in pairs]))

        def runs_at(s_effect, ms, replicates, law=None, desc=""):
            eff = () if s_effect is None else (s_effect,)
            pairs = [(_job(baseline, m, effects=eff, replicate=r, friction=law, settings=settings,
                           seed=settings.seed + r), m) for m in ms for r in range(replicates)]
            return run(pairs, desc)

        # 1. the baseline at every condition, replicated: the model's spread
        base_res = runs_at(None, everything, R, desc="baseline runs")
        base_ens = _ensembles(base_res, everything, mfeat, fs)
        failed = [lab for lab, e in base_ens.items() if not e.mean]
        if failed:
            from core.errors import EvaluationFailure

            raise EvaluationFailure(f"the baseline could not be simulated at {failed}: {base_ens[failed[0]].failures[:1]}")
        sigma_ens = pooled_spread(mvals, base_ens)
        spread = spread_correlation(base_ens, [k for k in mvals[train[0].label] if "#" not in k])
        rows_tr_all = [r for m in train for r in rows_for(m.label, mvals[m.label], base_ens[m.label], sigma_ens, False)]
        rows_ho_all = [r for m in hold for r in rows_for(m.label, mvals[m.label], base_ens[m.label], sigma_ens, True)]
        rows_tr, rows_ho = decisive(rows_tr_all), decisive(rows_ho_all)
        lay_tr = build_layout(rows_tr, {m.label: mfeat[m.label] for m in train}, spread)
        lay_ho = build_layout(rows_ho, {m.label: mfeat[m.label] for m in hold}, spread) if hold else None
        # the rows a fit through single runs is held to (the simulated side one run, not R)
        rows_fit = decisive([r for m in train for r in rows_for(m.label, mvals[m.label], base_ens[m.label], sigma_ens,
                                                                 False, n_sim=1)])
        lay_fit = build_layout(rows_fit, {m.label: mfeat[m.label] for m in train}, spread)
        z0 = np.array([r.z for r in rows_tr])
        zw0 = lay_tr.whiten(z0)
        gap_tr = ST.gap_test(z0, zw0)
        gap_ho = ST.gap_test(np.array([r.z for r in rows_ho]), lay_ho.whiten(np.array([r.z for r in rows_ho]))) \
            if hold else None
        crit = gap_tr.z_crit

        base_vals_tr = np.array([base_ens[c].mean.get(k, np.nan) for c, k in lay_tr.entries])

        # 2. the calibrated parameters' sensitivities (regularized in every fit)
        cal_J, cal_sigma = None, None
        if baseline.calibrated:
            from model.rig.spec.params import get_parameter

            pairs = []
            for p in baseline.calibrated:
                v = get_parameter(baseline.spec, p)[0] * math.exp(settings.calibrated_step)
                pairs += [(_job(baseline, m, overrides={p: v}, settings=settings, seed=settings.seed), m) for m in train]
            res = run(pairs, "calibrated-parameter sensitivities")
            cal_J = np.zeros((lay_tr.n, len(baseline.calibrated)))
            for j, p in enumerate(baseline.calibrated):
                ens = _ensembles(res[j * len(train):(j + 1) * len(train)], train, mfeat, fs)
                v = np.array([ens[c].mean.get(k, np.nan) for c, k in lay_tr.entries])
                cal_J[:, j] = np.nan_to_num((v - base_vals_tr) / settings.calibrated_step)
            cal_sigma = np.full(len(baseline.calibrated), CALIBRATED_PRIOR)

        # 3. screening: two runs per direction (the switch law's exact path for an ADAMS diagnosis)
        screen_law = "switch"
        if screen_law != baseline.friction:
            sres = runs_at(None, train, 1, law=screen_law, desc="baseline on the screening law")
            screen_base = _ensembles(sres, train, mfeat, fs)
            screen_ref = np.array([screen_base[c].mean.get(k, np.nan) for c, k in lay_tr.entries])
        else:
            screen_ref = base_vals_tr
        designs = []
        for c in cands:
            for k in range(c.n_directions):
                for st in c.screening_steps(k):
                    s = np.zeros(c.n_directions)
                    s[k] = st
                    designs.append((c, s))
        pairs, owners = [], []
        for c, s in designs:
            eff = c.at(s)
            for m in train:
                pairs.append((_job(baseline, m, effects=(eff,), friction=screen_law, settings=settings,
                                   seed=settings.seed), m))
            owners.append((c, s))
        sres = run(pairs, f"screening {len(cands)} candidates")
        emulators = {c.name: Emulator(c.n_directions) for c in cands}
        for c in cands:
            emulators[c.name].add(np.zeros(c.n_directions), base_vals_tr, weight=R)
        for i, (c, s) in enumerate(owners):
            chunk = sres[i * len(train):(i + 1) * len(train)]
            ens = _ensembles(chunk, train, mfeat, fs)
            v = np.array([ens[cl].mean.get(k, np.nan) for cl, k in lay_tr.entries])
            if screen_law != baseline.friction:   # the surrogate's change, added to the real baseline
                v = base_vals_tr + (v - screen_ref)
            emulators[c.name].add(s, v)
        ranked = {}

        def base_chi2(layout):
            zb = layout.whiten(layout.z({e: v for e, v in zip(lay_tr.entries, base_vals_tr) if np.isfinite(v)}))
            if cal_J is None:
                return float(zb @ zb)
            return fit_candidate(layout, Emulator(1, [np.zeros(1)], [base_vals_tr], [1.0]), [(0.0, 0.0)],
                                 [(0.0, 0.0)], cal_jacobian=cal_J, cal_sigma=cal_sigma, n_grid=1).chi2

        chi2_base, chi2_base_fit = base_chi2(lay_tr), base_chi2(lay_fit)
        for c in cands:
            bounds = c.s_bounds()
            trust = [(0.0, 4.5) if c.one_sided(k) else (-2.0, 2.0) for k in range(c.n_directions)]
            f = fit_candidate(lay_fit, emulators[c.name], bounds, trust, cal_jacobian=cal_J, cal_sigma=cal_sigma)
            ranked[c.name] = _rank(c, "screening", f, chi2_base_fit, lay_fit.n, len(emulators[c.name].s) - 1)

        # 4. refit the best candidate of the best categories, confirm, hold out
        refitted = []
        if gap_tr.significant:
            best_per_cat = {}
            for r in sorted(ranked.values(), key=lambda r: -r.evidence):
                best_per_cat.setdefault(r.candidate.category, r)
            chosen = sorted(best_per_cat.values(), key=lambda r: -r.evidence)[:settings.top]
            for rnd in range(settings.refit_rounds):
                pairs, owners = [], []
                for r in chosen:
                    c = r.candidate
                    for s in _refit_points(c, r.s):
                        owners.append((c, s))
                        for m in train:
                            pairs.append((_job(baseline, m, effects=(c.at(s),) if c.at(s) else (), settings=settings,
                                               seed=settings.seed), m))
                res = run(pairs, f"refit round {rnd + 1} ({len(chosen)} candidates)")
                for i, (c, s) in enumerate(owners):
                    ens = _ensembles(res[i * len(train):(i + 1) * len(train)], train, mfeat, fs)
                    emulators[c.name].add(s, np.array([ens[cl].mean.get(k, np.nan) for cl, k in lay_tr.entries]))
                new = []
                for r in chosen:
                    c = r.candidate
                    S = np.array(emulators[c.name].s)
                    trust = [(S[:, k].min() - 0.5, S[:, k].max() + 0.5) for k in range(c.n_directions)]
                    f = fit_candidate(lay_fit, emulators[c.name], c.s_bounds(), trust, cal_jacobian=cal_J,
                                      cal_sigma=cal_sigma)
                    new.append(_rank(c, "refit", f, chi2_base_fit, lay_fit.n, len(emulators[c.name].s) - 1))
                chosen = new
            # the optimum is the best point actually run (the surface only says where to look: a mode that
            # changes partner between runs bends it), unless the surface's own optimum was run and is better
            for r in chosen:
                em = emulators[r.candidate.name]
                chi2_runs = [_run_chi2(lay_fit, v) for v in em.values[1:]]
                if chi2_runs:
                    j = int(np.argmin(chi2_runs))
                    r.s = np.array(em.s[1 + j], float)
            # confirm at the optimum with replicate runs, at the training and held-out conditions
            pairs, owners = [], []
            for r in chosen:
                eff = r.candidate.at(r.s)
                for m in everything:
                    for rep in range(R):
                        pairs.append((_job(baseline, m, effects=(eff,) if eff else (), replicate=rep, settings=settings,
                                           seed=settings.seed + rep), m))
                owners.append(r)
            res = run(pairs, f"confirming {len(chosen)} candidates")
            per = len(everything) * R
            for i, r in enumerate(owners):
                ens = _ensembles(res[i * per:(i + 1) * per], everything, mfeat, fs)
                _confirm(r, ens, train, hold, mvals, {m.label: mfeat[m.label] for m in train}, sigma_ens, spread,
                         lay_tr, lay_ho, rows_tr, rows_ho, chi2_base, crit, gap_ho)
                refitted.append(r)
        # 5. verdict
        refitted.sort(key=lambda r: -r.evidence)
        names = {r.candidate.name for r in refitted}
        rest = sorted((r for r in ranked.values() if r.candidate.name not in names), key=lambda r: -r.evidence)
        ranking = refitted + rest
        winner, ambiguous, separating = None, [], []
        if not gap_tr.significant:
            verdict = "no_significant_gap"
            residual = "the baseline agrees with every feature within its uncertainty"
        else:
            best = refitted[0] if refitted else None
            ok = (best is not None and best.evidence >= ST.EVIDENCE_STRONG and best.consistent
                  and (best.shrink_train or 0.0) >= MIN_SHRINK and not best.holdout_worse)
            verdict = "effect" if ok else "unexplained"
            winner = best if ok else None
            after = decisive(best.rows_train) if best is not None and best.rows_train else rows_tr
            residual = _describe_residual(after if ok else rows_tr, crit)
            if not ok:
                why = []
                if best is None:
                    why.append("no candidate could be refitted")
                else:
                    if best.evidence < ST.EVIDENCE_STRONG:
                        why.append(f"the best candidate ({best.candidate.name}) has 2 ln B = {best.evidence:.1f} < "
                                   f"{ST.EVIDENCE_STRONG:g}")
                    if not best.consistent:
                        why.append(f"after its fit {best.gap_after.n_significant} rows stay beyond the model-form "
                                   f"floor (|z| > {best.gap_after.z_crit:.2f}; chi2 p = {best.gap_after.p_value:.2g})")
                        residual = ("after the best candidate (" + best.candidate.name + "): "
                                    + _describe_residual(decisive(best.rows_train), crit) + "; before: "
                                    + _describe_residual(rows_tr, crit))
                    if (best.shrink_train or 0.0) < MIN_SHRINK:
                        why.append(f"it closes {best.shrink_train or 0.0:.0%} of the gap (less than {MIN_SHRINK:.0%})")
                    if best.holdout_worse:
                        why.append("it makes the held-out conditions worse")
                notes.append("unexplained: " + "; ".join(why))
            if len(refitted) >= 2 and refitted[0].evidence - refitted[1].evidence < ST.EVIDENCE_MARGIN:
                a, b = refitted[0], refitted[1]
                ambiguous = [a.candidate.name, b.candidate.name]
                separating = separating_measurements(runner, baseline, a, b, train, mfeat, sigma_ens, settings)
    finally:
        if own:
            runner.close()
    timing = {"wall_s": time.perf_counter() - t0, "simulations": runner.n_jobs - jobs0,
              "simulated": runner.n_simulated - simulated0, "simulation_wall_s": runner.wall_s - wall0,
              "workers": runner.workers}
    result = Diagnosis(verdict, winner, ranking, rows_tr_all, rows_ho_all, gap_tr, gap_ho, baseline.describe(),
                        [{"condition": m.label, "dataset": m.path, "holdout": m.holdout,
                         "brake_pressure_pa": m.dataset.condition.brake_pressure,
                         "ramp_speed_m_per_s": m.dataset.condition.ramp_speed, "duration_s": m.dataset.duration}
                        for m in everything],
                       ambiguous, separating, residual, notes, timing, measured=mfeat,
                       simulated={"baseline": base_ens, **{r.candidate.name: r.ensembles for r in refitted}})
    if report:
        from calib.gap.report import write_report

        result.files.update(write_report(result, report))
    return result


def _refit_points(c: Candidate, s: np.ndarray) -> list:
    """Runs of a refit round around ``s``: ``s`` itself, then per direction a step either side
    (x/÷ 1.4 from the null one-sided, +-max(0.25, |s|/2) two-sided), inside the bounds."""
    out = [np.array(s, float)]
    for k, (lo, hi) in enumerate(c.s_bounds()):
        if c.one_sided(k):
            steps = (max(s[k], 0.25) / 1.4, max(s[k], 0.25) * 1.4)
        else:
            d = max(0.25, 0.5 * abs(s[k]))
            steps = (s[k] - d, s[k] + d)
        for st in steps:
            p = np.array(s, float)
            p[k] = min(max(st, lo), hi)
            out.append(p)
    return out


def _run_chi2(layout, values: np.ndarray) -> float:
    """Whitened chi-square of one run's values (n,) on ``layout``'s entries."""
    zw = layout.whiten(layout.z({e: v for e, v in zip(layout.entries, values) if np.isfinite(v)}))
    return float(zw @ zw)


def _rank(c: Candidate, stage: str, f, chi2_base: float, n_rows: int, n_runs: int) -> Ranked:
    sd_x, ranges = [], []
    for k, axes in enumerate(c.directions):
        a = axes[0]
        sd_x.append(abs(a.dx_ds(float(f.s[k]))) * float(f.posterior_sd_s[k]))
        ranges.append(a.internal_range())
    ev = ST.laplace_log_evidence(chi2_base, f.chi2 + f.chi2_prior, np.array(sd_x), np.array(ranges))
    ic = ST.information_criteria(f.chi2 + f.chi2_prior, c.n_directions, n_rows)
    return Ranked(c, stage, np.array(f.s, float), np.array(f.posterior_sd_s, float), ev, f.chi2, ic["aic"], ic["bic"],
                  n_runs=n_runs)


def _confirm(r: Ranked, ens: dict, train, hold, mvals, mfeat, sigma_ens, spread, lay_tr, lay_ho, rows_tr, rows_ho,
             chi2_base, crit, gap_ho):
    """Fill the confirmed numbers of ``r`` from its replicate ensembles ``ens`` {label: Ensemble}:
    residuals, shrink and evidence against the detection floor, the consistency test against the
    model-form floor (:mod:`calib.gap.compare`)."""
    r.ensembles = ens
    r.rows_train = [x for m in train for x in rows_for(m.label, mvals[m.label], ens[m.label], sigma_ens, False)]
    vals = {(c, k): v for c, e in ens.items() for k, v in e.mean.items()}
    z = lay_tr.z(vals)
    zw = lay_tr.whiten(z)
    chi2 = float(zw @ zw)
    # consistency: the candidate's own rows against the full floor, with the larger of the baseline's
    # and the candidate's run-to-run spread (a candidate may make the stick-slip more irregular)
    own = pooled_spread(mvals, {m.label: ens[m.label] for m in train})
    sig = {k: float(np.nanmax([sigma_ens.get(k, np.nan), own.get(k, np.nan)]))
           if np.isfinite([sigma_ens.get(k, np.nan), own.get(k, np.nan)]).any() else float("nan")
           for k in set(sigma_ens) | set(own)}
    rows_c = decisive([x for m in train for x in rows_for(m.label, mvals[m.label], ens[m.label], sig, False,
                                                          floor_fraction=1.0)])
    lay_c = build_layout(rows_c, mfeat, spread)
    zc = np.array([x.z for x in rows_c])
    r.gap_after = ST.gap_test(zc, lay_c.whiten(zc))
    r.consistent = not r.gap_after.significant
    z0 = np.array([x.z for x in rows_tr])
    r.shrink_train = _shrink(z0, z, crit)
    # evidence from the confirmed chi-square (the refit's Occam factor kept)
    sd_x, ranges = [], []
    for k, axes in enumerate(r.candidate.directions):
        sd_x.append(abs(axes[0].dx_ds(float(r.s[k]))) * float(r.sd_s[k]))
        ranges.append(axes[0].internal_range())
    r.chi2 = chi2
    r.evidence = ST.laplace_log_evidence(chi2_base, chi2, np.array(sd_x), np.array(ranges))
    ic = ST.information_criteria(chi2, r.candidate.n_directions, lay_tr.n)
    r.aic, r.bic = ic["aic"], ic["bic"]
    if hold:
        r.rows_holdout = [x for m in hold for x in rows_for(m.label, mvals[m.label], ens[m.label], sigma_ens, True)]
        zh0 = np.array([x.z for x in rows_ho])
        zh = lay_ho.z(vals)
        zhw, zh0w = lay_ho.whiten(zh), lay_ho.whiten(zh0)
        r.holdout_chi2 = float(zhw @ zhw)
        r.shrink_holdout = _shrink(zh0, zh, gap_ho.z_crit)
        allowance = 2.0 * math.sqrt(2.0 * max(lay_ho.n, 1))
        r.holdout_worse = bool(r.holdout_chi2 > float(zh0w @ zh0w) + allowance)


def separating_measurements(runner, baseline, a: Ranked, b: Ranked, train, mfeat, sigma_ens, settings,
                            n_best: int = 5) -> list:
    """Where two fitted candidates differ most, in sigma, at conditions the data do not have: brake
    pressure 0.75x the lowest and 1.25x the highest measured, speed 0.5x the lowest and 2x the highest
    (one run each), compared feature by feature with the sigma the baseline's spread and floors give."""
    from calib.data.dataset import OperatingCondition

    ps = [m.dataset.condition.brake_pressure for m in train]
    vs = [m.dataset.condition.ramp_speed for m in train]
    probes = [(0.75 * min(ps), 0.5 * min(vs)), (1.25 * max(ps), 2.0 * max(vs)), (0.75 * min(ps), 2.0 * max(vs)),
              (1.25 * max(ps), 0.5 * min(vs))]
    ref = train[0]
    pairs = []
    import dataclasses

    for p, v in probes:
        ds = dataclasses.replace(ref.dataset, condition=OperatingCondition(p, v))
        mm = dataclasses.replace(ref, dataset=ds, label=condition_label(ds.condition))
        for r in (a, b):
            eff = r.candidate.at(r.s)
            pairs.append(_job(baseline, mm, effects=(eff,) if eff else (), settings=settings, seed=settings.seed))
    res = runner.run(pairs, "separating measurement")
    out = []
    rel = {}
    for (cond, key), s in sigma_ens.items():
        m = mfeat[cond].by_key().get(key)
        if m is not None and np.isfinite(s) and m.value:
            rel.setdefault(key, []).append(s / abs(m.value))
    from calib.gap.compare import floor, measured_values as mv, simulated_values as sv

    for i, (p, v) in enumerate(probes):
        fa, fb = res[2 * i].features, res[2 * i + 1].features
        if fa is None or fb is None:
            continue
        va, vb = mv(fa), sv(fa, fb, settings.features)
        for k, m in va.items():
            if k not in vb:
                continue
            s_rel = np.mean(rel.get(k, [0.0]))
            sigma = math.sqrt(2 * (s_rel * abs(m.value)) ** 2 + 2 * m.sigma ** 2 + floor(m.name, m.value) ** 2)
            if sigma > 0:
                out.append({"condition": condition_label(OperatingCondition(p, v)), "feature": m.name,
                            "sensor": m.sensor, a.candidate.name: m.value, b.candidate.name: vb[k],
                            "difference_sigma": abs(m.value - vb[k]) / sigma})
    out.sort(key=lambda d: -d["difference_sigma"])
    return out[:n_best]
