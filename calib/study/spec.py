"""Study definitions (``studies/*.toml``), validated on load with messages that point to the line.

::

    [study]
    name = "three_dof_recovery"          # letters, digits, _ and -
    description = "..."
    seed = 7
    storage = "sqlite:///out/studies.db" # optional; default CALIB_STORAGE or sqlite:///out/studies.db

    [model]
    name = "3dof"                        # a key of calib.models.MODELS
    parameter_set = "thesis"             # default: the model's (the rig: calib.common.baseline.BASELINE.bushings)
    options = { reference_sliding_speed = "2 mm/s" }
    values = { "bushing.B4.k.y" = "600 N/mm" }   # rig model, optional: set before the study starts; every
                                         # path not freed keeps it, a freed one starts there (unless its nominal says)

    [[effect]]                           # rig model, optional, repeatable: an unmodelled effect added to the
    kind = "added_mass"                  # rig (calib.common.effect_specs: kind, name, fields with units); its
    name = "hub"                         # parameters are the paths effect.<name>.<param>, freed like any
    body = "knuckle.hub"                 # other ([[parameters]] path = "effect.hub.mass", bounds within
    mass = "0.9 kg"                      # its physical bounds)

    [targets]
    file = "../targets/three_dof_synthetic.toml"   # relative to this file
    use = ["stick_mode_1_frequency"]               # optional subset (target names)

    [[parameters]]
    path = "k1"
    bounds = ["1e6 N/m", "1e8 N/m"]
    scale = "log"                        # optional, default from the model
    nominal = "1.5e7 N/m"                # optional, default from the model

    [ties]                               # follower = leader
    "bushing.B2.k.z" = "bushing.B1.k.z"

    [regularization]                     # minimum-change solutions
    weight = 0.01                        # lambda; 0 = off
    relative_sigma = "50 percent"

    [optimizer]
    method = "least_squares"             # a key of calib.optimize.METHODS
    n_trials = 200                       # budget: evaluations in total, across resumes
    settings = { multi_start = 3 }       # passed to the method, checked by it
"""
from __future__ import annotations

import functools
import math
import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

from calib.common.limits import MAX_EVALUATIONS, MAX_EVALUATIONS_WHY, MAX_SEED, MAX_SEED_WHY
from calib.models import build_model
from calib.problem.objective import Prior, Problem
from calib.problem.parameters import SCALES, Parameter, ParameterSpace
from calib.problem.targets import bind_targets, parse_targets
from core.tomlsource import at_source, check_keys, parse_toml, read_text
from core.errors import InputError
from core.units import to_si

DEFAULT_STORAGE = "sqlite:///out/studies.db"
_NAME = re.compile(r"^[A-Za-z0-9_\-]{1,80}$")
_TOP = {"study", "model", "targets", "parameters", "ties", "regularization", "optimizer", "effect"}


@dataclass(frozen=True)
class StudySpec:
    """A validated study definition; ``problem`` is ready to optimize."""

    name: str
    description: str
    path: str
    text: str
    seed: int
    storage: str
    model_name: str
    method: str
    n_trials: int
    settings: dict
    problem: Problem
    targets_path: str
    objective_groups: tuple = field(default_factory=tuple)
    targets_text: str = ""


@dataclass(frozen=True)
class StudyTexts:
    """A study as texts, to rebuild it in another process or on another machine from these texts, not
    from files there (which may be missing or changed): the study file's name and text, its target
    file's text. The rig file the study names must be there (a packaged rig always is)."""

    file_name: str
    text: str
    targets_text: str

    def spec(self, n_trials: int | None = None, storage: str | None = None) -> "StudySpec":
        """The study read from its texts (:func:`parse_study`: nothing is read or written; the file
        name is the study's name in messages)."""
        return parse_study(self.text, self.targets_text, path=self.file_name,
                           targets_path=f"targets of {self.file_name}", n_trials=n_trials, storage=storage)


def study_texts(spec: "StudySpec") -> StudyTexts:
    """The texts ``spec`` was read from (its target file as it reads now)."""
    return StudyTexts(Path(spec.path).name, spec.text, spec.targets_text)


@functools.lru_cache(maxsize=4)
def problem_from_texts(texts: StudyTexts) -> Problem:
    """The problem of a study given as texts, built once per process (a dask worker's jobs share it)."""
    return texts.spec().problem


