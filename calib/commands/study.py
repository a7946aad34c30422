"""``calib study run|resume|status|list``, ``calib compare``, ``calib sensitivity``, ``calib report``."""
from __future__ import annotations

import argparse
import math
import warnings

from calib.commands._options import emit
from calib.commands._options import add_output, add_scheduler_option, integer, seed_option
from calib.common.limits import (MAX_EVALUATIONS, MAX_EVALUATIONS_WHY, MAX_SAMPLES, MAX_SAMPLES_WHY, MAX_WORKERS,
                          MAX_WORKERS_WHY)

_N_TRIALS = integer(1, MAX_EVALUATIONS, MAX_EVALUATIONS_WHY)
_WORKERS = integer(1, MAX_WORKERS, MAX_WORKERS_WHY)


def _quiet_optuna() -> None:
    import optuna

    # failed evaluations are recorded with their reason; Optuna's per-trial warnings would repeat them
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)


def _common(p: argparse.ArgumentParser, storage: bool = True) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    if storage:
        p.add_argument("--storage", help="SQLAlchemy URL (default $CALIB_STORAGE or sqlite:///out/studies.db)")


def register(subparsers) -> None:
    study = subparsers.add_parser("study", help="run, resume and inspect calibration studies")
    ssub = study.add_subparsers(dest="study_command", required=True)

    run = ssub.add_parser("run", help="validate STUDY.toml and run it to its budget")
    run.add_argument("study_file")
    run.add_argument("--n-trials", type=_N_TRIALS, help="budget (total evaluations), overrides the file")
    run.add_argument("--workers", type=_WORKERS, default=1,
                     help="processes evaluating in parallel (population methods: optuna-*); the same seed and "
                          "worker count give the same trials")
    run.add_argument("--no-progress", action="store_true")
    _common(run)
    run.set_defaults(func=_run)

    res = ssub.add_parser("resume", help="continue a stored study to its (or a new total) budget")
    res.add_argument("name")
    res.add_argument("--n-trials", type=_N_TRIALS, help="new total budget")
    res.add_argument("--workers", type=_WORKERS, default=1, help="processes evaluating in parallel (optuna-* methods)")
    res.add_argument("--no-progress", action="store_true")
    _common(res)
    res.set_defaults(func=_resume)

    wk = ssub.add_parser("worker", help="join a running study from another shell or machine (population methods)",
                         description="Claim and evaluate trials of the stored study NAME until its budget is used up. "
                                     "Any number of workers on any machines can share one study on PostgreSQL; "
                                     "a sequential method (least_squares, casadi, gp) takes one driver at a time.")
    wk.add_argument("name")
    wk.add_argument("--workers", type=_WORKERS, default=1, help="processes evaluating in parallel on this machine")
    wk.add_argument("--no-progress", action="store_true")
    _common(wk)
    wk.set_defaults(func=_worker)

    st = ssub.add_parser("status", help="progress and best value of one or every stored study")
    st.add_argument("name", nargs="?")
    _common(st)
    st.set_defaults(func=_status)

    ex = ssub.add_parser("export", help="write the best trial of a study as a parameter-set file (with units)")
    ex.add_argument("name")
    add_output(ex, "--out", kind="file", suffix=".toml", required=True, help="parameter-set TOML file to write")
    _common(ex)
    ex.set_defaults(func=_export)

    ls = ssub.add_parser("list", help="stored studies")
    _common(ls)
    ls.set_defaults(func=_list)

    de = ssub.add_parser("delete", help="delete a stored study: its definition, trials and driver records",
                         description="Delete the stored study NAME and everything stored with it (its study and "
                                     "target texts, every trial, the records of its drivers). Refused while a "
                                     "sequential driver holds the study's lease or trials run with live heartbeats.")
    de.add_argument("name")
    de.add_argument("--force", action="store_true", help="delete even while drivers run (they stop with an error)")
    _common(de)
    de.set_defaults(func=_delete)

    cmp_ = subparsers.add_parser("compare", help="calibrated vs nominal (and parameter sets)")
    cmp_.add_argument("name")
    cmp_.add_argument("--parameters", action="append", default=[], metavar="FILE|STUDY",
                      help="a further column: a parameter-set file or another stored study (its best trial); repeatable")
    cmp_.add_argument("--against", default="nominal", help="same as --parameters (kept for old scripts)")
    cmp_.add_argument("--all", action="store_true", help="also list the fixed parameters no set changes")
    _common(cmp_)
    cmp_.set_defaults(func=_compare)

    sen = subparsers.add_parser("sensitivity", help="sensitivity and identifiability of a study's problem")
    sen.add_argument("study_file")
    sen.add_argument("--method", choices=("local", "morris", "sobol"), default="local")
    sen.add_argument("--samples", type=integer(1, MAX_SAMPLES, MAX_SAMPLES_WHY),
                     help="morris trajectories / sobol base samples")
    sen.add_argument("--seed", type=seed_option(), default=0)
    sen.add_argument("--workers", type=_WORKERS, default=2,
                     help="morris / sobol: processes evaluating the samples (default 2, the machine's two cores)")
    add_scheduler_option(sen, "the morris / sobol samples")
    sen.add_argument("--at", default="nominal", help="local method: 'nominal' or the name of a stored study "
                                                    "(its best trial)")
    sen.add_argument("--parameters", metavar="FILE|STUDY",
                     help="local method: evaluate at this parameter set (a file from 'calib study export' or a study)")
    _common(sen)
    sen.set_defaults(func=_sensitivity)

    rep = subparsers.add_parser("report", help="HTML + Markdown report of a stored study")
    rep.add_argument("name")
    add_output(rep, "--out", default="out/reports", help="folder of the report's files (default out/reports)")
    rep.add_argument("--measured", metavar="DATASET", help="a measured dataset whose spectra are drawn with the model's")
    _common(rep)
    rep.set_defaults(func=_report)


