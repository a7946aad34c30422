"""Root location shared by the event-driven solvers (single contact and the rig's several pads)."""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def locate_crossing(v_of_t, t0: float, t1: float) -> float:
    """Zero of ``v_of_t`` in ``[t0, t1]`` for a velocity that is monotone there.

    A segment that ends at an extremum of ``v_rel`` is monotone, so the root is unique (the shallow
    re-stick rule of :mod:`model.solve.event_driven`). Returns ``t1`` if there is no sign change.
    """
    a, b = v_of_t(t0), v_of_t(t1)
    if a == 0:
        return t0
    if np.sign(a) == np.sign(b):
        return t1
    return brentq(v_of_t, t0, t1, xtol=1e-15, rtol=1e-15)
