"""The gap diagnosis when all there is are a few published numbers (the thesis: 3.49 Hz, 25 Hz, 41 Hz).

``calib diagnose --targets FILE`` (:func:`diagnose_targets`): the targets (a target file without
conditions: ``stick_slip_frequency``, ``mode_a_frequency``, ``mode_b_frequency``, ...) against the
rig model's own features (:class:`calib.models.rig.RigCalibrationModel`: stick modes A and B
tracked by MAC, the stick-slip frequency of the disc against the caliper from a driven run).

- **where**: each target's gap with its uncertainty: the target's own, the model's run-to-run
  spread of a time-domain feature (``replicates`` runs, preload perturbed as in :mod:`calib.gap.jobs`)
  and the model-form floor of :data:`calib.gap.compare.FLOORS`;
- **which**: every candidate fitted along its first direction (:mod:`calib.gap.candidates`) to the
  mode targets on a grid of ``s`` (the stick modes are deterministic and cheap), refined by a
  bounded scalar search; the time-domain targets checked at the optimum with replicate runs;
  ranked by ``2 ln B`` (Laplace, :func:`calib.gap.stats.laplace_log_evidence`);
- **what would separate them**: the fitted candidates that meet the numbers, simulated where the
  numbers say nothing: other brake pressures and speeds (f_ss, modes) and the shapes of modes A
  and B at the eight ODS accelerometers (MAC between the candidates' shapes, what an ODS shows).

With three numbers and one parameter per candidate the fit leaves two degrees of freedom: a
candidate "meets the numbers" when every target's |z| < 2; several usually do, and that is the finding.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from calib.gap import stats as ST
from calib.gap.candidates import select_candidates
from calib.gap.compare import floor
from calib.gap.inputs import load_baseline
from calib.inputs.rig_inputs import RigSelection
from core.errors import EvaluationFailure, InputError

MODE_FEATURES = ("mode_a_frequency", "mode_b_frequency")
TIME_FEATURES = ("stick_slip_frequency", "stick_slip_ratio", "peak_rod_force")
MODEL_FLOOR_NAMES = {"mode_a_frequency": "stick_mode_frequency", "mode_b_frequency": "stick_mode_frequency",
                     "stick_slip_frequency": "stick_slip_frequency", "stick_slip_ratio": "stick_slip_ratio",
                     "peak_rod_force": "peak_rod_force"}
MEET_Z = 2.0
PROBES = ((6e5, 4e-3), (10e5, 4e-3), (8e5, 2e-3), (8e5, 8e-3))


@dataclass
class TargetFit:
    """One candidate fitted to the targets: s, parameters, features, z per target, chi2, 2 ln B."""

    name: str
    category: str
    location: str
    s: float
    sd_s: float
    parameters: dict
    features: dict
    z: dict
    chi2: float
    evidence: float
    meets: bool
    note: str = ""
    units: dict = field(default_factory=dict)
    at_bound: tuple = ()
    fitted: tuple = ()          # the parameter paths the fit moves (the first direction's)

    def to_dict(self) -> dict:
        return {"effect": self.name, "category": self.category, "location": self.location, "s": self.s,
                "parameters": self.parameters, "units": self.units, "at_bound": list(self.at_bound),
                "features": self.features, "z": self.z, "chi2": self.chi2,
                "evidence": self.evidence, "meets_every_target": self.meets, "note": self.note}


def _bound_info(c, params: dict) -> tuple[dict, tuple]:
    """({path: SI unit}, (paths on a physical bound)) of a fitted candidate's parameters (relative 1e-6)."""
    units, hit = {}, []
    for p in c.effect.parameters():
        path = f"effect.{c.name}.{p.name}"
        units[path] = p.unit
        v = params.get(path)
        if v is None:
            continue
        span = max(abs(p.upper), abs(p.lower), 1e-300)
        if min(abs(v - p.lower), abs(v - p.upper)) <= 1e-6 * span and any(a.parameter == p.name
                                                                         for a in c.directions[0]):
            hit.append(path)
    return units, tuple(hit)