def _result_doc(study, result, summary) -> dict:
    from calib.present.run_summary import result_document
    from calib.study.storage import summary as stored_summary

    return result_document(stored_summary(study), result, summary)


def _result_text(study, result, problem, url: str | None) -> str:
    """The result of a run in words (:mod:`calib.present.run_summary`): targets, parameter changes, then the
    optimizer's account; the next commands carry ``--storage`` when the study is not in the default storage."""
    from calib.present.display import display_units
    from calib.present.run_summary import run_summary, run_text
    from calib.study.storage import reproducibility
    from calib.study.spec import storage_option

    name = study.study_name
    details = [f"best chi-square cost: {result.best_cost:.6g}; optimizer: {result.message}",
               f"regularization: {result.regularization}",
               f"reproducibility: {reproducibility(study)[1]}",
               f"stored in {url or 'the default storage'} as study '{name}'"]
    flag = storage_option(url)
    # not NAME.toml: next to the study file that name is the study file itself
    steps = [f"calib report {name}{flag}", f"calib study export {name}{flag} --out {name}_calibrated.toml"]
    return run_text(name, result, run_summary(problem, result), display_units(), details=details, next_steps=steps)


def _present(args, study, result, problem, url) -> int:
    from calib.present.run_summary import run_summary

    emit(args, _result_doc(study, result, run_summary(problem, result)), _result_text(study, result, problem, url))
    return 130 if result.status == "interrupted" else 0


def _run(args) -> int:
    from calib.study.runner import run_study
    from calib.study.spec import read_study_file

    spec = read_study_file(args.study_file, n_trials=args.n_trials, storage=args.storage)
    _quiet_optuna()
    study, result = run_study(spec, workers=args.workers, progress=not args.no_progress)
    return _present(args, study, result, spec.problem, spec.storage)


