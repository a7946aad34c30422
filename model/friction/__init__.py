"""Friction laws (see :mod:`model.friction.laws`)."""
from model.friction.laws import (
    FRICTION_LAWS,
    AdamsStepLaw,
    ExponentialLaw,
    GaussianStribeckLaw,
    LuGreLaw,
    SwitchLaw,
    adams_step,
)

__all__ = ["FRICTION_LAWS", "AdamsStepLaw", "ExponentialLaw", "GaussianStribeckLaw", "LuGreLaw",
           "SwitchLaw", "adams_step"]