@dataclass
class TargetDiagnosis:
    """What :func:`diagnose_targets` found (module docstring); :meth:`to_dict` is the JSON document."""

    verdict: str
    targets: list
    baseline: dict
    ranking: list
    separating: list = field(default_factory=list)
    shapes: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "targets": self.targets, "baseline": self.baseline,
                "ranking": [r.to_dict() for r in self.ranking], "separating_measurements": self.separating,
                "mode_shape_mac": self.shapes, "notes": self.notes}


def _model(spec, friction, effects=()):
    from calib.models.rig import RigCalibrationModel

    return RigCalibrationModel.from_spec(spec, effects=effects, time_domain=True, friction=friction, duration=4.0,
                                         transient=1.0)


def _modes(base_model, spec, effect):
    """{mode_a_frequency, mode_b_frequency} of ``spec`` with ``effect``, labelled against the baseline's modes
    (never on a mode local to a body the effect adds; EvaluationFailure when a label is lost or ambiguous),
    and the labelled shapes."""
    from model.rig.compile import compile_rig
    from model.rig.modes import modes

    m = compile_rig(spec, effects=() if effect is None else (effect,))
    r = modes(m, "stick", reference=base_model.reference, min_mac=base_model.mac_threshold)
    out, shapes = {}, {}
    for label, key in (("A", "mode_a_frequency"), ("B", "mode_b_frequency")):
        mode = r.unambiguous(label)
        out[key], shapes[label] = mode.frequency_hz, mode.shape
    return out, shapes


def _time(spec, friction, effect, replicates, pressure=None, speed=None):
    """Mean and spread of the time-domain features over ``replicates`` runs (preload perturbed)."""
    return _time_effects(spec, friction, () if effect is None else (effect,), replicates, pressure, speed)


