"""The ``calib`` command line: one front door, one sub-command module per job.

Each module in :data:`COMMAND_MODULES` exposes ``register(subparsers)``; the parser it adds sets
``func(args) -> int``. A :class:`~core.errors.CalibError` becomes one line on stderr and exit 2.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys

from core.errors import CalibError

COMMAND_MODULES = (
    "calib.commands.reference",
    "calib.commands.stability",
    "calib.commands.data",
    "calib.commands.rig",
    "calib.commands.study",
    "calib.commands.simulate",
)


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line (argparse prints the usage block first)."""

    def error(self, message: str):
        self.exit(2, f"calib: error: {self.prog}: {message}; see '{self.prog} --help'\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="calib", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def emit(args: argparse.Namespace, document, text: str) -> None:
    """Print ``document`` as one JSON document when ``--json`` was given, else ``text``.

    ``document`` goes through :func:`calib.jsonout.to_json_ready` (numpy values, NaN -> null, dataclasses).
    """
    if getattr(args, "json", False):
        from calib.jsonout import to_json_ready

        print(json.dumps(to_json_ready(document), indent=2))
    else:
        print(text)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return 2 if exc.code else 0
    try:
        return int(args.func(args) or 0)
    except CalibError as exc:
        print(f"calib: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("calib: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
