"""Values given on the command line, shared by the commands: quantities with units,
``--parameters FILE|STUDY`` and ``--set PATH=VALUE`` rig parameter overrides, output options."""
from __future__ import annotations

import argparse
import json

from calib.inputs.quantity_options import option_quantity
from core.errors import InputError


def quantity(text, unit: str, element: str, si: bool | None = None) -> float:
    """A quantity from the command line: '8 bar', '8bar'; a bare number only where it cannot be misread
    (Hz, s, dimensionless) or with ``--si`` (``si``: the option's value, None if the command has none),
    see :mod:`calib.inputs.quantity_options`."""
    return option_quantity(text, unit, element, si=si)


def rig_overrides(items: list[str]) -> dict[str, float | str]:
    """``--set PATH=VALUE`` items as {path: value}: a bare number stays a number (refused for a
    dimensional path unless ``--si``, :func:`calib.inputs.rig_inputs.override_si`), text keeps its unit."""
    out = {}
    for item in items:
        path, sep, value = item.partition("=")
        if not sep or not path.strip() or not value.strip():
            raise InputError("--set", "must be PATH=VALUE", item, 'write e.g. --set bushing.B3.k.z="900 N/mm"')
        value = value.strip().strip("'\"")
        try:
            out[path.strip()] = float(value)
        except ValueError:
            out[path.strip()] = value
    return out


def rig_selection(args):
    """The :class:`calib.inputs.rig_inputs.RigSelection` of a command's ``rig`` argument and its
    :func:`add_rig_value_options`, built once here and handed to the task."""
    from calib.inputs.rig_inputs import RigSelection

    return RigSelection(args.rig, args.bushings, args.parameters, rig_overrides(args.overrides), args.si, args.storage)


def add_rig_value_options(p, default_bushings: str) -> None:
    """``--bushings``, ``--parameters``, ``--set``, ``--si`` and ``--storage`` of the commands that run a rig."""
    p.add_argument("--bushings", default=None,
                   help=f"bushing set of the rig file: nominal | thesis-calibrated (default: the parameter set's, "
                        f"else {default_bushings})")
    p.add_argument("--parameters", metavar="FILE|STUDY",
                   help="parameter set to apply: a file written by 'calib study export', or a stored study's name "
                        "(its best trial)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help='parameter override with its unit, repeatable, applied after --parameters '
                        '(e.g. --set bushing.B4.k.y="600 N/mm")')
    p.add_argument("--si", action="store_true",
                   help="a bare number of a quantity (--set, --pressure, --speed, ...) is SI (N/m, Pa, m/s, ...)")
    p.add_argument("--storage", help="SQLAlchemy URL of the study named by --parameters "
                                     "(default $CALIB_STORAGE or sqlite:///out/studies.db)")


def echo_applied(applied) -> list[str]:
    """Text lines echoing every value a rig run applied (rows of :class:`calib.inputs.rig_inputs.RigInputs`),
    grouped by where they came from."""
    lines, origin = [], None
    for r in applied:
        if r["origin"] != origin:
            origin = r["origin"]
            lines.append(f"applied {origin}:")
        lines.append(f"  {r['path']} = {r['value_text']} (rig file {r['was_text']})")
    return lines


def integer(minimum: int, maximum: int | None = None, why: str = ""):
    """An argparse ``type`` for a count or seed: an integer in [``minimum``, ``maximum``]; ``why`` gives
    the reason of the maximum (:mod:`calib.common.limits`). Out of range is argparse's one-line usage error."""
    import argparse

    def parse(text):
        value = int(text)   # not an integer: argparse's "invalid int value"
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum} ({why}), got {value:.4g}" if value > 1e15
                                             else f"must be <= {maximum} ({why}), got {value}")
        return value
    parse.__name__ = "int"
    return parse


def seed_option():
    """argparse ``type`` of a ``--seed``: 0 .. 2**32 - 1."""
    from calib.common.limits import MAX_SEED, MAX_SEED_WHY

    return integer(0, MAX_SEED, MAX_SEED_WHY)


def add_output(parser, flag: str, *, kind: str = "folder", suffix: str | None = None, **kwargs):
    """``parser.add_argument(flag, **kwargs)`` for an option that names a file or folder to write,
    declared as a :class:`core.outputs.OutputOption`: :func:`check_outputs` (called by the CLI before
    any command runs) refuses a path that cannot be written, so no command can forget the check."""
    from core.outputs import OutputOption

    action = parser.add_argument(flag, **kwargs)
    declared = tuple(parser.get_default("outputs") or ())
    parser.set_defaults(outputs=declared + (OutputOption(action.dest, flag, kind, suffix),))
    return action


def check_outputs(args) -> None:
    """Check every output option the command declared (:func:`add_output`), before any work."""
    for option in getattr(args, "outputs", ()):
        option.check(getattr(args, option.dest, None))


def positive_quantity(text, unit: str, element: str, si: bool | None = None) -> float:
    """:func:`quantity` that must be > 0 (checked before the unit is suggested, so the fix is valid)."""
    return option_quantity(text, unit, element, si=si, positive=True)


def add_scheduler_option(parser, what: str) -> None:
    """``--scheduler ADDRESS``: run ``what`` on a dask.distributed cluster (:mod:`calib.common.executor`)."""
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help=f"run {what} on the workers of this dask scheduler (e.g. tcp://10.0.0.5:8786; default "
                             f"$CALIB_SCHEDULER, else local processes; 'local' forces local; README: 'Many machines, "
                             f"independent jobs'); the result is the same")


def emit(args: argparse.Namespace, document, text: str) -> None:
    """Print ``document`` as one JSON document when ``--json`` was given, else ``text``.

    ``document`` goes through :func:`calib.present.jsonout.to_json_ready` (numpy values, NaN -> null, dataclasses).
    """
    if getattr(args, "json", False):
        from calib.present.jsonout import to_json_ready

        print(json.dumps(to_json_ready(document), indent=2))
    else:
        print(text)