def _resume(args) -> int:
    from calib.study.runner import continue_study, resume_spec
    from calib.study.spec import storage_url

    _quiet_optuna()
    study, spec = resume_spec(args.name, args.storage, args.n_trials)
    result = continue_study(study, spec, args.n_trials, args.workers, progress=not args.no_progress)
    return _present(args, study, result, spec.problem, storage_url(args.storage))


def _export(args) -> int:
    from calib.study.stored import export_study

    _quiet_optuna()
    exported = export_study(args.name, args.storage, args.out)
    lines = [f"wrote {exported.path}: {len(exported.rows)} parameters of study '{args.name}' "
             f"(best trial {exported.parameter_set.info['best_trial']})"]
    lines += [f"  {r['path']} = {r['value_text']}" + ("" if r["free"] else " (tied)") for r in exported.rows]
    lines.append(f"use it with: calib modes thesis --parameters {exported.path}")
    emit(args, exported.to_dict(), "\n".join(lines))
    return 0


def _study_line(d: dict) -> str:
    best = "-" if d["best_cost"] is None else format(d["best_cost"], ".4g")
    met = (f"met {len(d['met'])}/{len(d['met']) + len(d['unmet'])}"
           + (f" (unmet: {', '.join(d['unmet'])})" if d["unmet"] else "")) if d["met"] or d["unmet"] else "met -"
    return (f"{d['study']}: {d['state']}, {d['n_evaluations']}/{d['budget_n_trials']} evaluations "
            f"({d['n_failed_evaluations']} failed), best cost {best}, {met}; method {d['method']}; "
            f"started {d['started'] or '-'}, last activity {d['last_activity'] or '-'}"
            + ("" if d.get("reproducible", True) else f"; {d['reproducibility']}"))


def _worker(args) -> int:
    from calib.study.runner import join_study, stored_spec
    from calib.study.spec import storage_url

    _quiet_optuna()
    url = storage_url(args.storage)
    study, result = join_study(args.name, url, args.workers, progress=not args.no_progress)
    problem = stored_spec(study, url).problem   # the study as stored, for its units
    return _present(args, study, result, problem, url)


def _status(args) -> int:
    from calib.study.stored import study_status

    _quiet_optuna()
    status = study_status(args.storage, args.name)
    lines = []
    for d in status.studies:
        lines.append(_study_line(d))
        lines.append(f"  {d['state_reason']}")
        lines += [f"  {n}: {r:+.2f} sd ({'met' if abs(r) <= 1 else 'NOT met'})" for n, r in d["residuals_sigma"].items()]
    emit(args, status, "\n".join(lines) or "no studies")
    return 0


def _list(args) -> int:
    from calib.study.stored import list_studies

    _quiet_optuna()
    listed = list_studies(args.storage)
    emit(args, listed, "\n".join(_study_line(r) for r in listed.studies) or "no studies")
    return 0


def _delete(args) -> int:
    from calib.study.stored import delete_stored_study

    _quiet_optuna()
    d = delete_stored_study(args.name, args.storage, force=args.force)
    what = "a half-created study (no definition)" if d.half_created else "its study and target texts"
    text = (f"deleted study '{d.study}' from {d.storage}: {what}, {d.n_trials} trials ({d.n_complete} complete), "
            f"{d.n_drivers} driver records" + (f"; {d.n_live} trials were running (--force)" if d.n_live else ""))
    emit(args, d, text)
    return 0


def _compare(args) -> int:
    from calib.present.display import display_units
    from calib.study.stored import compare_stored

    _quiet_optuna()
    c = compare_stored(args.name, args.storage, args.against, args.parameters)
    emit(args, {"study": args.name, **c.to_dict()}, compare_text(c, display_units(), show_all=args.all))
    return 0


def _met(row, label) -> str:
    met = row.get(f"met_{label}")
    if met is None:
        return "failed"
    return f"{'yes' if met else 'NO'} ({row[f'residual_{label}']:+.2f} sd)"