def diagnose_targets(target_file, *, selection: RigSelection = RigSelection(), friction: str = "switch",
                     candidates=None, use=None, replicates: int = 3, progress: bool = True) -> TargetDiagnosis:
    """The gap between published target numbers and the baseline model of ``selection`` (a
    :class:`calib.inputs.rig_inputs.RigSelection`) (module docstring)."""
    from tqdm import tqdm

    from calib.problem.targets import bind_targets, load_targets

    baseline = load_baseline(selection, friction)
    ts = load_targets(target_file)
    base_model = _model(baseline.spec, friction)
    bound = bind_targets(ts, base_model.features, use)
    if bound.at_condition():
        raise InputError("--targets", "must hold targets without a condition (those measured on datasets are "
                         "diagnosed from the datasets)", [r.key for r in bound.at_condition()[:3]],
                         "give the datasets instead, or a file of published numbers")
    unknown = [f for f in bound.features if f not in MODE_FEATURES + TIME_FEATURES]
    if unknown:
        raise InputError("--targets", f"features must be among {MODE_FEATURES + TIME_FEATURES}", unknown,
                         "use a target file of mode and stick-slip numbers (e.g. targets/rig_4mms_8bar.toml)")
    targets = {f: (y, s) for f, y, s in zip(bound.features, bound.values, bound.sigmas)}
    cands = select_candidates(baseline.spec, candidates)
    modes0, shapes0 = _modes(base_model, baseline.spec, None)
    time0, spread0 = _time(baseline.spec, friction, None, replicates)

    def sigma(f, value):
        s_ens = spread0.get(f, 0.0) if f in TIME_FEATURES else 0.0
        return math.sqrt(targets[f][1] ** 2 + np.nan_to_num(s_ens) ** 2 + floor(MODEL_FLOOR_NAMES[f], value) ** 2)

    def zs(feats):
        return {f: (targets[f][0] - feats[f]) / sigma(f, feats[f]) for f in targets if f in feats}

    base_feats = {**modes0, **time0}
    z0 = zs(base_feats)
    chi2_0 = float(sum(v * v for v in z0.values()))
    rows = [{"feature": f, "target": targets[f][0], "model": base_feats.get(f), "uncertainty": sigma(f, base_feats[f]),
             "z": z0.get(f), "significant": abs(z0.get(f, 0)) > ST.z_critical(len(targets))}
            for f in targets if f in base_feats]
    mode_targets = [f for f in targets if f in MODE_FEATURES]
    fits = []
    bar = tqdm(cands, desc="fitting candidates to the numbers", disable=not progress)
    for c in bar:
        axis0 = c.directions[0][0]
        lo, hi = c.s_bounds()[0]
        lo, hi = max(lo, -12.0), min(hi, 200.0)

        def mode_chi2(s):
            try:
                f, _ = _modes(base_model, baseline.spec, c.at(np.r_[s, np.zeros(c.n_directions - 1)]))
            except EvaluationFailure:
                return 1e6
            return sum(((targets[k][0] - f[k]) / sigma(k, f[k])) ** 2 for k in mode_targets)

        grid = np.geomspace(0.05, hi, 16) if c.one_sided(0) else np.linspace(lo, hi, 17)
        vals = [mode_chi2(s) for s in grid]
        i = int(np.argmin(vals))
        a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
        res = optimize.minimize_scalar(mode_chi2, bounds=(a, b), method="bounded", options={"xatol": 1e-3})
        s = float(res.x) if res.fun <= vals[i] else float(grid[i])
        h = 1e-3 * max(abs(s), 1.0)
        curv = (mode_chi2(s + h) - 2 * mode_chi2(s) + mode_chi2(s - h)) / h ** 2 if s - h > lo else float("nan")
        sd_s = math.sqrt(2.0 / curv) if np.isfinite(curv) and curv > 0 else float("inf")
        eff = c.at(np.r_[s, np.zeros(c.n_directions - 1)])
        try:
            f_modes, _ = _modes(base_model, baseline.spec, eff)
        except EvaluationFailure as exc:
            fits.append(TargetFit(c.name, c.category, c.location, s, sd_s, c.parameters_at(np.r_[s, np.zeros(
                c.n_directions - 1)]), {}, {}, float("inf"), -float("inf"), False, exc.reason))
            continue
        f_time, _ = _time(baseline.spec, friction, eff, replicates)
        feats = {**f_modes, **f_time}
        z = zs(feats)
        chi2 = float(sum(v * v for v in z.values()))
        sd_x = abs(axis0.dx_ds(s)) * sd_s
        ev = ST.laplace_log_evidence(chi2_0, chi2, np.array([sd_x]), np.array([axis0.internal_range()]))
        params = c.parameters_at(np.r_[s, np.zeros(c.n_directions - 1)])
        units, hit = _bound_info(c, params)
        fits.append(TargetFit(c.name, c.category, c.location, s, sd_s, params, feats, z, chi2, ev,
                              bool(z and all(abs(v) < MEET_Z for v in z.values())), units=units, at_bound=hit,
                              fitted=tuple(f"effect.{c.name}.{a.parameter}" for a in c.directions[0])))
    fits.sort(key=lambda r: -r.evidence)
    meeting = [r for r in fits if r.meets]
    notes = []
    gap = any(r["significant"] for r in rows)
    if not gap:
        verdict = "no_significant_gap"
    elif len(meeting) == 1:
        verdict = "effect"
    elif meeting:
        verdict = "ambiguous"
        notes.append(f"{len(meeting)} candidates meet every target (|z| < {MEET_Z:g}): "
                     + ", ".join(f"{r.name} ({r.category})" for r in meeting))
    else:
        verdict = "unexplained"
    shapes, separating = {}, []
    if len(meeting) >= 2:
        shapes, separating = _separate(base_model, baseline, friction, meeting[:4], cands, replicates, progress)
    elif gap and not meeting:   # none meets: what would tell the closest apart is still what to measure next
        close = [r for r in fits if np.isfinite(r.chi2)][:3]
        if len(close) >= 2:
            notes.append("no two candidates meet every target: the separating measurements are those of the "
                         "closest three (" + ", ".join(r.name for r in close) + ")")
            shapes, separating = _separate(base_model, baseline, friction, close, cands, replicates, progress)
    return TargetDiagnosis(verdict, rows, baseline.describe(), fits, separating, shapes, notes)


