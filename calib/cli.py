"""The ``calib`` command line: one front door, one sub-command module per job.

Each module in :data:`COMMAND_MODULES` exposes ``register(subparsers)``; the parser it adds sets
``func(args) -> int``. A :class:`~core.errors.CalibError` becomes one line on stderr and exit 2, and
so does a database error (classified by :mod:`calib.study.storage_faults`: corrupt, full, locked, read-only,
gone, unreachable).
"""
from __future__ import annotations

import argparse
import importlib
import re
import sys

from core.errors import CalibError

COMMAND_MODULES = (
    "calib.commands.reference",
    "calib.commands.stability",
    "calib.commands.data",
    "calib.commands.rig",
    "calib.commands.study",
    "calib.commands.simulate",
    "calib.commands.diagnose",
)


# An example per command, shown by --help (a command module may set its own epilog instead).
EXAMPLES = {
    "reference": ['calib reference sdof --friction switch', 'calib reference 3dof --set k3="6000 N/mm" --plot out/ref'],
    "stability": ['calib stability sdof --sweep k --from "5 N/mm" --to "40 N/mm"', "calib stability 3dof --plot out/stab"],
    "data show": ["calib data show data/run1 --partial --plot out/run1"],
    "data spectrum": ['calib data spectrum data/run1 --channel a1z --t-start 4 --t-end 5.8'],
    "data generate": ["calib data generate --synthetic --out data/synthetic",
                      "calib data generate thesis --parameters calibrated.toml --duration 3s --out data/sim",
                      'calib data generate thesis --pressure "10 bar" --effect "kind=added_mass, name=bearing, '
                      'body=knuckle.hub, mass=0.8 kg" --out data/p10bar'],
    "data targets": ["calib data targets data/p6bar data/p8bar data/p10bar --out targets/measured.toml"],
    "diagnose": ["calib diagnose data/p6bar data/p8bar data/p10bar --bushings thesis-calibrated --holdout data/p12bar",
                 "calib diagnose data/p6bar data/p8bar --parameters calibrated.toml --candidates mass@knuckle.hub "
                 "mount@JOINT_13 --report out/gap",
                 "calib diagnose --targets targets/rig_4mms_8bar.toml --bushings thesis-calibrated "
                 "--use stick_slip_frequency ods_mode_a ods_mode_b"],
    "ods": ["calib ods data/run1 --freq 25 --snap 1 --plot out/ods"],
    "wire-id": ["calib wire-id", 'calib wire-id --length "0.6 m" --json'],
    "study run": ["calib study run studies/rig_4mms_8bar.toml", "calib study run studies/three_dof_recovery.toml --n-trials 50"],
    "study resume": ["calib study resume rig_4mms_8bar", "calib study resume rig_4mms_8bar --n-trials 400"],
    "study status": ["calib study status", "calib study status rig_4mms_8bar --json"],
    "study export": ["calib study export rig_4mms_8bar --out calibrated.toml"],
    "study worker": ["calib study worker three_dof_pareto --storage postgresql://calib@dbhost/studies --workers 2"],
    "study list": ["calib study list --storage sqlite:///out/studies.db"],
    "study delete": ["calib study delete three_dof_recovery", "calib study delete old_run --storage sqlite:///out/old.db"],
    "compare": ["calib compare rig_4mms_8bar",
                "calib compare rig_4mms_8bar --parameters studies/parameter_sets/thesis_table_6_2.toml"],
    "sensitivity": ["calib sensitivity studies/rig_4mms_8bar.toml",
                    "calib sensitivity studies/rig_4mms_8bar.toml --parameters calibrated.toml",
                    "calib sensitivity studies/three_dof_recovery.toml --method morris --samples 20"],
    "report": ["calib report rig_4mms_8bar --out out/reports",
               "calib report rig_4mms_8bar --measured data/run1 --out out/reports"],
}
_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")


def _plain(text: str | None) -> str | None:
    """Help text without reStructuredText markup (``literal``, :func:`name`)."""
    if not text:
        return text
    return _ROLE.sub(lambda m: m.group(1).split(".")[-1] if m.group(1).startswith(("calib.", "model.", "core."))
                     else m.group(1), text).replace("``", "")


def _finish_help(parser: argparse.ArgumentParser, path: str = "") -> None:
    """Plain-text descriptions and helps, an examples epilog on every command."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.description = _plain(parser.description)
    if path in EXAMPLES and not parser.epilog:
        parser.epilog = "examples:\n" + "\n".join(f"  {e}" for e in EXAMPLES[path])
    for action in parser._actions:      # argparse has no public way to walk its parsers
        action.help = _plain(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                _finish_help(child, f"{path} {name}".strip())


def _version() -> str:
    """The installed version: the name of the package's ``.dist-info`` directory on sys.path (the
    wheel format fixes it as NAME-VERSION.dist-info), without importing importlib.metadata (~50 ms)."""
    import os

    prefix = "creepgroan_calib-"
    for entry in sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        for name in names:
            if name.startswith(prefix) and name.endswith(".dist-info"):
                return name[len(prefix):-len(".dist-info")]
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("creepgroan-calib")
    except PackageNotFoundError:
        return "unknown (not installed)"


class _VersionAction(argparse.Action):
    """``--version``: the installed version, looked up only when asked (importlib.metadata is ~50 ms)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"calib {_version()}")
        parser.exit()


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line (argparse prints the usage block first)."""

    def error(self, message: str):
        self.exit(2, f"calib: error: {self.prog}: {message}; see '{self.prog} --help'\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="calib", description=__doc__.splitlines()[0],
                                     epilog="Run 'calib COMMAND --help' for a command's options and examples.")
    parser.add_argument("--version", action=_VersionAction, help="show the installed version and exit")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    _finish_help(parser)
    return parser


def _storage_of(args) -> str:
    from calib.study.spec import storage_url

    try:
        return storage_url(getattr(args, "storage", None))
    except CalibError:
        return str(getattr(args, "storage", None))


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return 2 if exc.code else 0
    from core.threads import limit_this_process

    limit_this_process()    # one BLAS thread in this process and in those it starts (core/threads.py)
    try:
        from calib.commands._options import check_outputs

        check_outputs(args)   # every file or folder a command writes, before it starts
        return int(args.func(args) or 0)
    except CalibError as exc:
        print(f"calib: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:   # a database error outside a driver (read commands, reports): named in one line
        from calib.study.storage_faults import classify, is_storage_error

        if not is_storage_error(exc):
            raise
        print(f"calib: error: {classify(exc, _storage_of(args))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("calib: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