def compare_text(c, display, show_all: bool = False) -> str:
    """The ``calib compare`` table: free and tied parameters, then the fixed ones that some set changes
    (all with ``show_all``), in display units; targets with units and met? per set."""
    others = [lab for lab in c.labels if lab not in ("nominal", "calibrated")]
    moved = [r for r in c.parameters if r["free"] or r["tied"] or show_all
             or any(r[lab] != r["nominal"] for lab in others)]
    width = max([14] + [len(r["path"]) for r in moved])
    wide = {lab: max(12, len(lab) + len("/nominal")) for lab in others}
    head = (f"{'parameter':{width}s} {'kind':5s} {'unit':10s} {'nominal':>11s} {'calibrated':>11s} {'calib/nominal':>13s}"
            + "".join(f" {lab:>{wide[lab]}s} {lab + '/nominal':>{wide[lab]}s}" for lab in others))
    lines = [head]
    for r in moved:
        unit = display.unit(r["unit"]) or "-"
        kind = "free" if r["free"] else "tied" if r["tied"] else "fixed"
        ratio = "placeholder" if r["placeholder"] else f"{r['ratio']:.4f}"
        line = (f"{r['path']:{width}s} {kind:5s} {unit:10s} {display.value(r['nominal'], r['unit']):11.5g} "
                f"{display.value(r['calibrated'], r['unit']):11.5g} {ratio:>13s}")
        for lab in others:
            other = "placeholder" if r["placeholder"] else f"{r[f'{lab}_ratio']:.4f}"
            line += f" {display.value(r[lab], r['unit']):{wide[lab]}.5g} {other:>{wide[lab]}s}"
        lines.append(line)
    hidden = len(c.parameters) - len(moved)
    if hidden:
        lines.append(f"({hidden} fixed parameters at their nominal value in every set not shown; --all lists them)")
    marked = sorted({r["placeholder"] for r in moved if r["placeholder"]})
    lines += [f"placeholder: {m.removeprefix('placeholder: ')}" for m in marked]
    lines.append("")
    col = {lab: max(10, len(lab)) for lab in c.labels}
    lines.append(f"{'target':24s} {'unit':6s} {'target':>10s} {'sd':>8s}"
                 + "".join(f" {lab:>{col[lab]}s} {'met?':>15s}" for lab in c.labels))
    for r in c.targets:
        unit = display.unit(r["unit"]) or "-"
        vals = "".join(f" {'failed' if r[f'value_{lab}'] is None else format(display.value(r[f'value_{lab}'], r['unit']), '.5g'):>{col[lab]}s}"
                       f" {_met(r, lab):>15s}" for lab in c.labels)
        weight = "" if r["weight"] > 0 else " (weight 0: reported, not fitted)"
        lines.append(f"{r['name']:24s} {unit:6s} {display.value(r['target'], r['unit']):10.5g} "
                     f"{display.value(r['uncertainty'], r['unit']):8.3g}{vals}{weight}")
    return "\n".join(lines)


def _sensitivity(args) -> int:
    from calib.present.display import display_units
    from calib.common.progress import stderr_progress
    from calib.sensitivity.study import study_sensitivity
    from calib.study.spec import read_study_file

    spec = read_study_file(args.study_file)
    if args.method == "local" and (args.at != "nominal" or args.parameters):
        _quiet_optuna()
    progress = stderr_progress()
    sens = study_sensitivity(spec, args.method, samples=args.samples, seed=args.seed, at=args.at, storage=args.storage,
                             parameters=args.parameters, progress=progress, workers=args.workers,
                             scheduler=args.scheduler)
    progress.close()
    emit(args, sens.to_dict(), sensitivity_text(spec, sens, display_units()))
    return 0