def _separate(base_model, baseline, friction, fits, cands, replicates, progress):
    """MAC of modes A/B between the meeting candidates, and their features at other conditions."""
    from model.rig.modes import mac
    from tqdm import tqdm

    by_name = {c.name: c for c in cands}
    effects = {r.name: by_name[r.name].at(np.r_[r.s, np.zeros(by_name[r.name].n_directions - 1)]) for r in fits}
    shapes = {n: _modes(base_model, baseline.spec, e)[1] for n, e in effects.items()}
    sensors = [i for i, ch in enumerate(f"{s}.{a}" for s in baseline.spec.sensors for a in "xyz")
               if ch.split(".")[0] in ("a1", "a2", "a3", "a4", "a5", "a6", "a7", "a8")]
    mac_table = {}
    names = list(effects)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            mac_table[f"{a} vs {b}"] = {k: mac(shapes[a][k][sensors], shapes[b][k][sensors]) for k in ("A", "B")}
    out = []
    probe_vals = {}
    for n in tqdm(names, desc="the fitted candidates at other conditions", disable=not progress):
        for p, v in PROBES:
            mean, sd = _time(baseline.spec, friction, effects[n], max(replicates - 1, 2), p, v)
            probe_vals[(n, p, v)] = (mean, sd)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            for p, v in PROBES:
                ma, sa = probe_vals[(a, p, v)]
                mb, sb = probe_vals[(b, p, v)]
                for k in ma:
                    if k not in mb or k not in MODEL_FLOOR_NAMES:   # a feature without a floor is not compared
                        continue
                    s = math.sqrt(np.nan_to_num(sa.get(k, 0)) ** 2 + np.nan_to_num(sb.get(k, 0)) ** 2
                                  + floor(MODEL_FLOOR_NAMES[k], ma[k]) ** 2) or 1.0
                    out.append({"candidates": [a, b], "condition": f"{p / 1e5:g} bar, {v * 1e3:g} mm/s", "feature": k,
                                a: ma[k], b: mb[k], "difference_sigma": abs(ma[k] - mb[k]) / s})
    out.sort(key=lambda d: -d["difference_sigma"])
    return mac_table, out[:12]


def targets_text(d: TargetDiagnosis) -> str:
    """Plain-text summary of a targets-only diagnosis."""
    lines = [f"verdict: {d.verdict}",
             f"baseline: {d.baseline['rig']} ({d.baseline['parameters']}, friction {d.baseline['friction']})",
             "where:"]
    for r in d.targets:
        lines.append(f"  {r['feature']:22s} target {r['target']:.4g}  model {r['model']:.4g}  +- {r['uncertainty']:.3g}"
                     f"  z {r['z']:+.1f}" + ("  (significant)" if r["significant"] else ""))
    from calib.present.display import display_units

    du = display_units()
    lines.append("which (2 ln B; * meets every target within 2 sigma; AT BOUND: the fit ended on a physical bound, "
                 "the candidate needs more than the library allows):")
    for r in d.ranking[:12]:
        feats = ", ".join(f"{k.split('_')[0] if k.startswith('stick') else k.split('_')[1]} {v:.4g} Hz"
                          for k, v in r.features.items() if k in r.z)
        moved = [k for k in r.parameters if k in r.fitted] or list(r.parameters)
        params = ", ".join(f"{k.rsplit('.', 1)[-1]} {du.text(r.parameters[k], r.units.get(k, ''), 4)}"
                           + (" AT BOUND" if k in r.at_bound else "") for k in moved)
        lines.append(f"  {'*' if r.meets else ' '} {r.evidence:8.1f}  {r.name:22s} {params:44s} {feats}")
    if d.shapes:
        lines.append("mode-shape MAC between the candidates compared (A, B; ODS accelerometers a1..a8):")
        lines += [f"  {k}: A {v['A']:.3f}, B {v['B']:.3f}" for k, v in d.shapes.items()]
    if d.separating:
        lines.append("where they differ most (other conditions):")
        lines += [f"  {s['candidates'][0]} vs {s['candidates'][1]} at {s['condition']}: {s['feature']} "
                  f"{s[s['candidates'][0]]:.4g} vs {s[s['candidates'][1]]:.4g} ({s['difference_sigma']:.1f} sigma)"
                  for s in d.separating[:6]]
    lines += [f"note: {n}" for n in d.notes]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- two effects, shape labels (issue 17 item 5)
