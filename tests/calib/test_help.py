"""--help: an example per command, no reStructuredText markup; --version (issue 13 item 8)."""
from __future__ import annotations

import argparse
import shlex

import pytest


def _leaves(parser, path=""):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for action in subs:
        for name, child in action.choices.items():
            yield from _leaves(child, f"{path} {name}".strip())


@pytest.fixture(scope="module")
def parser():
    import importlib.util

    import calib.cli as c

    present = tuple(m for m in c.COMMAND_MODULES if importlib.util.find_spec(m) is not None)
    saved, c.COMMAND_MODULES = c.COMMAND_MODULES, present
    try:
        yield c.build_parser()
    finally:
        c.COMMAND_MODULES = saved


def test_every_command_has_examples_that_parse_and_no_markup(parser):
    leaves = dict(_leaves(parser))
    assert {"study export", "data import", "data frf", "compare", "report", "modes", "simulate"} <= set(leaves)
    for path, sub in leaves.items():
        text = sub.format_help()
        assert "examples:" in text, path
        assert "``" not in text and ":func:" not in text and ":mod:" not in text, path
        examples = [line.strip() for line in text.split("examples:", 1)[1].splitlines() if line.strip().startswith("calib ")]
        assert examples, path
        for line in examples:
            parser.parse_args(shlex.split(line)[1:])      # raises SystemExit on a bad example


def test_version(cli):
    with pytest.raises(SystemExit) as done:
        import calib.cli as c

        c.build_parser().parse_args(["--version"])
    assert done.value.code == 0