def sensitivity_text(spec, sens, display) -> str:
    """Readable ``calib sensitivity`` output: parameters ranked by influence, values rounded, one column
    per target, null directions in words, failed samples with their reasons."""
    res = sens.result
    targets = list(res.targets)
    width = max([14] + [len(p) for p in res.paths])
    cols = "".join(f" {t[:18]:>18s}" for t in targets)
    if sens.method == "local":
        lines = [f"Local sensitivity of {spec.name} at {sens.at}: the targets determine {res.rank} of "
                 f"{len(res.paths)} free parameters (condition number {res.condition_number:.3g}).", "",
                 "Parameters by influence on the fitted targets (change in uncertainties per e-fold), and the "
                 "normalized sensitivity p/f df/dp of each target:",
                 f"{'parameter':{width}s} {'influence':>10s}{cols}"]
        index = {p: j for j, p in enumerate(res.paths)}
        for path, influence in res.ranking():
            j = index[path]
            row = "".join(f" {v:18.3f}" if math.isfinite(v) else f" {'-':>18s}" for v in res.sensitivity[:, j])
            lines.append(f"{path:{width}s} {influence:10.3g}{row}")
        lines.append("")
        lines.append("Not determined by the targets: " + (", ".join(res.undetermined) or "none") + ".")
        n_fit = sum(1 for w in spec.problem.targets.weights if w > 0)
        if res.rank < len(res.paths):
            lines.append(f"{n_fit} fitted targets cannot determine {len(res.paths)} parameters "
                         f"({len(res.paths) - res.rank} directions change no target): add targets or fix parameters.")
        lines += res.null_statements()
        if res.collinearity:
            worst = ", ".join(f"{'+'.join(k)} ({g:.3g})" for k, g in res.collinearity[:3])
            lines.append(f"Most collinear parameter groups (above 20: practically not identifiable): {worst}.")
        lines += [c["statement"] for c in sens.claims]
        return "\n".join(lines)
    import numpy as np

    name = "Morris mu* (mean |elementary effect| per e-fold, feature units)" if sens.method == "morris" else \
        f"Sobol total indices ST (share of the variance; {res.n_base} base samples, {res.wall_s:.0f} s)"
    matrix = res.mu_star if sens.method == "morris" else res.ST
    lines = [f"{name} over the study's bounds, {res.n_evaluations} evaluations, {res.n_failed} failed:",
             f"{'parameter':{width}s}{cols}"]
    order = np.argsort(-np.nanmax(np.abs(matrix / np.maximum(np.nanmax(np.abs(matrix), axis=1, keepdims=True), 1e-300)),
                                  axis=0))
    for j in order:
        lines.append(f"{res.paths[j]:{width}s}" + "".join(f" {v:18.4g}" for v in matrix[:, j]))
    if sens.method == "sobol" and res.ST_conf is not None:
        lines.append("bootstrap 95 % half-width of ST, the largest per target: "
                     + ", ".join(f"{n} {c:.3f}" for n, c in zip(targets, np.nanmax(res.ST_conf, axis=1))))
        lines.append(f"largest change of ST from {res.n_base // 2} to {res.n_base} base samples: "
                     + ", ".join(f"{n} {c:.3f}" for n, c in zip(targets, res.convergence)))
        lines.append(f"{res.n_blocks_used} of {res.n_base} Saltelli blocks complete (a block with a failed evaluation "
                     "is left out, never imputed)")
    for f in res.failures:
        lines.append(f"failed {f['count']}x: {f['reason']} (first at sample {f['first_row']})")
    if getattr(res, "missing", ""):
        lines.append(f"missing evaluations: {res.missing}.")
    return "\n".join(lines)


def _report(args) -> int:
    from calib.report import write_stored_report

    _quiet_optuna()
    from calib.common.progress import stderr_progress

    progress = stderr_progress()
    files = write_stored_report(args.name, args.storage, args.out, progress=progress, measured=args.measured)
    emit(args, {"study": args.name, "html": files.html, "markdown": files.markdown, "data_json": files.data,
                "figures": list(files.figures)}, f"wrote {files.html}, {files.markdown} and {files.data}")
    return 0
