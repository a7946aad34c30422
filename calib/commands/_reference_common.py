"""Shared by ``calib reference`` and ``calib stability``: the positional model, ``--friction`` and
``--set NAME=VALUE`` parsing (values with units) for the reference models of :mod:`calib.tasks.reference_run`."""
from __future__ import annotations

from calib.tasks.reference_names import LAWS, MODEL_NAMES, UNITS
from core.errors import InputError
from calib.inputs.quantity_options import option_quantity


def canonical(model: str, name: str) -> str:
    from dataclasses import fields

    from calib.tasks.reference_run import MODELS
    from model.reference import ThreeDofParameters
    from model.reference.models import ALIASES

    params_type = MODELS[model][0]
    key = ALIASES.get(name, name) if params_type is ThreeDofParameters else name
    known = {f.name for f in fields(params_type)}
    if key not in known:
        raise InputError(f"parameter '{name}'", f"must be one of {sorted(known)}", name,
                         f"use a parameter of the {model} model")
    return key


def quantity(model: str, name: str, text: str) -> float:
    key = canonical(model, name)
    return option_quantity(text, UNITS[key], f"parameter '{name}'")


def parse_overrides(model: str, items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InputError("--set", "must look like NAME=VALUE with a unit", item, 'write e.g. --set k3="6000 N/mm"')
        out[canonical(model, name.strip())] = quantity(model, name.strip(), value)
    return out


def add_model_arguments(parser) -> None:
    """The positional model and the ``--friction`` / ``--set`` options both reference commands take."""
    parser.add_argument("model", choices=sorted(MODEL_NAMES))
    parser.add_argument("--friction", choices=LAWS, default="regularized",
                        help="regularized (default: the thesis's law for that model), switch (event-driven), "
                             "stribeck, adams")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help='override a parameter, with its unit: --set k3="6000 N/mm"')
