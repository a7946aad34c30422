"""Everything around the model: rig data, targets, studies, optimizers, storage, sensitivity, reports, the CLI."""
from core.errors import CalibError, EvaluationFailure, InputError, UnitError

__all__ = ["CalibError", "EvaluationFailure", "InputError", "UnitError"]
