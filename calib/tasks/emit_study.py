"""From a diagnosis to the study that recalibrates with what it found (``calib diagnose --emit-study``).

:func:`emit_study` reads a diagnosis only through its JSON-ready record (``Diagnosis.to_dict()``:
``verdict``, ``winner``, ``ambiguous_with``, ``category_posterior``, ``log_evidence``, ``ranking[]``
with ``effect``, ``category``, ``parameters``, ``intervals_95``, ``calibrated_shifts``, ``evidence``,
``stage``, ``shrink_train``, ``holdout_worse``; ``baseline`` with ``rig``, ``bushings``, ``friction``,
``overrides``, ``calibrated``; ``conditions[]`` with ``dataset`` and ``holdout``) and writes a study
file (:mod:`calib.study.spec` format, units beside every number) that

1. adds the effect(s) to the rig (``[[effect]]`` tables; a ranking entry that lists ``members`` -- a
   pair of effects -- adds each member): the diagnosis' winner (when the verdict names categories the
   data cannot separate, ``ambiguous_with``, the winner only, and the file names the others with the
   category posterior), or, when the verdict is ``unexplained``, its best fitted candidate if that one
   still has strong evidence against the baseline (2 ln B >= :data:`EVIDENCE_STRONG`) or, run at its
   optimum, closes at least :data:`MIN_SHRINK` of the training gap, and does not make the held-out
   conditions worse (it explains much of the gap, not all of it; the file says so). None otherwise (a
   study of the bushings alone);
2. frees the effect parameters the diagnosis fitted (those whose 95 % interval has a width) within
   their physical bounds, starting at the fitted amount;
3. frees the bushing stiffnesses the data identify at the diagnosed point (:func:`identifiability`):
   the SVD of the whitened Jacobian [effect | bushings] of the study's own targets, each column
   scaled by its prior width (a bushing: :data:`BUSHING_PRIOR`, a bushing's spread; an effect
   parameter: its physical range, uniform); a parameter whose posterior sd is below
   :data:`IDENTIFIED` of its prior sd is freed. The file's comments give every candidate's ratio;
4. keeps every other value of the calibration the diagnosis started from (``[model] values``) where
   the diagnosis left it: the calibrated parameters the diagnosis fitted jointly with the chosen
   candidate (its ``calibrated_shifts``, the same regularized shifts every stage of
   :func:`calib.gap.diagnose.diagnose` fits; the calibration's own values without a candidate), except the bushing stiffnesses the data do not identify: those go back to the rig file's bushing
   set (the prior: where the data cannot tell, a calibration's value is the error it absorbed);
5. targets the training datasets' features (``calib data targets``, written beside the study as
   ``<study>_targets.toml``): every feature is in the file, the study fits the stick modes' frequencies
   (:data:`FITTED_FEATURES`; derivatives from the stuck rig's eigenvalues, so one evaluation per step)
   and, for effects that act through the contact and the loads (:data:`CYCLE_CATEGORIES`), the cycle
   features too, except a measured mode the model (with the effects, at the study's start) has no
   simulated mode for (:func:`calib.problem.preflight.unmatched_targets`: it would fail every
   evaluation; the file names each one left out and why). The held-out datasets stay out (they check
   the recalibration).

Running the study (``calib study run FILE``) is the recalibration.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from core.errors import InputError
from core.tomlsource import toml_string

from calib.gap.inputs import CALIBRATED_PRIOR

BUSHING_PRIOR = CALIBRATED_PRIOR   # prior sd of ln k of a bushing (a bushing's spread), as the diagnosis' fits
IDENTIFIED = 0.5                   # posterior / prior sd below which the data identify a parameter
# when the verdict is unexplained, the best fitted candidate is taken if it has strong evidence (2 ln B,
# Kass & Raftery) or closes at least half the training gap (the diagnosis' own MIN_SHRINK)
EVIDENCE_STRONG = 6.0
MIN_SHRINK = 0.5
BUSHING_BOUNDS = (0.3, 3.0)        # x the bushing set's value: the bounds of the shipped rig studies
FITTED_FEATURES = ("stick_mode_frequency",)
CYCLE_FEATURES = ("stick_slip_frequency", "peak_rod_force", "trough_rod_force")
# effects that act through the contact and the loads: the stick modes hardly see them (pressure
# calibration 4e-5, friction levels 0 on the stick state, docs/effects.md), the cycle features do
CYCLE_CATEGORIES = ("friction_law", "pressure_calibration", "pressure_distribution", "wire_damping")
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Identifiability:
    """paths (n,) the columns; ratio (n,) posterior / prior sd; prior_sd (n,) internal units;
    singular_values of the prior-scaled whitened Jacobian; methods: how its rows were obtained."""

    paths: tuple
    ratio: np.ndarray
    prior_sd: np.ndarray
    singular_values: np.ndarray
    methods: dict = field(default_factory=dict)

    def identified(self, threshold: float = IDENTIFIED) -> tuple:
        return tuple(p for p, r in zip(self.paths, self.ratio) if r < threshold)

    def to_dict(self) -> dict:
        return {"parameters": list(self.paths), "posterior_over_prior_sd": self.ratio.tolist(),
                "prior_sd_internal": self.prior_sd.tolist(), "singular_values": self.singular_values.tolist(),
                "threshold": IDENTIFIED}


@dataclass(frozen=True)
class EmittedStudy:
    """What :func:`emit_study` wrote: the study and target files, the effects added (their
    ``describe()``), why (``source``), the freed parameters and the identifiability they were chosen by."""

    path: str
    targets_path: str
    name: str
    effects: tuple
    source: str
    freed: tuple
    reverted: tuple
    kept: dict
    identifiability: Identifiability | None
    use: tuple
    left_out: dict = field(default_factory=dict)   # {target name: why}: measured modes the model cannot be compared with

    def to_dict(self) -> dict:
        return {"study_file": self.path, "targets_file": self.targets_path, "study_name": self.name,
                "effects": list(self.effects), "effects_from": self.source, "freed": list(self.freed),
                "reverted_to_bushing_set": list(self.reverted), "kept_values_si": self.kept,
                "fitted_targets": list(self.use), "left_out_targets": dict(self.left_out),
                "identifiability": None if self.identifiability is None else self.identifiability.to_dict()}


# ----------------------------------------------------------------------------- from the record
def members(entry: dict) -> list:
    """The single effects of a ranking entry: itself, or its ``members`` (a pair fitted jointly)."""
    return list(entry.get("members") or [entry])


def _posterior_text(doc: dict) -> str:
    post = doc.get("category_posterior") or {}
    top = sorted(post.items(), key=lambda kv: -(kv[1] or 0.0))[:4]
    return ", ".join(f"{k} {v:.2f}" for k, v in top if v is not None)


def chosen_entry(doc: dict) -> tuple[dict | None, str]:
    """(ranking entry to add, why) from a diagnosis record (module docstring, item 1)."""
    post = _posterior_text(doc)
    if doc.get("winner"):
        w = doc["winner"]
        why = f"the diagnosis' winner ({w['effect']}, 2 ln B = {w['evidence']:.1f})"
        others = [a for a in doc.get("ambiguous_with") or [] if a != w["effect"]]
        if others:
            why += (f"; the data cannot separate it from {', '.join(others)} (category posterior {post}): the "
                    f"winner only, the diagnosis' separating measurements decide")
        return w, why
    if doc.get("verdict") == "unexplained":
        fitted = [r for r in doc.get("ranking", []) if r.get("stage") not in ("not_reached", None)
                  and not r.get("holdout_worse")]
        if fitted:
            r = fitted[0]       # the ranking is ordered by evidence
            shrink = r.get("shrink_train")
            strong = (r.get("evidence") if r.get("evidence") is not None else -math.inf) >= EVIDENCE_STRONG
            if strong or (r.get("stage") == "confirmed" and (shrink or 0.0) >= MIN_SHRINK):
                said = "" if shrink is None else f", closes {shrink:.0%} of the gap"
                m0 = (doc.get("log_evidence") or {}).get("catch_all")
                vs_m0 = "" if m0 is None or r.get("log_evidence") is None else \
                    f", {2.0 * (r['log_evidence'] - m0):+.1f} against the catch-all"
                return r, (f"the best fitted candidate ({r['effect']}, {r.get('stage')}, 2 ln B = {r['evidence']:.1f}"
                           f"{vs_m0}{said}), NOT accepted by the diagnosis (verdict unexplained: it leaves part of "
                           f"the gap; category posterior {post})")
        return None, ("no fitted candidate with strong evidence or closing half the gap (verdict unexplained): "
                      "the bushings alone")
    return None, f"verdict {doc.get('verdict')}: no effect to add, the identifiable bushings alone"


def calibrated_values(doc: dict, entry: dict | None) -> dict:
    """{path: SI} the calibration's values where the diagnosis left them: the chosen candidate's
    ``calibrated_shifts`` (fitted jointly with it, regularized toward the calibration) over the
    baseline's ``overrides``."""
    out = {p: float(v) for p, v in (doc["baseline"].get("overrides") or {}).items()}
    for m in (members(entry) if entry else []):
        out.update({p: float(v) for p, v in (m.get("calibrated_shifts") or {}).items()})
    return out