LABEL_BAND_HZ = (10.0, 150.0)   # the band of the rig's A/B labels (model.rig.modes.modes)
LABEL_MIN, LABEL_MARGIN = 0.5, 0.1   # a label needs a share >= 0.5, a rival within 0.1 makes it ambiguous (docs/mode_labels.md)
AMBIGUOUS_PENALTY = 100.0        # chi-square added per ambiguous label in the pair search (fit_target_pairs)
PAIR_POOL = ("mass@disc", "mass@caliper", "mass@knuckle.hub", "stiffness@lca", "stiffness@knuckle", "foundation",
             "mount@JOINT_14")   # the closest singles of docs/gap_thesis_case.md, the foundation and a console mount


def shape_labels(spec, effects=()) -> dict:
    """{"A": (frequency Hz, translation share, ambiguous?, shape), "B": (frequency, rotation share, ...)} of
    the stuck rig with ``effects``, labelled by the thesis's description of the ODS alone (mode A
    translational, mode B rotational: the corner sensors' in-plane translation / rotation shares,
    :func:`model.rig.modes._planar_fit`), no MAC against any reference: A is the mode in
    :data:`LABEL_BAND_HZ` with the largest translation share (>= 0.5), B the other with the largest
    rotation share; a rival within 0.1 makes the label ambiguous. Modes from
    :func:`calib.gap.modal.stick_eigenmodes` (the truncated basis, 4e-5 of the full eigenvalues)."""
    from calib.gap.modal import stick_eigenmodes
    from model.rig.compile import compile_rig
    from model.rig.modes import _planar_fit

    m = compile_rig(spec, effects=tuple(effects))
    ev = stick_eigenmodes(m, np.eye(len(m.sensor_channels)))
    points = {s.name: np.array(s.at) for s in m.spec.sensors.values()}
    scores = []
    for f, y in zip(ev.frequency, ev.sensor_shape):
        if LABEL_BAND_HZ[0] <= f <= LABEL_BAND_HZ[1]:
            tr, rot, _ = _planar_fit(y, m.sensor_channels, points)
            scores.append((float(f), tr, rot, y))
    out = {}
    for label, k in (("A", 1), ("B", 2)):
        pool = sorted((s for s in scores if all(s[0] != v[0] for v in out.values())), key=lambda s: -s[k])
        if not pool or pool[0][k] < LABEL_MIN:
            continue
        amb = len(pool) > 1 and pool[1][k] > pool[0][k] - LABEL_MARGIN
        out[label] = (pool[0][0], pool[0][k], bool(amb), pool[0][3])
    return out


@dataclass
class PairTargetFit:
    """A pair of candidates fitted to the mode targets with shape labels (:func:`fit_target_pairs`)."""

    names: tuple
    categories: tuple
    s: tuple
    parameters: dict
    features: dict
    z: dict
    chi2: float
    at_bound: tuple
    ambiguous: tuple
    meets: bool
    note: str = ""

    def to_dict(self) -> dict:
        return {"effects": list(self.names), "categories": list(self.categories), "s": list(self.s),
                "parameters": self.parameters, "features": self.features, "z": self.z, "chi2": self.chi2,
                "at_bound": list(self.at_bound), "ambiguous_labels": list(self.ambiguous),
                "meets_every_target": self.meets, "note": self.note}


