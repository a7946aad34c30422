"""Values given on the command line, shared by the commands: quantities with units,
``--parameters FILE|STUDY`` and ``--set PATH=VALUE`` rig parameter overrides."""
from __future__ import annotations

from core.errors import InputError


def quantity(text, unit: str, element: str) -> float:
    """A quantity from the command line: '8 bar', '8bar' or a bare number in ``unit`` (SI)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        from core.units import to_si

        return to_si(text, unit, element=element)


def rig_overrides(items: list[str]) -> dict[str, float | str]:
    """``--set PATH=VALUE`` items as {path: value}: a bare number stays a number (refused for a
    dimensional path unless ``--si``, :func:`calib.rig_inputs.override_si`), text keeps its unit."""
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
    p.add_argument("--si", action="store_true", help="a bare --set number of a quantity is SI (N/m, N*s/m, ...)")
    p.add_argument("--storage", help="SQLAlchemy URL of the study named by --parameters "
                                     "(default $CALIB_STORAGE or sqlite:///out/studies.db)")


def echo_applied(applied) -> list[str]:
    """Text lines echoing every value a rig run applied (rows of :class:`calib.rig_inputs.RigInputs`),
    grouped by where they came from."""
    lines, origin = [], None
    for r in applied:
        if r["origin"] != origin:
            origin = r["origin"]
            lines.append(f"applied {origin}:")
        lines.append(f"  {r['path']} = {r['value']} (rig file {r['was']})")
    return lines


def output_path(path, element: str, kind: str = "folder"):
    """Refuse, before any work, an output ``path`` that cannot be created (see :mod:`core.outputs`)."""
    from core.outputs import check_output_path

    if path is not None:
        check_output_path(path, element, kind)
    return path


def positive_quantity(text, unit: str, element: str) -> float:
    """:func:`quantity` that must be > 0 (checked before the unit is suggested, so the fix is valid)."""
    try:
        bare = float(text)
    except (TypeError, ValueError):
        bare = None
    if bare is not None and not bare > 0:
        raise InputError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"')
    value = quantity(text, unit, element)
    if not value > 0:
        raise InputError(element, f"must be > 0 {unit}", text, f'give a positive value, e.g. "1 {unit}"')
    return value


def add_scheduler_option(parser, what: str) -> None:
    """``--scheduler ADDRESS``: run ``what`` on a dask.distributed cluster (:mod:`calib.executor`)."""
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help=f"run {what} on the workers of this dask scheduler (e.g. tcp://10.0.0.5:8786; default "
                             f"$CALIB_SCHEDULER, else local processes; 'local' forces local; README: 'Many machines, "
                             f"independent jobs'); the result is the same")