def effect_of(entry: dict, spec):
    """(effect at the fitted values, fitted parameter paths) of one single-effect ranking entry, rebuilt
    from the rig's candidate library by name (:func:`model.rig.effects.candidates.candidate_effects`)."""
    from model.rig.effects.candidates import candidate_effects

    pool = {e.name: e for e in candidate_effects(spec)}
    name = entry["effect"]
    if name not in pool:
        raise InputError(f"effect '{name}'", "must be a candidate of the rig to be written into a study",
                         name, f"choose from {sorted(pool)}")
    e = pool[name]
    prefix = f"effect.{name}."
    for path, v in entry.get("parameters", {}).items():
        if path.startswith(prefix):
            e = e.with_parameter(path[len(prefix):], float(v))
    intervals = entry.get("intervals_95") or {}
    fitted = [p for p, (lo, hi) in intervals.items() if hi is not None and lo is not None and hi > lo]
    if not intervals:
        fitted = [f"{prefix}{p}" for p in e.parameter_fields]
    return e, tuple(fitted)


# ----------------------------------------------------------------------------- the TOML text
def _quantity(value: float, unit: str, display) -> str:
    shown = display.unit(unit) if unit else ""
    v = display.value(value, unit) if unit else value
    return toml_string(f"{v:.10g} {shown}") if shown else f"{v:.10g}"