def fit_target_pairs(target_file, *, bushings: str = "thesis-calibrated", names=PAIR_POOL, friction: str = "switch",
                     replicates: int = 3, progress: bool = True) -> tuple[dict, list]:
    """Every pair of different categories among ``names`` fitted jointly (first direction of each) to the
    mode targets of ``target_file`` with :func:`shape_labels` (a 5 x 5 grid over both physical ranges,
    then Nelder-Mead in the grid coordinates), f_ss checked at the optimum with ``replicates`` driven
    runs. Returns ({"baseline": features}, [PairTargetFit] best first). A pair meets the numbers when
    every target's |z| < :data:`MEET_Z` with both labels unambiguous; its amounts are physically
    possible when neither is on its bound."""
    import itertools

    from tqdm import tqdm

    from calib.problem.targets import load_targets
    from model.rig.spec.load import load_rig

    spec = load_rig("thesis", bushings)
    ts = load_targets(target_file)
    targets = {t["feature"]: (t["value"], t["sigma"]) for t in _target_rows(ts)}
    cands = {c.name: c for c in select_candidates(spec, list(names))}
    time0, spread0 = _time(spec, friction, None, replicates)

    def sigma(f, value):
        s_ens = spread0.get(f, 0.0) if f in TIME_FEATURES else 0.0
        return math.sqrt(targets[f][1] ** 2 + np.nan_to_num(s_ens) ** 2 + floor(MODEL_FLOOR_NAMES[f], value) ** 2)

    def mode_feats(effects):
        lab = shape_labels(spec, effects)
        feats = {k: lab[L][0] for L, k in (("A", "mode_a_frequency"), ("B", "mode_b_frequency")) if L in lab}
        return feats, tuple(L for L in ("A", "B") if L in lab and lab[L][2]), lab

    base_feats = {**mode_feats(())[0], **time0}
    combos = [(a, b) for a, b in itertools.combinations(names, 2) if cands[a].category != cands[b].category]
    out = []
    for a, b in tqdm(combos, desc="pairs fitted to the numbers", disable=not progress):
        ca, cb = cands[a], cands[b]
        bounds = []
        for c in (ca, cb):
            lo, hi = c.s_bounds()[0]
            bounds.append((math.log(max(lo, 1e-3, hi * 1e-4)), math.log(hi), True) if c.one_sided(0) else (lo, hi, False))

        def s_of(u):
            return [math.exp(x) if bd[2] else x for x, bd in zip(u, bounds)]

        def effects_at(u):
            s = s_of(u)
            return tuple(e for e in (ca.at(np.r_[s[0], np.zeros(ca.n_directions - 1)]),
                                     cb.at(np.r_[s[1], np.zeros(cb.n_directions - 1)])) if e is not None)

        def chi2(u):
            u = [min(max(x, bd[0]), bd[1]) for x, bd in zip(u, bounds)]
            try:
                feats, amb, _ = mode_feats(effects_at(u))
            except (EvaluationFailure, ArithmeticError, ValueError, np.linalg.LinAlgError):
                return 1e6
            if len(feats) < 2:
                return 1e6
            # an ambiguous label is no fit (a calibration refuses it, docs/mode_labels.md): the search
            # looks for the unambiguous points, an ambiguous one only wins where there is none
            return sum(((targets[k][0] - feats[k]) / sigma(k, feats[k])) ** 2 for k in feats if k in targets) \
                + AMBIGUOUS_PENALTY * len(amb)

        grid = [np.linspace(bd[0], bd[1], 5) for bd in bounds]
        pts = [(u0, u1) for u0 in grid[0] for u1 in grid[1]]
        vals = [chi2(p) for p in pts]
        u = np.array(pts[int(np.argmin(vals))])
        res = optimize.minimize(chi2, u, method="Nelder-Mead",
                                options={"xatol": 1e-3, "fatol": 1e-3, "maxfev": 50,
                                         "initial_simplex": [u, u + [0.3 * (bounds[0][1] - bounds[0][0]) / 5, 0],
                                                             u + [0, 0.3 * (bounds[1][1] - bounds[1][0]) / 5]]})
        u = np.array([min(max(x, bd[0]), bd[1]) for x, bd in zip(res.x if res.fun <= min(vals) else u, bounds)])
        effs = effects_at(u)
        try:
            feats, amb, _ = mode_feats(effs)
        except (EvaluationFailure, ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            out.append(PairTargetFit((a, b), (ca.category, cb.category), tuple(s_of(u)), {}, {}, {}, math.inf, (), (),
                                     False, f"{type(exc).__name__}: {exc}"))
            continue
        s = s_of(u)
        hit = tuple(n for n, x, bd in zip((a, b), u, bounds) if min(x - bd[0], bd[1] - x) < 1e-3 * (bd[1] - bd[0]))
        params = {**ca.parameters_at(np.r_[s[0], np.zeros(ca.n_directions - 1)]),
                  **cb.parameters_at(np.r_[s[1], np.zeros(cb.n_directions - 1)])}
        c2m = sum(((targets[k][0] - feats[k]) / sigma(k, feats[k])) ** 2 for k in feats if k in targets)
        note = ""
        if "stick_slip_frequency" in targets and c2m < 4 * MEET_Z ** 2:      # f_ss only where the modes come close
            ft, _ = _time_effects(spec, friction, effs, replicates)
            feats.update(ft)
        z = {k: (targets[k][0] - feats[k]) / sigma(k, feats[k]) for k in targets if k in feats}
        meets = bool(len(z) == len(targets) and all(abs(v) < MEET_Z for v in z.values()) and not amb)
        out.append(PairTargetFit((a, b), (ca.category, cb.category), tuple(s), params, feats, z,
                                 float(sum(v * v for v in z.values())), hit, amb, meets, note))
    out.sort(key=lambda r: (not r.meets, bool(r.at_bound), r.chi2))
    return {"baseline": base_feats, "targets": targets}, out


def _target_rows(ts) -> list:
    """[{feature, value, sigma}] of a target set's mode and time targets (SI)."""
    from core.units import to_si

    rows = []
    for t in ts.targets:
        if t.feature in MODE_FEATURES + ("stick_slip_frequency",):
            rows.append({"feature": t.feature, "value": to_si(t.value, "Hz", element=f"target {t.name}", source=t.location),
                         "sigma": to_si(t.uncertainty, "Hz", element=f"target {t.name}", source=t.location)})
    return rows


def _time_effects(spec, friction, effects, replicates, pressure=None, speed=None):
    """Mean and spread of the time-domain features of the rig with ``effects`` over ``replicates`` runs
    (preload perturbed); runs that fail are left out, ({}, {}) when all do."""
    from calib.data.rig_sim import operating_overrides
    from calib.gap.jobs import PERTURBATION
    from calib.models.rig_time import time_domain_features
    from model.rig.compile import compile_rig

    vals = []
    for r in range(replicates):
        ov = {"wire.preload": spec.wire.preload * (1 + PERTURBATION * r)}
        if pressure is not None:
            ov.update(operating_overrides(spec, pressure, speed))
        try:
            vals.append(time_domain_features(compile_rig(spec, ov, effects=tuple(effects)), 4.0, 1.0, friction))
        except EvaluationFailure:
            continue
    if not vals:
        return {}, {}
    keys = vals[0].keys()
    return ({k: float(np.mean([v[k] for v in vals])) for k in keys},
            {k: float(np.std([v[k] for v in vals], ddof=1)) if len(vals) > 1 else float("nan") for k in keys})