def storage_url(url: str | None, element: str = "storage", source: str | None = None) -> str:
    """Validate a SQLAlchemy URL (default: ``$CALIB_STORAGE`` or :data:`DEFAULT_STORAGE`)."""
    url = url or os.environ.get("CALIB_STORAGE") or DEFAULT_STORAGE
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        make_url(url)
    except ArgumentError:
        raise InputError(element, "must be a SQLAlchemy URL", url,
                         'write e.g. "sqlite:///out/studies.db" or "postgresql://host/db"', source) from None
    return url


def storage_option(url: str | None) -> str:
    """`` --storage URL`` for a command suggested to the user (a ``next:`` hint, the report's next steps),
    when ``url`` is not the storage that command finds by itself ($CALIB_STORAGE or the default); else ""."""
    return "" if url is None or url == storage_url(None) else f" --storage {url}"


def _int(value, element, source, minimum, maximum: int, why: str):
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InputError(element, f"must be an integer >= {minimum}", value, f"write e.g. {element.split('.')[-1]} = {max(minimum, 1)}", source)
    if value > maximum:
        raise InputError(element, f"must be <= {maximum} ({why})", value if value < 1e15 else f"{value:.4g}",
                         f"write e.g. {element.split('.')[-1]} = {min(maximum, 1000)}", source)
    return value


def read_study_file(path, n_trials: int | None = None, storage: str | None = None, text: str | None = None) -> StudySpec:
    """Read, validate and assemble the study defined in the file ``path`` (``text``: its content, if
    already read) and its target file. Nothing is written anywhere."""
    text = read_text(path) if text is None else text
    data, smap = parse_toml(text, path)
    tg = data.get("targets")
    if isinstance(tg, dict) and isinstance(tg.get("file"), str):
        targets_path = (Path(path).parent / tg["file"]).resolve()
        if not targets_path.is_file():
            raise InputError("targets.file", "must name an existing file (relative to the study file)", tg["file"],
                             "check the path", smap.where("targets", "file"))
        spec = parse_study(text, read_text(targets_path), path=str(path), targets_path=str(targets_path),
                           n_trials=n_trials, storage=storage)
        return replace(spec, path=str(Path(path).resolve()))   # messages name the file as given, resume the file
    return parse_study(text, "", path=str(path), targets_path="", n_trials=n_trials, storage=storage)   # names the fault