def effect_table(effect, display) -> list[str]:
    """``[[effect]]`` lines of ``effect`` (:mod:`calib.common.effect_specs` fields, units beside every number)."""
    lines = ["[[effect]]", f"kind = {toml_string(effect.kind)}", f"name = {toml_string(effect.name)}"]
    for f in dataclasses.fields(effect):
        if f.name == "name":
            continue
        v = getattr(effect, f.name)
        if v is None:
            continue
        if f.name in effect.parameter_fields:
            lines.append(f"{f.name} = {_quantity(float(v), effect.parameter_spec(f.name).unit, display)}")
        elif isinstance(v, str):
            lines.append(f"{f.name} = {toml_string(v)}")
        elif isinstance(v, tuple) and len(v) == 3 and all(isinstance(x, (int, float)) for x in v):
            lines.append(f"{f.name} = {toml_string('(' + ', '.join(f'{1e3 * x:.6g}' for x in v) + ') mm')}")
        else:
            raise InputError(f"effect '{effect.name}' ({effect.kind})", "must have fields a study file can hold "
                             "(numbers with units, names, points)", f.name, "add it to the study by hand")
    return lines


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_\-]+", "_", text).strip("_")


# ----------------------------------------------------------------------------- identifiability
def identifiability(problem, prior_sd: dict) -> Identifiability:
    """Posterior / prior sd of every free parameter of ``problem`` at its nominal (module docstring,
    item 3): ``A = J P`` (J: the whitened target rows, P: diag of ``prior_sd`` {path: sd, internal
    units}), ``A = U S V^T``, posterior covariance ``P V diag(1 / (s^2 + 1)) V^T P``, so the ratio of
    parameter j is ``sqrt(sum_k V_jk^2 / (s_k^2 + 1))`` (s_k = 0 beyond the rank)."""
    from calib.problem.objective import evaluate_point, residual_jacobian

    space = problem.space
    x = space.as_vector(space.nominal())
    ev = evaluate_point(problem, x)
    if not ev.ok:
        from core.errors import EvaluationFailure

        raise EvaluationFailure(f"the diagnosed point cannot be evaluated: {ev.failure}")
    jac = residual_jacobian(problem, x, ev, fd_step=1e-2)
    J = jac.matrix[:len(problem.targets.names)]
    P = np.array([prior_sd[p] for p in space.paths])
    A = J * P[None, :]
    _, s, Vt = np.linalg.svd(A, full_matrices=True)
    s_full = np.zeros(Vt.shape[0])
    s_full[:s.size] = s
    ratio = np.sqrt(np.sum(Vt.T ** 2 / (s_full[None, :] ** 2 + 1.0), axis=1))
    return Identifiability(tuple(space.paths), ratio, P, s, jac.methods)


