"""One family of exceptions for everything a user can get wrong.

A message names the element, the rule, the value received and the fix, and where it can, the
source (``file:line``). The CLI turns any :class:`CalibError` into one line on stderr and exit
code 2.
"""
from __future__ import annotations


class CalibError(Exception):
    """Base of every error caused by user input (files, parameters, options)."""


class InputError(CalibError):
    """A value, file or option that breaks a rule."""

    def __init__(self, element: str, rule: str, value: object, fix: str, source: str | None = None):
        self.element, self.rule, self.value, self.fix, self.source = element, rule, value, fix, source
        where = f" ({source})" if source else ""
        super().__init__(f"{element}{where}: {rule}, got {value!r}; {fix}")

    def __reduce__(self):
        # picklable across processes (a worker's error reaches the parent as itself, not as a broken pool)
        return (type(self), (self.element, self.rule, self.value, self.fix, self.source))


class UnitError(InputError):
    """A quantity whose unit is missing, unknown or of the wrong dimension."""


class EvaluationFailure(CalibError):
    """A model evaluation that did not produce a result (solver diverged, no stick-slip, ...).

    Inside a study this is recorded with its reason and the study goes on.
    """

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)
