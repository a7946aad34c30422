"""``calib diagnose DATASET...``: where the sim-to-real gap lies, which unmodelled effect causes it, how far it shrinks."""
from __future__ import annotations

from calib.common.baseline import BASELINE
from calib.commands._options import emit
from calib.commands._options import add_output, add_rig_value_options, add_scheduler_option, integer, rig_selection
from calib.common.limits import MAX_WORKERS, MAX_WORKERS_WHY


def register(subparsers) -> None:
    p = subparsers.add_parser("diagnose", help="sim-to-real gap diagnosis of rig datasets against a rig model",
                              description=__doc__.splitlines()[0])
    p.add_argument("datasets", nargs="*", metavar="DATASET", help="dataset directories, one operating condition each")
    p.add_argument("--targets", metavar="FILE", help="published numbers instead of datasets (a target file without "
                   "conditions, e.g. targets/rig_4mms_8bar.toml): the diagnosis of calib.gap.three_numbers")
    p.add_argument("--use", nargs="+", metavar="NAME", help="with --targets: the targets to use (default all)")
    p.add_argument("--rig", default=BASELINE.rig, help=f"rig TOML path or packaged rig name (default {BASELINE.rig})")
    add_rig_value_options(p, BASELINE.bushings)
    p.add_argument("--friction", default=BASELINE.friction, choices=("adams", "switch"),
                   help=f"friction law of the model's runs (default {BASELINE.friction}, the baseline of calib.common.baseline)")
    p.add_argument("--holdout", nargs="+", default=[], metavar="DATASET", help="held-out datasets (not fitted)")
    p.add_argument("--candidates", nargs="+", metavar="NAME", help="candidate effects (default: all of the rig's)")
    p.add_argument("--workers", type=integer(1, MAX_WORKERS, MAX_WORKERS_WHY),
                   help="local simulation processes (default 2 on >= 2 cores)")
    add_scheduler_option(p, "the simulations")
    p.add_argument("--replicates", type=int, default=3, help="runs per condition for the model's spread (>= 2)")
    p.add_argument("--pairs", action="store_true", help="also try two effects together (forward selection of a "
                   "second effect, calib.gap.pairs; experimental, about doubles the run)")
    add_output(p, "--report", metavar="DIR", help="write the HTML report with its PNG figures to DIR")
    add_output(p, "--emit-study", kind="file", suffix=".toml", metavar="FILE.toml",
               help="write the recalibration study: the effect found added to the rig, its parameters and the "
                    "bushings the data identify freed, the datasets' features as targets (calib/tasks/emit_study.py); "
                    "run it with calib study run FILE.toml")
    p.add_argument("--json", action="store_true", help="print one JSON document (SI values)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars on stderr")
    p.set_defaults(func=run)


def run(args) -> int:
    from calib.gap.diagnose import DiagnosisSettings, diagnose
    from calib.gap.text import summary_text
    from core.errors import InputError

    if args.targets is not None:
        if args.datasets or args.holdout or args.report:
            raise InputError("--targets", "excludes DATASET, --holdout and --report (published numbers, no data)",
                             args.datasets or args.holdout or args.report, "give either datasets or --targets")
        from calib.gap.three_numbers import diagnose_targets, targets_text

        res = diagnose_targets(args.targets, selection=rig_selection(args), friction=args.friction,
                               candidates=args.candidates, use=args.use, replicates=args.replicates,
                               progress=not args.no_progress)
        emit(args, res.to_dict(), targets_text(res))
        return 0
    if not args.datasets:
        raise InputError("calib diagnose", "needs DATASET... (one per operating condition) or --targets FILE", None,
                         "give the measured datasets")
    if args.use:
        raise InputError("--use", "selects targets of --targets", args.use, "drop --use or give --targets FILE")
    if args.replicates < 2:
        raise InputError("--replicates", "must be >= 2 (the model's spread needs two runs)", args.replicates,
                         "use 3")
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", "must be >= 1", args.workers, "use 1 or 2")
    selection = rig_selection(args)
    stated = state_baseline(args, selection)
    result = diagnose(args.datasets, selection=selection, friction=args.friction, holdout=args.holdout,
                      candidates=args.candidates, workers=args.workers, progress=not args.no_progress,
                      settings=DiagnosisSettings(replicates=args.replicates, pairs=args.pairs), report=args.report,
                      scheduler=args.scheduler)
    doc = {**result.to_dict(), **stated}
    text = summary_text(result)
    if args.emit_study:
        from calib.tasks.emit_study import emit_study
        from calib.common.progress import stderr_progress

        made = emit_study(doc, args.emit_study, parameters=args.parameters, storage=args.storage,
                          progress=None if args.no_progress else stderr_progress())
        doc["emitted_study"] = made.to_dict()
        text += "\n" + "\n".join(emitted_lines(made))
    emit(args, doc, text)
    return 0