def parse_study(text: str, targets_text: str, *, path: str, targets_path: str, n_trials: int | None = None,
                storage: str | None = None) -> StudySpec:
    """Validate and assemble a study from its texts: ``text`` of the study file and ``targets_text`` of
    its target file. Pure: no file is read or written for them (``path`` and ``targets_path`` are
    their names in messages and in the result), so a study stored in a shared database is rebuilt
    from data alone (:func:`calib.study.runner.join_study`)."""
    from calib.optimize import METHODS, check_settings

    data, smap = parse_toml(text, path)
    where = smap.where
    check_keys(data, _TOP, {"study", "model", "targets", "parameters", "optimizer"}, f"study file '{path}'", where())
    for table in ("study", "model", "targets", "optimizer", "ties", "regularization"):
        if table in data and not isinstance(data[table], dict):
            raise InputError(f"[{table}]", "must be a table", data[table], f"write [{table}] with its keys", where(table))

    st = data["study"]
    check_keys(st, {"name", "description", "seed", "storage"}, {"name"}, "[study]", where("study"))
    name = st["name"]
    if not isinstance(name, str) or not _NAME.match(name):
        raise InputError("study.name", "must be 1-80 letters, digits, '_' or '-'", name, 'write e.g. name = "my_study"',
                         where("study", "name"))
    seed = _int(st.get("seed", 0), "study.seed", where("study", "seed"), 0, MAX_SEED, MAX_SEED_WHY)
    url = storage_url(storage or st.get("storage"), "study.storage", where("study", "storage"))

    md = data["model"]
    check_keys(md, {"name", "parameter_set", "options", "values"}, {"name"}, "[model]", where("model"))
    effects = _effects(data.get("effect", []), where)
    with at_source(where("model")):
        model = build_model(md["name"], md.get("parameter_set"), md.get("options", {}), where("model", "name"))
    if effects or md.get("values"):
        values = _model_values(md.get("values", {}), model, where)
        with at_source(where("model")):
            model = build_model(md["name"], md.get("parameter_set"), md.get("options", {}), where("model", "name"),
                                effects=effects, values=values)

    tg = data["targets"]
    check_keys(tg, {"file", "use"}, {"file"}, "[targets]", where("targets"))
    if not isinstance(tg["file"], str):
        raise InputError("targets.file", "must be a path string", tg["file"], 'write file = "../targets/x.toml"',
                         where("targets", "file"))
    target_set = parse_targets(targets_text, targets_path)
    use = tg.get("use")
    if use is not None and (not isinstance(use, list) or not all(isinstance(u, str) for u in use)):
        raise InputError("targets.use", "must be a list of target names", use, 'write use = ["a", "b"]',
                         where("targets", "use"))
    bound = bind_targets(target_set, model.features, use, where("targets", "use"))
    if hasattr(model, "for_targets"):   # models that evaluate targets measured at an operating condition
        with at_source(where("targets")):
            model = model.for_targets(bound)
    elif bound.at_condition():
        raise InputError("targets", f"measured at an operating condition need a model that simulates conditions, not "
                         f"'{md['name']}'", [r.key for r in bound.at_condition()[:3]],
                         'use [model] name = "rig" with options = { dataset_features = true }', where("targets"))

    space = _parameters(data["parameters"], data.get("ties", {}), model, where)
    if hasattr(model, "at_nominal"):   # models with a reference state (tracked mode shapes) start where the study does
        with at_source(where("parameters")):
            model = model.at_nominal(space.nominal())
    prior = _prior(data.get("regularization", {}), where)

    op = data["optimizer"]
    check_keys(op, {"method", "n_trials", "settings", "objectives"}, {"method", "n_trials"}, "[optimizer]", where("optimizer"))
    method = op["method"]
    if method not in METHODS:
        raise InputError("optimizer.method", f"must be one of {sorted(METHODS)}", method, "choose a registered method",
                         where("optimizer", "method"))
    budget = _int(op["n_trials"], "optimizer.n_trials", where("optimizer", "n_trials"), 1, MAX_EVALUATIONS,
                  MAX_EVALUATIONS_WHY)
    if n_trials is not None:
        budget = _int(n_trials, "--n-trials", None, 1, MAX_EVALUATIONS, MAX_EVALUATIONS_WHY)
    settings = op.get("settings", {})
    if not isinstance(settings, dict):
        raise InputError("optimizer.settings", "must be a table", settings, "write settings = { key = value }",
                         where("optimizer", "settings"))
    problem = Problem(model, space, bound, prior)
    with at_source(where("optimizer", "settings")):
        check_settings(method, settings, problem)
    return StudySpec(name, str(st.get("description", "")), str(path), text, seed, url, md["name"],
                     method, budget, dict(settings), problem, str(targets_path), bound.group_names, targets_text)


def _effects(rows, where) -> tuple:
    """The ``[[effect]]`` tables of a study (:func:`calib.common.effect_specs.build_effect`), in order."""
    from calib.common.effect_specs import build_effect

    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise InputError("[[effect]]", "must be an array of tables", rows,
                         'write [[effect]] kind = "..." name = "..." with its fields', where("effect"))
    effects = tuple(build_effect(r, f"effect #{i + 1}", where("effect", i)) for i, r in enumerate(rows))
    names = [e.name for e in effects]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError("[[effect]] name", "must be unique (its parameters are effect.<name>.<param>)", twice,
                         "give each effect its own name", where("effect"))
    return effects


def _model_values(table, model, where) -> dict:
    """``[model] values`` {path: quantity with unit} as SI, each path checked against ``model``'s catalog."""
    if not isinstance(table, dict):
        raise InputError("model.values", "must be a table of path = value", table,
                         'write values = { "bushing.B4.k.y" = "600 N/mm" }', where("model", "values"))
    catalog = model.parameters
    out = {}
    for path, raw in table.items():
        loc = where("model", "values", path)
        if path not in catalog.paths:
            raise _unknown_path(f"model.values '{path}'", path, model, loc)
        out[path] = to_si(raw, catalog[path].unit, element=f"model.values '{path}'", source=loc)
        if not catalog[path].physical.allows(out[path]):
            raise InputError(f"model.values '{path}'", f"must be physically possible: {catalog[path].physical.rule} "
                             f"({catalog[path].unit})", raw, "give a value inside the physical range", loc)
    return out


