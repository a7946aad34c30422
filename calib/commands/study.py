"""``calib study run|resume|status|list``, ``calib compare``, ``calib sensitivity``, ``calib report``."""
from __future__ import annotations

import argparse
import math
import warnings

from calib.cli import emit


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
    run.add_argument("--n-trials", type=int, help="budget (total evaluations), overrides the file")
    run.add_argument("--workers", type=int, default=1, help="parallel Optuna workers (threads)")
    run.add_argument("--no-progress", action="store_true")
    _common(run)
    run.set_defaults(func=_run)

    res = ssub.add_parser("resume", help="continue a stored study to its (or a new total) budget")
    res.add_argument("name")
    res.add_argument("--n-trials", type=int, help="new total budget")
    res.add_argument("--workers", type=int, default=1)
    res.add_argument("--no-progress", action="store_true")
    _common(res)
    res.set_defaults(func=_resume)

    st = ssub.add_parser("status", help="progress and best value of one or every stored study")
    st.add_argument("name", nargs="?")
    _common(st)
    st.set_defaults(func=_status)

    ls = ssub.add_parser("list", help="stored studies")
    _common(ls)
    ls.set_defaults(func=_list)

    cmp_ = subparsers.add_parser("compare", help="calibrated vs nominal (and a parameter-set file)")
    cmp_.add_argument("name")
    cmp_.add_argument("--against", default="nominal", help="'nominal' or a parameter-set TOML file")
    _common(cmp_)
    cmp_.set_defaults(func=_compare)

    sen = subparsers.add_parser("sensitivity", help="sensitivity and identifiability of a study's problem")
    sen.add_argument("study_file")
    sen.add_argument("--method", choices=("local", "morris", "sobol"), default="local")
    sen.add_argument("--samples", type=int, help="morris trajectories / sobol base samples")
    sen.add_argument("--seed", type=int, default=0)
    sen.add_argument("--workers", type=int, default=2,
                     help="morris / sobol: processes evaluating the samples (default 2, the machine's two cores)")
    sen.add_argument("--at", default="nominal", help="local method: 'nominal' or the name of a stored study "
                                                    "(its best trial)")
    _common(sen)
    sen.set_defaults(func=_sensitivity)

    rep = subparsers.add_parser("report", help="HTML + Markdown report of a stored study")
    rep.add_argument("name")
    rep.add_argument("--out", default="out/reports")
    _common(rep)
    rep.set_defaults(func=_report)


def _check_positive(value, name):
    from core.errors import InputError

    if value is not None and value < 1:
        raise InputError(name, "must be >= 1", value, f"give {name} 1 or more")


def _result_doc(study, result) -> dict:
    from dataclasses import asdict

    from calib.storage import summary

    doc = asdict(result)
    doc["study"] = summary(study)
    return doc


def _result_text(study, result) -> str:
    lines = [f"study {study.study_name}: {result.status} ({result.method}) - {result.message}",
             f"evaluations: {result.n_evaluations_run} this run, {result.n_evaluations_total} in total, "
             f"{result.n_failed_total} failed", f"best chi-square cost: {result.best_cost:.6g}",
             f"regularization: {result.regularization}",
             f"stored in {study._storage._backend.url if hasattr(study._storage, '_backend') else 'the storage'}"
             f" as study '{study.study_name}'"]
    lines += [f"  {k} = {v:.6g}" for k, v in result.best_values.items()]
    return "\n".join(lines)


def _run(args) -> int:
    from calib.runner import run_study
    from calib.study_spec import read_study_file

    _check_positive(args.n_trials, "--n-trials")
    _check_positive(args.workers, "--workers")
    spec = read_study_file(args.study_file, n_trials=args.n_trials, storage=args.storage)
    _quiet_optuna()
    study, result = run_study(spec, workers=args.workers, progress=not args.no_progress)
    emit(args, _result_doc(study, result), _result_text(study, result))
    return 130 if result.status == "interrupted" else 0


def _resume(args) -> int:
    from calib.runner import resume_study

    _check_positive(args.n_trials, "--n-trials")
    _check_positive(args.workers, "--workers")
    _quiet_optuna()
    study, result = resume_study(args.name, args.storage, args.n_trials, args.workers, progress=not args.no_progress)
    emit(args, _result_doc(study, result), _result_text(study, result))
    return 130 if result.status == "interrupted" else 0


def _status(args) -> int:
    from calib.stored import study_status

    _quiet_optuna()
    status = study_status(args.storage, args.name)
    text = "\n".join(f"{d['study']}: {d['n_evaluations']}/{d['budget_n_trials']} evaluations "
                     f"({d['n_failed_evaluations']} failed, {d['n_interrupted']} interrupted, {d['n_running']} running), "
                     f"best cost {d['best_cost'] if d['best_cost'] is None else format(d['best_cost'], '.6g')}, "
                     f"method {d['method']}" for d in status.studies) or "no studies"
    emit(args, status, text)
    return 0


