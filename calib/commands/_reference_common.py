"""Shared by ``calib reference`` and ``calib stability``: the reference models, their parameters' units,
``--set NAME=VALUE`` parsing and the friction law each ``--friction`` choice means."""
from __future__ import annotations

from dataclasses import fields

from core.errors import InputError
from model.friction import AdamsStepLaw, GaussianStribeckLaw, SwitchLaw
from model.reference import (
    SDOF_CASE_A_FRICTION,
    SDOF_CASE_A_SWITCH,
    THESIS_3DOF_FRICTION,
    SdofParameters,
    ThreeDofParameters,
    sdof_system,
    three_dof_system,
)
from model.reference.models import ALIASES
from core.units import to_si

MODELS = {"sdof": (SdofParameters, sdof_system), "3dof": (ThreeDofParameters, three_dof_system)}
LAWS = ("regularized", "switch", "stribeck", "adams")
# SI unit of each reference-model parameter, for parsing the values given on the command line.
UNITS = {"v": "m/s", "m": "kg", "m1": "kg", "m2": "kg", "m3": "kg", "k": "N/m", "k1": "N/m", "k3": "N/m",
         "c1": "N*s/m", "c3": "N*s/m", "N": "N", "F_e": "N", "ramp_time": "s", "ramp_period": "s"}


def canonical(model: str, name: str) -> str:
    params_type = MODELS[model][0]
    key = ALIASES.get(name, name) if params_type is ThreeDofParameters else name
    known = {f.name for f in fields(params_type)}
    if key not in known:
        raise InputError(f"parameter '{name}'", f"must be one of {sorted(known)}", name,
                         f"use a parameter of the {model} model")
    return key


def quantity(model: str, name: str, text: str) -> float:
    key = canonical(model, name)
    return to_si(text, UNITS[key], element=f"parameter '{name}'")


def parse_overrides(model: str, items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InputError("--set", "must look like NAME=VALUE with a unit", item, 'write e.g. --set k3="6000 N/mm"')
        out[canonical(model, name.strip())] = quantity(model, name.strip(), value)
    return out


def law_for(model: str, friction: str):
    if friction == "regularized":
        return SDOF_CASE_A_FRICTION if model == "sdof" else THESIS_3DOF_FRICTION
    if friction == "switch":
        # SDOF: Case A's 0.5 -> 0.4 (section 2.2.1); 3-DOF: the code's mag = 0.402 and fr = 1.25 read as
        # mu_k = mag, mu_s = fr * mag (the regularized curve itself only peaks at 1.187 * mag)
        return SDOF_CASE_A_SWITCH if model == "sdof" else SwitchLaw(mu_s=THESIS_3DOF_FRICTION.fr * THESIS_3DOF_FRICTION.mag,
                                                                    mu_k=THESIS_3DOF_FRICTION.mag)
    return GaussianStribeckLaw() if friction == "stribeck" else AdamsStepLaw()


def add_model_arguments(parser) -> None:
    """The positional model and the ``--friction`` / ``--set`` options both reference commands take."""
    parser.add_argument("model", choices=sorted(MODELS))
    parser.add_argument("--friction", choices=LAWS, default="regularized",
                        help="regularized (default: the thesis's law for that model), switch (event-driven), "
                             "stribeck, adams")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help='override a parameter, with its unit: --set k3="6000 N/mm"')