def _parameters(rows, ties, model, where) -> ParameterSpace:
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise InputError("[[parameters]]", "must be a non-empty array of tables", rows, "add [[parameters]] entries",
                         where("parameters"))
    catalog = model.parameters
    params = []
    for i, row in enumerate(rows):
        loc = where("parameters", i)
        check_keys(row, {"path", "bounds", "scale", "nominal"}, {"path", "bounds"}, f"parameter #{i + 1}", loc)
        path = row["path"]
        if path not in catalog.paths:
            raise _unknown_path(f"parameter '{path}'", path, model, where("parameters", i, "path"))
        base = catalog[path]
        b = row["bounds"]
        bloc = where("parameters", i, "bounds")
        if not isinstance(b, list) or len(b) != 2:
            raise InputError(f"parameter '{path}' bounds", "must be a list of two quantities", b,
                             f'write bounds = ["<low> {base.unit}", "<high> {base.unit}"]', bloc)
        lo, hi = (to_si(v, base.unit, element=f"parameter '{path}' bounds", source=bloc) for v in b)
        scale = row.get("scale", base.scale)
        if scale not in SCALES:
            raise InputError(f"parameter '{path}' scale", f"must be one of {SCALES}", scale, 'write scale = "log"',
                             where("parameters", i, "scale"))
        nominal = base.nominal
        if "nominal" in row:
            nominal = to_si(row["nominal"], base.unit, element=f"parameter '{path}' nominal",
                            source=where("parameters", i, "nominal"))
        for what, value in (("lower bound", lo), ("upper bound", hi), ("nominal", nominal)):
            if not base.physical.allows(value):
                raise InputError(f"parameter '{path}' {what}", f"must be physically possible: {base.physical.rule} "
                                 f"({base.unit})", value, "give bounds inside the physical range",
                                 bloc if what != "nominal" else where("parameters", i, "nominal"))
        with at_source(loc):
            p = Parameter(path, base.unit, nominal, lo, hi, scale, base.physical)
        if not lo <= nominal <= hi:
            raise InputError(f"parameter '{path}'", f"nominal {nominal:g} {base.unit} must lie within the bounds",
                             (lo, hi), "widen the bounds or give a nominal inside them", bloc)
        params.append(p)
    if not isinstance(ties, dict) or not all(isinstance(v, str) for v in ties.values()):
        raise InputError("[ties]", "must map follower path = \"leader path\"", ties, 'write "b" = "a"', where("ties"))
    for follower in ties:
        if follower not in catalog.paths:
            raise _unknown_path(f"tie '{follower}'", follower, model, where("ties", follower))
    with at_source(where("ties") if ties else where("parameters")):
        return ParameterSpace(tuple(params), dict(ties))


def _unknown_path(element, path, model, source) -> InputError:
    """One message for a path the model does not have: the full list when short, close matches when long."""
    import difflib

    paths = list(model.parameters.paths)
    if len(paths) <= 12:
        return InputError(element, f"must be a path of model '{model.name}': {paths}", path,
                          "use one of the model's parameter paths", source)
    close = difflib.get_close_matches(str(path), paths, n=3, cutoff=0.6)
    fix = f"did you mean {' or '.join(close)}?" if close else f"use a path of the form {paths[0]}"
    return InputError(element, f"must be one of the {len(paths)} parameter paths of model '{model.name}'", path,
                      fix, source)


def _prior(table, where) -> Prior:
    check_keys(table, {"weight", "relative_sigma", "toward"}, set(), "[regularization]", where("regularization"))
    if table.get("toward", "nominal") != "nominal":
        raise InputError("regularization.toward", "only 'nominal' is supported", table["toward"], 'write toward = "nominal"',
                         where("regularization", "toward"))
    weight = table.get("weight", 0.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not (weight >= 0 and math.isfinite(weight)):
        raise InputError("regularization.weight", "must be a finite number >= 0", weight, "use e.g. 0.01, or 0 for off",
                         where("regularization", "weight"))
    rel = to_si(table.get("relative_sigma", "50 percent"), "dimensionless", element="regularization.relative_sigma",
                source=where("regularization", "relative_sigma"))
    if not rel > 0:
        raise InputError("regularization.relative_sigma", "must be > 0", table.get("relative_sigma"),
                         'use e.g. "50 percent"', where("regularization", "relative_sigma"))
    return Prior(float(weight), rel)