# ----------------------------------------------------------------------------- the study
def bushing_paths(spec) -> tuple:
    """The translational bushing stiffnesses of the rig (the rotational ones and the dampings move the
    modes by < 0.1 % over 0.3 .. 3 x, studies/rig_4mms_8bar.toml)."""
    return tuple(f"bushing.{b}.k.{a}" for b in spec.bushings for a in AXES)


def _ties_of(parameters: str | None, storage: str | None) -> dict:
    """The ``[ties]`` of the study a stored calibration came from ({} for a file or none)."""
    if not parameters:
        return {}
    from calib.study.parameter_sets import is_file_reference

    if is_file_reference(parameters):
        return {}
    from calib.study.stored import stored_optimum

    return dict(stored_optimum(parameters, storage).spec.problem.space.ties)


def _rig_name(path) -> str:
    """The packaged rig's name where ``path`` is it (the study then reads on any checkout), else the path."""
    from calib.common.baseline import BASELINE
    from model.rig.spec.load import resolve_rig

    return BASELINE.rig if Path(resolve_rig(BASELINE.rig)).resolve() == Path(path).resolve() else str(path)


def _study_text(*, name, description, storage, bushings, rig, friction, values, effects, targets_file, use,
                parameters, ties, header, display, catalog) -> str:
    lines = [f"# {h}".rstrip() for h in header] + [""]
    lines += ["[study]", f"name = {toml_string(name)}", f"description = {toml_string(description)}", "seed = 1"]
    if storage:
        lines.append(f"storage = {toml_string(storage)}")
    lines += ["", "[model]", 'name = "rig"', f"parameter_set = {toml_string(bushings)}",
              "options = { " + ", ".join([f"rig = {toml_string(rig)}", "dataset_features = true",
                                          f"friction = {toml_string(friction)}"]) + " }"]
    if values:
        lines.append("[model.values]   # the calibration where the diagnosis left it (fitted with the effect), "
                     "kept where not freed")
        for path, v in values.items():
            lines.append(f"{toml_string(path)} = {_quantity(v, catalog[path], display)}")
    for e in effects:
        lines += [""] + effect_table(e, display)
    lines += ["", "[targets]", f"file = {toml_string(targets_file)}", "use = ["]
    lines += [f"  {toml_string(u)}," for u in use] + ["]"]
    for p in parameters:
        lines += [""] + [f"# {c}" for c in p["comment"]] + ["[[parameters]]", f"path = {toml_string(p['path'])}",
                                                             f"bounds = [{p['lo']}, {p['hi']}]"]
        if p.get("nominal"):
            lines.append(f"nominal = {p['nominal']}")
    if ties:
        lines += ["", "[ties]"] + [f"{toml_string(f)} = {toml_string(lead)}" for f, lead in ties.items()]
    lines += ["", "# minimum change: decides only between fits that are equally good (as the shipped rig studies)",
              "[regularization]", "weight = 0.01", 'relative_sigma = "50 percent"', "",
              "# least squares: the stick modes' derivatives come from the stuck rig's eigenvalues (one evaluation",
              "# per step); diff_step for the features it differences (a 1 % step: the stick-slip of one run is",
              "# irregular far below that)",
              "[optimizer]", 'method = "least_squares"', "n_trials = 60",
              "settings = { multi_start = 1, diff_step = 1e-2, ftol = 1e-3 }"]
    return "\n".join(lines) + "\n"


