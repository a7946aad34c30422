"""Two effects when one is not enough: forward selection of a second effect in a gap diagnosis (issue 17 item 3).

After the single-effect ranking (:func:`calib.gap.diagnose.diagnose`, steps 1-7) the singles of the
:data:`PAIR_SEEDS` best categories seed the pairs: the best single of each of the
:data:`FIRST_MEMBERS` best categories (the first effect) with each of the :data:`SECOND_PER_CATEGORY`
best singles of every other seed category (the second: the right location of a second effect is
often not its category's best single while the first is missing -- a hub bearing's mass ranked third
of the masses beside a softer knuckle, measured on the pairs split), at most
:data:`MAX_PAIR_DIRECTIONS` fit directions together, are fitted **jointly**.

- Modal first (the stuck rig is linear): a pair's stick-mode rows are its members' own predictions
  (:class:`calib.gap.search.Predictor`, each member on its modal curves with the assignment of its
  single fit, or the baseline's: both are tried, :func:`_assignments`) combined on the same
  baseline mode -- the anchor member's own track of the measured mode times the other member's
  change of the mode it continues (frequencies multiply, dampings add; each member tried as the
  anchor) --
  plus a bilinear interaction ``kappa_r g_a(s) g_b(s)`` per row (``g`` a member's rms ln-frequency
  change over the stick-mode rows) whose ``kappa`` comes from the exact eigen-analysis of the
  stuck rig with both effects at the pair's optimum (:func:`exact_rows`; one compile, refitted
  :data:`CORRECTIONS` times). It vanishes when either member is absent, so each member alone is
  its single fit. Other rows (cycle features, band levels): the members' response surfaces
  added (``v0 + dv_a + dv_b``).
- Time-domain confirmation, as singles get: the pairs that can still win (modal evidence above the
  best single's) are run at their optimum with both effects, ``confirm_replicates`` times at every
  condition; the runs' offset from the additive prediction on the rows only driven runs see is
  kept (a local correction at the optimum) and the pair is refitted on every row.
- The evidence is :func:`calib.gap.search.fit`'s Laplace evidence over both members' physical
  ranges (each member's Occam factor), the same likelihood (noise + model-form discrepancy, tau
  marginalized) as the singles'.

A pair is **reported** (added to the ranking and to the category posterior as the category
``"A+B"``) when (:func:`accept`)

1. its evidence beats the best single's by more than its Occam cost beyond Laplace's: the prior
   odds of "two effects" against "one", :data:`PAIR_PRIOR` split among the pairs tried
   (``ln(n_pairs / PAIR_PRIOR)``: 4.7 nats for 11 pairs), fixed before any case was run (a model
   prior, not tuned on the benchmark);
2. it closes what the first leaves: on the rows of the quantities the training gap test found
   significant (the rows of ``shrink``), ``1 - sqrt(gap_pair / gap_single) >= MIN_CLOSE``, gap the
   squared z beyond the noise;
3. each member carries at least :data:`MIN_SHARE` of the pair's closure (``shares``: the chi-square
   each member alone, at its pair amount, removes from the baseline's, normalized).

It stops at two. When the pair still leaves a significant gap after its fit the notes say the data
may ask for more (a third effect is not fitted). Every pair tried is reported in
``Diagnosis.pairs`` (JSON ``pairs_tried``) with its numbers, accepted or not, and why.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from calib.gap import stats as ST
from calib.gap.candidates import Candidate
from calib.gap.compare import decisive
from calib.gap.search import CandidateModel, fit, interval_95, parse_modal, time_emulator

PAIR_SEEDS = 4               # the best categories whose singles seed the pairs
FIRST_MEMBERS = 2            # first members: the best single of each of this many best categories
SECOND_PER_CATEGORY = 3      # second members: this many best singles of each other seed category
MAX_PAIR_DIRECTIONS = 3      # fit directions of a pair (its starting grid is 9^p points)
MAX_CONFIRMED = 2            # pairs run at their optimum
PAIR_PRIOR = 0.1             # prior odds of "two effects" against "one" (module docstring, item 1)
MIN_CLOSE = 0.5              # the pair closes at least half of what the best single leaves (shrink's scale)
MIN_SHARE = 0.1              # each member closes at least this share of the pair's closure
CORRECTIONS = 4              # exact joint eigen-analyses (and refits) at the modal optimum
# g_a g_b below which no interaction is estimated: each member moving the modes by < 0.1 % rms (the
# interaction, second order, is then below 1e-6 and its estimate a ratio of two rounding errors)
MIN_INTERACTION = 1e-6


# ----------------------------------------------------------------------------- the pair as a candidate
@dataclass(frozen=True)
class PairCandidate:
    """Two candidates fitted jointly: directions ``a``'s then ``b``'s (``split`` = a's count)."""

    a: Candidate
    b: Candidate

    @property
    def members(self) -> tuple:
        return (self.a, self.b)

    @property
    def split(self) -> int:
        return self.a.n_directions

    @property
    def name(self) -> str:
        return f"{self.a.name}+{self.b.name}"

    @property
    def category(self) -> str:
        return f"{self.a.category}+{self.b.category}"

    @property
    def categories(self) -> list:
        return [self.a.category, self.b.category]

    @property
    def location(self) -> str:
        return f"{self.a.location}+{self.b.location}"

    @property
    def directions(self) -> tuple:
        return self.a.directions + self.b.directions

    @property
    def n_directions(self) -> int:
        return self.a.n_directions + self.b.n_directions

    def parts(self, s) -> tuple:
        s = np.asarray(s, float)
        return s[:self.split], s[self.split:]

    def one_sided(self, k: int) -> bool:
        return self.a.one_sided(k) if k < self.split else self.b.one_sided(k - self.split)

    def s_bounds(self) -> list:
        return self.a.s_bounds() + self.b.s_bounds()

    def effects_at(self, s) -> tuple:
        sa, sb = self.parts(s)
        return tuple(e for e in (self.a.at(sa), self.b.at(sb)) if e is not None)

    def parameters_at(self, s) -> dict:
        sa, sb = self.parts(s)
        return {**self.a.parameters_at(sa), **self.b.parameters_at(sb)}


def effects_of(candidate, s) -> tuple:
    """The effects of a single candidate or of a pair at ``s`` (for a simulation job)."""
    if isinstance(candidate, PairCandidate):
        return candidate.effects_at(s)
    e = candidate.at(s)
    return () if e is None else (e,)


def is_pair(r) -> bool:
    return isinstance(getattr(r, "candidate", None), PairCandidate)


def posterior_log_evidence(r) -> float:
    """The ln evidence a ranked entry enters the category posterior with: a pair's carries its prior odds."""
    return r.log_evidence + (getattr(r, "log_prior_odds", 0.0) or 0.0)


class PairModel(CandidateModel):
    """A pair's model for :func:`calib.gap.search.fit`: the members' models; ``curves`` theirs in
    order (``fit`` reads them for the bounds), ``time["train"]`` the members' run points embedded
    (``fit`` reads its span on directions without a curve); predictions are :class:`PairPredictor`'s."""

    def __init__(self, pair: PairCandidate, ma: CandidateModel, mb: CandidateModel):
        super().__init__(pair, list(ma.curves) + list(mb.curves))
        self.members = (ma, mb)
        em = time_emulator(pair.n_directions, np.zeros(1), 1.0)
        for k, m in enumerate((ma, mb)):
            t = m.time.get("train")
            for s in ([] if t is None else t.s[1:]):
                full = np.zeros(pair.n_directions)
                if k == 0:
                    full[:pair.split] = s
                else:
                    full[pair.split:] = s
                em.add(full, np.zeros(1), 1.0)
        self.time["train"] = em


class PairPredictor:
    """Predicted rows of a pair on one layout (module docstring): ``pred`` the layout's single-candidate
    :class:`~calib.gap.search.Predictor`, ``assignments`` the members' (from their single fits);
    ``kappa`` (n,) the modal interaction, ``offset`` (n,) the runs' correction on the time rows."""

    def __init__(self, pred, pair: PairCandidate, ma, mb, assignments, anchor: int = 0):
        self.anchor = anchor
        self.pred = pred
        self.pair = pair
        self.ma, self.mb = ma, mb
        self.assignments = assignments
        self.J = pred.J
        self.base = pred.base
        n = len(pred.entries)
        self.freq_rows = np.array([r for r, _, _, kind in pred.modal_rows if kind == "frequency"], int)
        self.modal = np.array([r for r, _, _, _ in pred.modal_rows], int)
        self.kappa = np.zeros(n)
        self.offset = np.zeros(n)

    def members_at(self, s):
        sa, sb = self.pair.parts(s)
        va = self.pred.values(self.ma, sa, None, self.assignments[0])
        vb = self.pred.values(self.mb, sb, None, self.assignments[1])
        return va, vb

    def _strength(self, v) -> float:
        if not self.freq_rows.size:
            return 0.0
        b = self.base[self.freq_rows]
        x = v[self.freq_rows]
        ok = np.isfinite(x) & np.isfinite(b) & (b > 0) & (x > 0)
        return float(np.sqrt(np.mean(np.log(x[ok] / b[ok]) ** 2))) if ok.any() else 0.0

    def _null_mode(self, k: int, cond, i):
        """The baseline mode member ``k``'s prediction of measured mode (cond, i) continues (None: unknown)."""
        m, asg = (self.ma, self.mb)[k], self.assignments[k]
        if asg is not None and len(m.curves) == 1 and m.curves[0] is not None:
            t = asg.get((cond, i))
            return None if t is None else m.curves[0].null_of(t)
        return self.pred.links.assign.get((cond, i))

    def _change(self, k: int, j, s_k):
        """(frequency ratio, damping shift) member ``k`` makes at ``s_k`` on baseline mode ``j`` (its
        separable directions), None when its curves do not continue that mode."""
        ratio, shift = 1.0, 0.0
        for d, c in enumerate((self.ma, self.mb)[k].curves):
            if c is None or abs(s_k[d]) < 1e-300:
                continue
            t = c.null_tracks.get(j)
            if t is None:
                return None
            f, z = c.predict(t, s_k[d])
            f0, z0 = c.predict(t, 0.0)
            if not (np.isfinite(f) and np.isfinite(f0) and f0 > 0):
                return None
            ratio *= f / f0
            shift += z - z0
        return ratio, shift

    def additive(self, s) -> tuple:
        """(additive values (n,), g_a * g_b) at ``s`` (no interaction, no offset, no calibrated shift). On a
        stick-mode row the anchor member's prediction (its own track of the measured mode) times the
        other member's change of the *same* baseline mode (its continuation of that mode): the two
        members' own assignments may follow different modes where a strong single fit moved modes past
        each other."""
        va, vb = self.members_at(s)
        v0 = self.base
        out = v0 + (va - v0) + (vb - v0)
        for r in self.freq_rows:
            if v0[r] > 0 and va[r] > 0 and vb[r] > 0:
                out[r] = va[r] * vb[r] / v0[r]
        k0 = self.anchor
        vk = (va, vb)[k0]
        s_other = self.pair.parts(s)[1 - k0]
        for r, cond, i, kind in self.pred.modal_rows:
            j = self._null_mode(k0, cond, i)
            ch = None if j is None else self._change(1 - k0, j, s_other)
            if ch is None or not np.isfinite(vk[r]):
                continue
            out[r] = vk[r] * ch[0] if kind == "frequency" else vk[r] + ch[1]
        return out, self._strength(va) * self._strength(vb)

    def values(self, model, s, y=None, assignment=None) -> np.ndarray:
        v, g = self.additive(s)
        if self.modal.size and g > 0:
            m = self.modal
            f = np.isin(m, self.freq_rows)
            v[m[f]] = v[m[f]] * np.exp(self.kappa[m[f]] * g)
            v[m[~f]] = v[m[~f]] + self.kappa[m[~f]] * g
        v = v + self.offset
        if y is not None and self.J is not None and len(y):
            v = v + self.J @ np.asarray(y, float)
        return v


def exact_rows(pp: PairPredictor, spec, projection, s) -> dict:
    """{row: value} of the stick-mode rows from the exact eigen-analysis of the stuck rig with both
    effects at ``s``: each measured mode's joint mode is the one nearest (frequency, then measured
    shape; :func:`calib.gap.search._match`) the additive prediction, kept within 5 % of it."""
    from calib.gap.modal import stick_eigenmodes
    from calib.gap.search import _match
    from model.rig.compile import compile_rig

    modes = stick_eigenmodes(compile_rig(spec, effects=pp.pair.effects_at(s)), projection)
    add, _ = pp.additive(s)
    links = pp.pred.links
    rows = {}
    for r, cond, i, kind in pp.pred.modal_rows:
        rows.setdefault((cond, i), {})[kind] = r
    out = {}
    for cond, ms in links.measured.items():
        items = [(k, rows[(cond, k)]) for k in range(len(ms)) if (cond, k) in rows and "frequency" in rows[(cond, k)]]
        if not items:
            continue
        ratio = links.ratio(cond, -1)
        want = [(float(add[rr["frequency"]]) / ratio, ms[k][1]) for k, rr in items]
        got = _match(want, [(float(f), sh) for f, sh in zip(modes.frequency, modes.ods_shape)])
        for q, j in got.items():
            k, rr = items[q]
            f_add = want[q][0]
            if not (np.isfinite(f_add) and f_add > 0) or abs(math.log(modes.frequency[j] / f_add)) > 0.05:
                continue
            j0 = links.assign.get((cond, k))
            j0 = -1 if j0 is None else j0
            out[rr["frequency"]] = float(modes.frequency[j]) * links.ratio(cond, j0)
            if "damping" in rr:
                out[rr["damping"]] = float(modes.damping[j]) + links.offset(cond, j0)
    return out


def set_interaction(pp: PairPredictor, exact: dict, s) -> None:
    """``kappa`` of every row ``exact`` gives, from the exact values at ``s`` (module docstring)."""
    add, g = pp.additive(s)
    pp.kappa = np.zeros_like(pp.kappa)
    if g <= MIN_INTERACTION:       # a member (almost) absent: nothing to interact with
        return
    fr = set(pp.freq_rows.tolist())
    for r, v in exact.items():
        if r in fr:
            if add[r] > 0 and v > 0:
                pp.kappa[r] = math.log(v / add[r]) / g
        else:
            pp.kappa[r] = (v - add[r]) / g


# ----------------------------------------------------------------------------- the ranked pair
@dataclass
class Member:
    """One member of a ranked pair: its candidate at the pair's point (``s``, ``sd_s``, ``at_bound``
    its slices of the pair's), its ``share`` of the pair's closure."""

    candidate: Candidate
    s: np.ndarray
    sd_s: np.ndarray
    at_bound: tuple
    share: float | None
    calibrated_values: dict

    def parameters(self) -> dict:
        return self.candidate.parameters_at(self.s)

    def intervals(self) -> dict:
        c = self.candidate
        return interval_95(c, self.s, self.sd_s, tuple(c.one_sided(k) for k in range(c.n_directions)))

    def bounds_hit(self) -> list:
        return [a.parameter for k, axes in enumerate(self.candidate.directions) if k < len(self.at_bound)
                and self.at_bound[k] for a in axes]

    def to_dict(self) -> dict:
        c = self.candidate
        return {"effect": c.name, "kind": c.effect.kind, "category": c.category, "location": c.location,
                "parameters": self.parameters(), "intervals_95": self.intervals(),
                "units": {f"effect.{c.name}.{p.name}": p.unit for p in c.effect.parameters()},
                "at_bound": self.bounds_hit(), "calibrated_shifts": self.calibrated_values, "share": self.share,
                "story": c.effect.story}


@dataclass
class RankedPair:
    """A pair in the ranking, with the attributes of :class:`calib.gap.diagnose.Ranked` the diagnosis,
    its text and report read (``to_dict``: the single's keys, plus ``effects``, ``categories``,
    ``members`` and ``shares``)."""

    candidate: PairCandidate
    stage: str
    s: np.ndarray
    sd_s: np.ndarray
    log_evidence: float
    evidence: float
    chi2: float
    members: list
    log_prior_odds: float
    log_evidence_vs_single: float
    closes: float | None
    single: str
    y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    log_likelihood: float = math.nan
    log_occam: float = 0.0
    tau: dict = field(default_factory=dict)
    at_bound: tuple = ()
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
    model: object = field(default=None, repr=False)
    assignment: dict | None = field(default=None, repr=False)
    aic: float = math.nan
    bic: float = math.nan

    def parameters(self) -> dict:
        return self.candidate.parameters_at(self.s)

    def intervals(self) -> dict:
        out = {}
        for m in self.members:
            out.update(m.intervals())
        return out

    def bounds_hit(self) -> list:
        return [p for m in self.members for p in m.bounds_hit()]

    def shares(self) -> dict:
        return {m.candidate.name: m.share for m in self.members}

    def to_dict(self) -> dict:
        c = self.candidate
        units = {}
        for m in c.members:
            units.update({f"effect.{m.name}.{p.name}": p.unit for p in m.effect.parameters()})
        return {"effect": c.name, "effects": [m.name for m in c.members], "kind": "pair", "category": c.category,
                "categories": c.categories, "location": c.location, "parameters": self.parameters(),
                "intervals_95": self.intervals(), "units": units, "at_bound": self.bounds_hit(),
                "calibrated_shifts": self.calibrated_values, "members": [m.to_dict() for m in self.members],
                "shares": self.shares(), "evidence": self.evidence,
                "evidence_kind": "2 ln B against the baseline of the pair fitted jointly (marginal likelihoods: noise "
                "+ model-form discrepancy, tau marginalized; Laplace over both members' physical ranges)",
                "log_evidence": self.log_evidence, "log_prior_odds": self.log_prior_odds,
                "log_evidence_vs_best_single": self.log_evidence_vs_single, "best_single": self.single,
                "closes_what_the_single_leaves": self.closes, "log_likelihood": self.log_likelihood,
                "log_occam": self.log_occam, "discrepancy_tau": self.tau, "category_probability": self.probability,
                "chi2": self.chi2, "stage": self.stage, "shrink_train": self.shrink_train,
                "shrink_holdout": self.shrink_holdout,
                "consistent_after_fit": None if self.gap_after is None else not self.gap_after.significant,
                "holdout_worse": self.holdout_worse, "holdout_log_ratio": self.holdout_log_ratio,
                "gap_after": None if self.gap_after is None else self.gap_after.to_dict(), "n_runs": self.n_runs,
                "story": " + ".join(m.effect.story for m in c.members)}


# ----------------------------------------------------------------------------- the selection
@dataclass
class PairContext:
    """What the diagnosis hands the forward selection (its state after the single-effect ranking).
    ``job(effects, m, overrides, replicate)`` a simulation job; ``run(jobs, desc)`` -> [(result, m)];
    ``ensembles(results)`` {label: Ensemble}; ``presence(ens, ms)`` ln likelihood of the stick-slip
    presence rows; ``overrides(y)`` the calibrated parameters shifted; ``shrink(z_before, z_after)``;
    ``rows_of(ms, ens, holdout)`` the residual rows."""

    models: dict
    pred_tr: object
    lay_tr: object
    disc_tr: object
    cal_sigma: object
    cal_J: object
    log_e_base: float
    base_pred_tr: np.ndarray
    sel_tr: np.ndarray
    sel_ho: np.ndarray
    spec: object
    projection: np.ndarray
    train: list
    hold: list
    everything: list
    base_ens: dict
    replicates: int
    job: object
    run: object
    ensembles: object
    presence: object
    overrides: object
    shrink: object
    rows_of: object
    floor_rows: object
    holdout_margin: float
    say: object = None
    pred_ho: object = None
    lay_ho: object = None
    disc_ho: object = None
    base_pred_ho: object = None


def _z(layout, v) -> np.ndarray:
    return layout.z({e: x for e, x in zip(layout.entries, v) if np.isfinite(x)})


def _gap(z) -> float:
    return float(z @ z) - z.size


def closes(z_single: np.ndarray, z_pair: np.ndarray) -> float | None:
    """Fraction of what the single leaves that the pair closes: ``1 - sqrt(gap_pair / gap_single)`` (gap:
    squared z beyond the noise, one per row); None when the single leaves nothing beyond the noise."""
    g1 = _gap(z_single)
    if z_single.size == 0 or g1 <= 0:
        return None
    return float(1.0 - math.sqrt(max(_gap(z_pair), 0.0) / g1))


def shares(pp: PairPredictor, layout, sel, s) -> tuple:
    """(share of a, share of b): the chi-square each member alone at its pair amount removes from the
    baseline's on the rows ``sel``, normalized (negative gains count 0)."""
    pair = pp.pair
    sa, sb = pair.parts(s)
    zb = _z(layout, pp.base)[sel]
    va, vb = pp.members_at(s)
    gains = [max(float(zb @ zb) - float(z @ z), 0.0) for z in (_z(layout, va)[sel], _z(layout, vb)[sel])]
    tot = sum(gains)
    if tot <= 0:
        return None, None
    return gains[0] / tot, gains[1] / tot


def accept(d_log_e: float, prior_cost: float, close: float | None, share_a, share_b) -> tuple[bool, str]:
    """(reported?, why) by the rules of the module docstring."""
    why = []
    if not d_log_e > prior_cost:
        why.append(f"2 ln B against the best single {2 * d_log_e:+.1f} <= its Occam cost {2 * prior_cost:.1f}")
    if close is None or close < MIN_CLOSE:
        why.append("the single leaves nothing beyond the noise" if close is None else
                   f"closes {close:.0%} of what the single leaves (< {MIN_CLOSE:.0%})")
    for sh, which in ((share_a, "first"), (share_b, "second")):
        if sh is None or sh < MIN_SHARE:
            why.append(f"the {which} member's share {'-' if sh is None else format(sh, '.0%')} < {MIN_SHARE:.0%}")
    return (not why), ("; ".join(why) or "evidence beyond its Occam cost and closes what the single leaves")


def _combos(singles: list) -> list:
    """[(first, second)] ranked singles to pair (module docstring)."""
    by = {}
    for r in sorted(singles, key=lambda r: -r.log_evidence):
        by.setdefault(r.candidate.category, []).append(r)
    cats = list(by)[:PAIR_SEEDS]
    out, seen = [], set()
    for c1 in cats[:FIRST_MEMBERS]:
        a = by[c1][0]
        for c2 in cats:
            if c2 == c1:
                continue
            for b in by[c2][:SECOND_PER_CATEGORY]:
                key = frozenset((a.candidate.name, b.candidate.name))
                if key in seen or a.candidate.n_directions + b.candidate.n_directions > MAX_PAIR_DIRECTIONS:
                    continue
                seen.add(key)
                out.append((a, b))
    return out


def _assignments(ctx: PairContext, ranked, models) -> list:
    """The members' track assignments to try: those of their single fits, and the baseline's (a single
    fitted far from the pair's amount -- a hub mass at its 20 kg bound while a softer knuckle is missing --
    may hold an assignment of modes that have moved past each other there, wrong at the pair's point)."""
    single = tuple(r.assignment for r in ranked)
    base = tuple(ctx.pred_tr.base_assignment(m, 0) if (r.assignment is not None and m.curves and m.curves[0] is not None)
                 else r.assignment for r, m in zip(ranked, models))
    return [single] if base == single else [single, base]


def _fit_pair(ctx: PairContext, pp: PairPredictor, model: PairModel, starts) -> object:
    f = fit(model, pp, ctx.lay_tr, ctx.disc_tr, ctx.cal_sigma, start_s=starts)
    for _ in range(CORRECTIONS):
        try:
            ex = exact_rows(pp, ctx.spec, ctx.projection, f.s)
        except Exception:          # noqa: BLE001 -- a joint point that cannot be compiled keeps the additive model
            break
        set_interaction(pp, ex, f.s)
        f = fit(model, pp, ctx.lay_tr, ctx.disc_tr, ctx.cal_sigma, start_s=[f.s] + list(starts))
    return f


def forward_selection(ctx: PairContext, ranked: dict, settings) -> tuple[list, list, list]:
    """Try the pairs (module docstring); returns (reported RankedPairs, every pair tried as a dict, notes)."""
    singles = [r for r in ranked.values() if r.stage in ("confirmed", "modal", "design")
               and r.candidate.name in ctx.models]
    if not singles:
        return [], [], []
    best = max(singles, key=lambda r: r.log_evidence)
    combos = _combos(singles)
    if not combos:
        return [], [], []
    prior_cost = math.log(len(combos) / PAIR_PRIOR)
    if ctx.say:
        ctx.say(f"pairs: {len(combos)} pairs of the {PAIR_SEEDS} best categories' singles fitted jointly")
    mdl_best = best.model or ctx.models[best.candidate.name]
    z1 = _z(ctx.lay_tr, ctx.pred_tr.values(mdl_best, best.s, best.y, best.assignment))[ctx.sel_tr]
    tried = []
    for ra, rb in combos:
        pair = PairCandidate(ra.candidate, rb.candidate)
        ma, mb = ctx.models[ra.candidate.name], ctx.models[rb.candidate.name]
        model = PairModel(pair, ma, mb)
        za, zb = np.zeros(ra.candidate.n_directions), np.zeros(rb.candidate.n_directions)
        starts = [np.r_[ra.s, rb.s], np.r_[ra.s, zb], np.r_[za, rb.s]]
        pp, f = None, None
        for asg in _assignments(ctx, (ra, rb), (ma, mb)):
            for anchor in (0, 1):
                pp_k = PairPredictor(ctx.pred_tr, pair, ma, mb, asg, anchor)
                f_k = _fit_pair(ctx, pp_k, model, starts)
                if f is None or f_k.log_evidence > f.log_evidence:
                    pp, f = pp_k, f_k
        le = f.log_evidence + ctx.presence(ctx.base_ens, ctx.train)
        tried.append({"pair": pair, "model": model, "pp": pp, "fit": f, "log_evidence": le, "ra": ra, "rb": rb,
                      "stage": "modal"})
    # the pairs that can still win: run at their optimum with both effects, refitted on every row
    order = sorted(tried, key=lambda t: -t["log_evidence"])
    for t in [t for t in order if t["log_evidence"] > best.log_evidence][:MAX_CONFIRMED]:
        _confirm(ctx, t, settings)
    out, record, notes = [], [], []
    for t in order:
        pair, pp, f = t["pair"], t["pp"], t["fit"]
        d = t["log_evidence"] - best.log_evidence
        zp = _z(ctx.lay_tr, pp.values(t["model"], f.s, f.y))[ctx.sel_tr]
        close = closes(z1, zp)
        sa, sb = shares(pp, ctx.lay_tr, ctx.sel_tr, f.s)
        ok, why = accept(d, prior_cost, close, sa, sb)
        if t["stage"] != "confirmed" and ok:
            ok, why = False, "not run at its optimum (a pair is reported only after its time-domain confirmation)"
        if ok and t.get("holdout_worse"):
            ok, why = False, "makes the held-out conditions worse"
        rec = {"effects": [pair.a.name, pair.b.name], "categories": pair.categories, "stage": t["stage"],
               "log_evidence": t["log_evidence"], "log_evidence_vs_best_single": d, "best_single": best.candidate.name,
               "occam_cost": prior_cost, "closes_what_the_single_leaves": close, "shares": [sa, sb],
               "parameters": pair.parameters_at(f.s), "reported": ok, "why": why}
        record.append(rec)
        if ok:
            out.append(_ranked(ctx, t, best, d, prior_cost, close, (sa, sb)))
    if out:
        top = out[0]
        notes.append(f"pair {top.candidate.name}: 2 ln B {2 * top.log_evidence_vs_single:+.1f} against the best "
                     f"single ({best.candidate.name}; Occam cost {2 * prior_cost:.1f}), closes "
                     f"{top.closes:.0%} of what it leaves; shares " +
                     ", ".join(f"{k} {v:.0%}" for k, v in top.shares().items()))
        if top.gap_after is not None and top.gap_after.significant:
            notes.append(f"after the pair {top.candidate.name} a gap is still significant: the data may ask for a "
                         "third effect (not fitted: the selection stops at two)")
    return out, record, notes


def _confirm(ctx: PairContext, t: dict, settings) -> None:
    pair, pp, f = t["pair"], t["pp"], t["fit"]
    effs = pair.effects_at(f.s)
    ov = ctx.overrides(f.y)
    Rc = ctx.replicates
    jobs = [(ctx.job(effs, m, ov, r), m) for m in ctx.everything for r in range(Rc)]
    res = ctx.run(jobs, f"confirming the pair {pair.name} at its optimum")
    ens = ctx.ensembles(res)
    lay = ctx.lay_tr
    v_tr = np.array([ens[cl].mean.get(k, np.nan) if cl in ens else np.nan for cl, k in lay.entries])
    if ctx.cal_J is not None and len(f.y):
        v_tr = v_tr - ctx.cal_J @ f.y
    add, _ = pp.additive(f.s)
    rows = ctx.pred_tr.time_rows
    off = np.zeros_like(pp.offset)
    off[rows] = np.where(np.isfinite(v_tr[rows]), v_tr[rows] - add[rows], 0.0)
    pp.offset = off
    f2 = fit(t["model"], pp, lay, ctx.disc_tr, ctx.cal_sigma, start_s=[f.s])
    t["fit"] = f2
    t["log_evidence"] = f2.log_evidence + ctx.presence(ens, ctx.train)
    t["stage"] = "confirmed"
    t["ensembles"] = ens
    t["n_runs"] = len(res)
    if ctx.lay_ho is not None:
        ma, mb = pp.ma, pp.mb
        ph = PairPredictor(ctx.pred_ho, pair, ma, mb, pp.assignments, pp.anchor)
        v_ho = np.array([ens[cl].mean.get(k, np.nan) if cl in ens else np.nan for cl, k in ctx.lay_ho.entries])
        add_h, _ = ph.additive(f2.s)
        hr = ctx.pred_ho.time_rows
        off_h = np.zeros(len(ctx.lay_ho.entries))
        off_h[hr] = np.where(np.isfinite(v_ho[hr]), v_ho[hr] - add_h[hr], 0.0)
        ph.offset = off_h
        try:
            ex = exact_rows(ph, ctx.spec, ctx.projection, f2.s)
            set_interaction(ph, ex, f2.s)
        except Exception:          # noqa: BLE001 -- the held-out modes keep the additive model
            pass
        t["pp_ho"] = ph
        v = ph.values(t["model"], f2.s)
        zb, zc = _z(ctx.lay_ho, ctx.base_pred_ho), _z(ctx.lay_ho, v)
        t["shrink_holdout"] = ctx.shrink(zb[ctx.sel_ho], zc[ctx.sel_ho])
        ll_c = ctx.disc_ho.log_marginal(zc) + ctx.presence(ens, ctx.hold)
        ll_b = ctx.disc_ho.log_marginal(zb) + ctx.presence(ctx.base_ens, ctx.hold)
        t["holdout_log_ratio"] = float(ll_c - ll_b)
        t["holdout_worse"] = bool(ll_c < ll_b - ctx.holdout_margin)


def _ranked(ctx: PairContext, t: dict, best, d_log_e, prior_cost, close, sh) -> RankedPair:
    pair, f, pp = t["pair"], t["fit"], t["pp"]
    zw = ctx.lay_tr.whiten(f.z)
    sa, sb = pair.parts(f.s)
    sda, sdb = pair.parts(f.sd_s)
    ba, bb = tuple(f.at_bound[:pair.split]), tuple(f.at_bound[pair.split:])
    cal = ctx.overrides(f.y) if len(f.y) else {}
    members = [Member(pair.a, sa, sda, ba, sh[0], cal), Member(pair.b, sb, sdb, bb, sh[1], cal)]
    r = RankedPair(pair, t["stage"], np.array(f.s, float), np.array(f.sd_s, float), t["log_evidence"],
                   2.0 * (t["log_evidence"] - ctx.log_e_base), float(zw @ zw), members, -prior_cost, d_log_e, close,
                   best.candidate.name, y=np.array(f.y, float), log_likelihood=f.log_likelihood, log_occam=f.log_occam,
                   tau=f.tau, at_bound=f.at_bound, calibrated_values=cal, model=t["model"])
    r.ensembles = t.get("ensembles", {})
    r.n_runs = t.get("n_runs", 0)
    z0 = _z(ctx.lay_tr, ctx.base_pred_tr)[ctx.sel_tr]
    r.shrink_train = ctx.shrink(z0, _z(ctx.lay_tr, pp.values(t["model"], f.s, f.y))[ctx.sel_tr])
    r.shrink_holdout = t.get("shrink_holdout")
    r.holdout_worse = t.get("holdout_worse")
    r.holdout_log_ratio = t.get("holdout_log_ratio")
    if r.ensembles:
        r.rows_train = ctx.rows_of(ctx.train, r.ensembles, False)
        r.rows_holdout = ctx.rows_of(ctx.hold, r.ensembles, True) if ctx.hold else []
        zc = np.array([x.z_normal for x in decisive(ctx.floor_rows(r.ensembles))])
        r.gap_after = ST.gap_test(zc)
    return r


__all__ = ["MIN_CLOSE", "MIN_SHARE", "PAIR_PRIOR", "PAIR_SEEDS", "PairCandidate", "PairContext", "PairModel",
           "PairPredictor", "RankedPair", "accept", "closes", "effects_of", "forward_selection", "is_pair",
           "posterior_log_evidence", "shares"]