def emitted_lines(made) -> list[str]:
    """What ``--emit-study`` wrote, for people."""
    ratio = dict(zip(made.identifiability.paths, made.identifiability.ratio)) if made.identifiability else {}
    lines = [f"wrote {made.path} (study '{made.name}') and its targets {made.targets_path}: effects "
             + (", ".join(e["effect"] for e in made.effects) or "none") + f" ({made.source})",
             "  freed: " + ", ".join(f"{p} (posterior/prior sd {ratio.get(p, float('nan')):.2f})" for p in made.freed)]
    if made.reverted:
        lines.append("  back to the bushing set (not identified): " + ", ".join(made.reverted))
    if made.left_out:
        lines.append("  left out of the targets (a measured mode the model has no simulated mode for): "
                     + "; ".join(f"{n} ({why})" for n, why in made.left_out.items()))
    lines.append(f"next: calib study run {made.path}" + ("" if made.path.endswith(".toml") else ""))
    return lines


def state_baseline(args, selection) -> dict:
    """The baseline a diagnosis uses, said before it starts (text: on stdout first; ``--json``: the
    ``baseline`` object), and a one-line warning on stderr per dataset whose provenance names another
    model setting (:func:`calib.common.baseline.provenance_warnings`). The inputs are checked first (bad input
    prints nothing on stdout). Returns ``{"baseline", "warnings"}``."""
    import sys

    from calib.common.baseline import provenance_warnings
    from calib.gap.candidates import select_candidates
    from calib.gap.inputs import check_conditions, load_baseline, load_measurements

    b = load_baseline(selection, args.friction)
    train = load_measurements(args.datasets, b.spec)
    hold = load_measurements(args.holdout, b.spec, holdout=True)
    check_conditions(train, hold)
    select_candidates(b.spec, args.candidates)
    record = {**b.describe(), "defaults": BASELINE.to_dict(),
              "differs_from_defaults": [k for k, v in (("rig", b.rig), ("bushings", b.bushings),
                                                       ("friction", b.friction))
                                        if not _same(k, v, getattr(BASELINE, k))] + (["parameters"] if b.overrides else [])}
    warnings = provenance_warnings({m.path: m.dataset.provenance for m in train + hold}, rig=b.rig,
                                   bushings=b.bushings, friction=b.friction, cutoff_hz=BASELINE.cutoff_hz)
    if not getattr(args, "json", False):
        print("\n".join(baseline_lines(b)), flush=True)
    for w in warnings:
        print(f"calib: warning: {w}", file=sys.stderr, flush=True)
    return {"baseline": record, "warnings": warnings}


def _same(key: str, a: str, b: str) -> bool:
    if key != "rig":
        return a == b
    from pathlib import Path

    from model.rig.spec.load import resolve_rig

    return Path(resolve_rig(a)).resolve() == Path(resolve_rig(b)).resolve()


def baseline_lines(b) -> list[str]:
    """The baseline block printed first: the model setting, what is applied on top, what stays free."""
    import math
    from pathlib import Path

    from calib.gap.inputs import CALIBRATED_PRIOR

    sets = {"nominal": " (Table 5.4)", "thesis-calibrated": " (Table 6.2)"}
    lines = [f"baseline: rig {Path(b.rig).name}, bushings {b.bushings}{sets.get(b.bushings, '')}, friction {b.friction}, "
             f"cut-off {BASELINE.cutoff_hz:g} Hz; {b.source}"]
    if b.calibrated:
        shown = ", ".join(b.calibrated[:6]) + (f" and {len(b.calibrated) - 6} more" if len(b.calibrated) > 6 else "")
        lines.append(f"  calibrated (free in every fit, +-{math.expm1(CALIBRATED_PRIOR):.0%} toward their values): {shown}")
    lines.append(f"  (defaults, calib/common/baseline.py: {BASELINE.text()})")
    return lines