def emit_study(doc: dict, out, *, parameters: str | None = None, storage: str | None = None,
               name: str | None = None, progress=None) -> EmittedStudy:
    """Write the recalibration study of diagnosis record ``doc`` to ``out`` (module docstring) and its
    target file beside it; returns what was written.

    Parameters
    ----------
    doc : a diagnosis record (``Diagnosis.to_dict()``, the ``calib diagnose --json`` document)
    out : the study file to write (``.toml``; its folder is created)
    parameters, storage : the calibration the diagnosis started from (``--parameters``), for the
        emitted study's name, storage and ties
    name : the study's name (default ``<calibration>_with_<effect>``)
    """
    from calib.tasks.measured_targets import dataset_feature_targets
    from calib.present.display import display_units
    from calib.problem.preflight import unmatched_targets
    from calib.study.spec import read_study_file
    from model.rig.spec.load import load_rig
    from model.rig.spec.params import get_parameter

    out = Path(out)
    if out.suffix.lower() != ".toml":
        raise InputError("--emit-study", "must be a .toml file", str(out), "write e.g. --emit-study with_effect.toml")
    base = doc["baseline"]
    spec = load_rig(base["rig"], base["bushings"])
    train = [c["dataset"] for c in doc["conditions"] if not c.get("holdout")]
    entry, source = chosen_entry(doc)
    effects, fitted = [], []
    for m in (members(entry) if entry else []):
        e, f = effect_of(m, spec)
        effects.append(e)
        fitted += f
    categories = {e.category for e in effects}
    use_features = FITTED_FEATURES + (CYCLE_FEATURES if categories & set(CYCLE_CATEGORIES) else ())
    study_name = name or _slug(f"{parameters or base['bushings']}_with_" + ("_".join(e.name for e in effects)
                                                                             or "bushings"))[:80]
    out.parent.mkdir(parents=True, exist_ok=True)
    targets_file = out.with_name(out.stem + "_targets.toml")
    targets = dataset_feature_targets(train, targets_file, name=study_name)
    use = tuple(t["name"] for t in targets.targets if t["feature"] in use_features)
    if not use:
        raise InputError("--emit-study", f"needs datasets with {', '.join(use_features)} to fit", train,
                         "give datasets whose stick phases show modes (stick-slip at every condition)")
    display = display_units()
    catalog_units = {}
    calibrated = calibrated_values(doc, entry)
    bushings = bushing_paths(spec)
    ties = {f: lead for f, lead in _ties_of(parameters, storage).items() if f in bushings and lead in bushings}
    candidates = [p for p in bushings if p not in ties]
    for p in set(calibrated) | set(bushings):
        catalog_units[p] = get_parameter(spec, p)[1]
    set_value = {p: get_parameter(spec, p)[0] for p in bushings}

    def bounds(p):
        v_set, v = set_value[p], calibrated.get(p, set_value[p])
        return min(BUSHING_BOUNDS[0] * v_set, 0.5 * v), max(BUSHING_BOUNDS[1] * v_set, 2.0 * v)

    def param_rows(paths, comments):
        rows = []
        for p in paths:
            if p.startswith("effect."):
                e = next(x for x in effects if p.startswith(f"effect.{x.name}."))
                q = {f"effect.{e.name}.{x.name}": x for x in e.parameters()}[p]
                rows.append({"path": p, "lo": _quantity(q.lower, q.unit, display), "hi": _quantity(q.upper, q.unit, display),
                             "comment": comments.get(p, [])})
            else:
                lo, hi = bounds(p)
                u = catalog_units[p]
                rows.append({"path": p, "lo": _quantity(lo, u, display), "hi": _quantity(hi, u, display),
                             "comment": comments.get(p, [])})
        return rows

    # 1. the identifiability of every candidate bushing with the effect, at the diagnosed point
    if progress is not None:
        progress.stage("identifiability of the bushings at the diagnosed point (one evaluation and its Jacobian)")
    probe = out.with_name(out.stem + "_identifiability.toml")
    common = dict(description="", storage=None, bushings=base["bushings"], rig=_rig_name(spec.path), friction=base["friction"],
                  values=calibrated, effects=effects, targets_file=targets_file.name, use=use, ties=ties,
                  display=display, catalog=catalog_units)
    def write_probe():
        probe.write_text(_study_text(name=study_name, header=["identifiability probe (temporary)"],
                                     parameters=param_rows(list(fitted) + candidates, {}), **common), encoding="utf-8")
        return read_study_file(probe)

    try:
        pspec = write_probe()
        left_out = unmatched_targets(pspec.problem)   # measured modes the model has none for: they would fail every step
        if left_out:
            use = tuple(u for u in use if u not in left_out)
            if not use:
                raise InputError("--emit-study", "needs a measured mode the model can be compared with",
                                 left_out, "give datasets whose stick modes the model has")
            common.update(use=use)
            pspec = write_probe()
        prior = {}
        for prm in pspec.problem.space.parameters:
            if prm.path.startswith("effect."):
                lo, hi = prm.to_internal(prm.lower), prm.to_internal(prm.upper)
                prior[prm.path] = abs(hi - lo) / math.sqrt(12.0)    # uniform over its physical bounds
            else:
                prior[prm.path] = BUSHING_PRIOR
        ident = identifiability(pspec.problem, prior)
    finally:
        probe.unlink(missing_ok=True)
    ratio = dict(zip(ident.paths, ident.ratio.tolist()))
    freed_b = [p for p in candidates if ratio[p] < IDENTIFIED]
    not_b = [p for p in candidates if ratio[p] >= IDENTIFIED]
    kept = {p: v for p, v in calibrated.items() if p not in not_b and not (p in ties and ties[p] in not_b)}
    reverted = tuple(p for p in calibrated if p not in kept)

    # 2. the study
    comments = {p: [f"{'identified' if ratio[p] < IDENTIFIED else 'NOT identified'} by the data: posterior / prior sd "
                    f"{ratio[p]:.2f} ({'<' if ratio[p] < IDENTIFIED else '>='} {IDENTIFIED:g}; prior "
                    + (f"+-{math.expm1(BUSHING_PRIOR):.0%}" if not p.startswith("effect.") else "its physical range")
                    + "); bounds " + ("the effect's physical bounds" if p.startswith("effect.") else
                                      f"{BUSHING_BOUNDS[0]:g} .. {BUSHING_BOUNDS[1]:g} x the bushing set")]
                for p in ratio}
    diag_line = (f"verdict {doc.get('verdict')}; effects added: {source}")
    header = [f"Recalibration written by calib diagnose --emit-study (calib/tasks/emit_study.py).",
              f"Diagnosis of {', '.join(train)} against {base.get('parameters')} (rig {Path(spec.path).name}, bushings "
              f"{base['bushings']}, friction {base['friction']}): {diag_line}.",
              "Effects: " + (", ".join(f"{e.name} ({e.kind}, {e.category})" for e in effects) or "none") + ".",
              f"Freed bushings, chosen by identifiability at the diagnosed point (SVD of the whitened Jacobian "
              f"[effect | bushings] of the targets below, each column scaled by its prior; freed where posterior / "
              f"prior sd < {IDENTIFIED:g}):",
              "  " + (", ".join(f"{p} {ratio[p]:.2f}" for p in freed_b) or "none"),
              "Not identified (left at the rig file's bushing set " + base["bushings"] + "): "
              + (", ".join(f"{p} {ratio[p]:.2f}" for p in not_b) or "none") + ".",
              "Effect parameters: " + (", ".join(f"{p} {ratio[p]:.2f}" for p in fitted) or "none") + ".",
              "Calibrated values reverted to the bushing set (not identified): " + (", ".join(reverted) or "none") + ".",
              f"Targets: the features of the training datasets ({targets_file.name}); fitted: "
              f"{', '.join(use_features)} ({len(use)} targets). Held out: "
              + (", ".join(c["dataset"] for c in doc["conditions"] if c.get("holdout")) or "none") + ".",
              "Left out (a measured mode the model at the start has no simulated mode for): "
              + ("; ".join(f"{n}: {why}" for n, why in left_out.items()) or "none") + ".",
              "Run it: calib study run " + str(out) + " (the recalibration)."]
    if not fitted and not freed_b:
        raise InputError("--emit-study", "needs something to recalibrate: an effect or a bushing the data identify",
                         {p: round(r, 2) for p, r in ratio.items()}, "add datasets at more conditions, or keep the "
                         "calibration as it is")
    common.update(ties={f: lead for f, lead in ties.items() if lead in freed_b})
    common.update(values=kept, description=f"Recalibration with {', '.join(e.name for e in effects) or 'no effect'} "
                                           f"after calib diagnose ({doc.get('verdict')})", storage=storage)
    text = _study_text(name=study_name, header=header,
                       parameters=param_rows(list(fitted) + freed_b, comments), **common)
    out.write_text(text, encoding="utf-8")
    read_study_file(out)     # what was written reads back as a study (else the InputError says where)
    return EmittedStudy(str(out), str(targets_file), study_name, tuple(e.describe() for e in effects), source,
                        tuple(list(fitted) + freed_b), reverted, kept, ident, use, left_out)
