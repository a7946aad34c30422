"""Checks of a problem before any trial runs: targets the model cannot be compared with at the start.

A model may say which of its targets it has nothing to compare with at given values (an optional
``unmatched_targets(values) -> {feature key: reason}``; the rig model: a measured mode with no
simulated mode within the matching factor, :mod:`calib.models.rig_dataset`). Such a target fails
every evaluation near the start, so a study would record nothing but failures; it is refused when the
study is set up, naming the targets, the rule and what to do.
"""
from __future__ import annotations

from calib.problem.objective import Problem
from core.errors import InputError


def unmatched_targets(problem: Problem, values: dict | None = None) -> dict:
    """{target name: reason} of ``problem``'s targets its model cannot be compared with at ``values``
    ({path: SI}, default the free parameters' nominal values: where a study starts)."""
    check = getattr(problem.model, "unmatched_targets", None)
    if check is None:
        return {}
    found = check(problem.space.nominal() if values is None else values)
    return {n: found[f] for n, f in zip(problem.targets.names, problem.targets.features) if f in found}


def check_targets(problem: Problem, source: str | None = None) -> None:
    """Raise one :class:`InputError` naming every target of ``problem`` its model cannot be compared
    with at the study's start (:func:`unmatched_targets`); nothing when all can."""
    bad = unmatched_targets(problem)
    if not bad:
        return
    names = list(bad)
    first = names[0]
    more = f" (and {len(names) - 1} more: {names[1:]})" if len(names) > 1 else ""
    raise InputError(f"target '{first}'{more}", "must have a model mode to compare with at the study's start",
                     bad[first], f"remove {'them' if more else 'it'} from [targets] use (a mode the model lacks: "
                     f"`calib diagnose` looks for the effect that would add it), or start the study from values "
                     f"where the model has the mode", source)
