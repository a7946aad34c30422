"""Everything around the model: signal features, targets, studies, optimizers, reports."""
from core.errors import CalibError, EvaluationFailure, InputError, UnitError

__all__ = ["CalibError", "EvaluationFailure", "InputError", "UnitError"]
