"""``calib diagnose DATASET...``: where the sim-to-real gap lies, which unmodelled effect causes it, how far it shrinks."""
from __future__ import annotations

from calib.cli import emit
from calib.commands._options import add_output, add_rig_value_options, add_scheduler_option, integer, rig_overrides
from calib.limits import MAX_WORKERS, MAX_WORKERS_WHY


def register(subparsers) -> None:
    p = subparsers.add_parser("diagnose", help="sim-to-real gap diagnosis of rig datasets against a rig model",
                              description=__doc__.splitlines()[0])
    p.add_argument("datasets", nargs="*", metavar="DATASET", help="dataset directories, one operating condition each")
    p.add_argument("--targets", metavar="FILE", help="published numbers instead of datasets (a target file without "
                   "conditions, e.g. targets/rig_4mms_8bar.toml): the diagnosis of calib.gap.three_numbers")
    p.add_argument("--use", nargs="+", metavar="NAME", help="with --targets: the targets to use (default all)")
    p.add_argument("--rig", default="thesis", help="rig TOML path or packaged rig name (default thesis)")
    add_rig_value_options(p, "nominal")
    p.add_argument("--friction", default="switch", choices=("adams", "switch"),
                   help="friction law of the model's runs (default switch: the exact closed-form path)")
    p.add_argument("--holdout", nargs="+", default=[], metavar="DATASET", help="held-out datasets (not fitted)")
    p.add_argument("--candidates", nargs="+", metavar="NAME", help="candidate effects (default: all of the rig's)")
    p.add_argument("--workers", type=integer(1, MAX_WORKERS, MAX_WORKERS_WHY),
                   help="local simulation processes (default 2 on >= 2 cores)")
    add_scheduler_option(p, "the simulations")
    p.add_argument("--replicates", type=int, default=3, help="runs per condition for the model's spread (>= 2)")
    add_output(p, "--report", metavar="DIR", help="write the HTML report with its PNG figures to DIR")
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

        res = diagnose_targets(args.targets, rig=args.rig, bushings=args.bushings, parameters=args.parameters,
                               friction=args.friction, candidates=args.candidates, use=args.use,
                               replicates=args.replicates, progress=not args.no_progress, storage=args.storage,
                               overrides=rig_overrides(args.overrides), si=args.si)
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
    result = diagnose(args.datasets, rig=args.rig, bushings=args.bushings, parameters=args.parameters,
                      friction=args.friction, holdout=args.holdout, candidates=args.candidates, workers=args.workers,
                      progress=not args.no_progress, settings=DiagnosisSettings(replicates=args.replicates),
                      report=args.report, storage=args.storage, overrides=rig_overrides(args.overrides), si=args.si,
                      scheduler=args.scheduler)
    emit(args, result.to_dict(), summary_text(result))
    return 0