def _list(args) -> int:
    from calib.stored import list_studies

    _quiet_optuna()
    listed = list_studies(args.storage)
    emit(args, listed,
         "\n".join(f"{r['study']}  ({r['n_trials']} trials, {r['method']})" for r in listed.studies) or "no studies")
    return 0


def _compare(args) -> int:
    from calib.stored import compare_stored

    _quiet_optuna()
    c = compare_stored(args.name, args.storage, args.against)
    labels = [lab for lab in c.labels if lab not in ("nominal", "calibrated")]
    width = max([14] + [len(r["path"]) for r in c.parameters])
    lines = [f"{'parameter':{width}s} {'unit (SI)':14s} {'nominal':>12s} {'calibrated':>12s} {'ratio':>8s} {'change %':>9s}"
             + "".join(f" {lab:>16s} {'ratio':>8s} {'change %':>9s}" for lab in labels)]
    for r in c.parameters:
        lines.append(f"{r['path']:{width}s} {r['unit']:14s} {r['nominal']:12.5g} {r['calibrated']:12.5g} {r['ratio']:8.4f} "
                     f"{r['change_percent']:9.2f}" + "".join(f" {r[lab]:16.5g} {r[f'{lab}_ratio']:8.4f} "
                                                            f"{r[f'{lab}_change_percent']:9.2f}" for lab in labels))
    lines.append("")
    lines.append(f"{'target':28s} {'target':>12s} {'sigma':>10s}" + "".join(f" {lab:>16s}" for lab in c.labels))
    for r in c.targets:
        vals = "".join(f" {'failed' if r[f'value_{lab}'] is None else format(r[f'value_{lab}'], '16.5g'):>16s}"
                       for lab in c.labels)
        lines.append(f"{r['name']:28s} {r['target']:12.5g} {r['uncertainty']:10.3g}{vals}")
    emit(args, {"study": args.name, **c.to_dict()}, "\n".join(lines))
    return 0


def _sensitivity(args) -> int:
    from calib.sensitivity.study import study_sensitivity
    from calib.study_spec import read_study_file

    _check_positive(args.samples, "--samples")
    _check_positive(args.workers, "--workers")
    spec = read_study_file(args.study_file)
    if args.method == "local" and args.at != "nominal":
        _quiet_optuna()
    sens = study_sensitivity(spec, args.method, samples=args.samples, seed=args.seed, at=args.at, storage=args.storage,
                             workers=args.workers)
    res = sens.result
    w = max([14] + [len(p) + 1 for p in res.paths])
    if args.method == "local":
        lines = [f"local sensitivity of {spec.name} at {sens.at}: rank {res.rank}/{len(res.paths)}, "
                 f"condition number {res.condition_number:.4g}",
                 "singular values: " + ", ".join(f"{s:.4g}" for s in res.singular_values),
                 "not determined by the targets: " + (", ".join(res.undetermined) or "none")]
        lines += [f"  null direction: {d}" for d in res.null_directions]
        lines.append("normalized sensitivity p/f df/dp:")
        lines.append(" " * 28 + "".join(f"{p:>{w}s}" for p in res.paths))
        for name, row in zip(res.targets, res.sensitivity):
            lines.append(f"{name:28s}" + "".join(f"{v:{w}.4f}" if math.isfinite(v) else f"{'nan':>{w}s}" for v in row))
        lines += [f"collinearity {'+'.join(k)}: {g:.4g}" for k, g in res.collinearity[:5]]
        lines += [c["statement"] for c in sens.claims]
    elif args.method == "morris":
        lines = [f"Morris mu* ({res.n_evaluations} evaluations, {res.n_failed} failed):",
                 " " * 28 + "".join(f"{p:>{w}s}" for p in res.paths)]
        lines += [f"{n:28s}" + "".join(f"{v:{w}.4g}" for v in row) for n, row in zip(res.targets, res.mu_star)]
    else:
        lines = [f"Sobol total indices ST ({res.n_base} base samples, {res.n_evaluations} evaluations, {res.n_failed} "
                 f"failed, {res.wall_s:.0f} s), each +- its bootstrap 95 % half-width:",
                 " " * 28 + "".join(f"{p:>{w}s}" for p in res.paths)]
        lines += [f"{n:28s}" + "".join(f"{v:{w}.3f}" for v in row) for n, row in zip(res.targets, res.ST)]
        lines += [f"{n + ' +-':28s}" + "".join(f"{v:{w}.3f}" for v in row) for n, row in zip(res.targets, res.ST_conf)]
        lines += [f"largest change of ST from {res.n_base // 2} to {res.n_base} base samples: "
                  + ", ".join(f"{n} {c:.3f}" for n, c in zip(res.targets, res.convergence))]
    emit(args, sens.to_dict(), "\n".join(lines))
    return 0


def _report(args) -> int:
    from calib.stored import write_stored_report

    _quiet_optuna()
    files = write_stored_report(args.name, args.storage, args.out)
    emit(args, {"study": args.name, "html": files.html, "markdown": files.markdown, "data_json": files.data,
                "figures": list(files.figures)}, f"wrote {files.html}, {files.markdown} and {files.data}")
    return 0
