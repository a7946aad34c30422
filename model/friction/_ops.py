"""Array operations for numpy arrays and casadi expressions alike.

A friction law written with :func:`ops_for` works on floats, numpy arrays (vectorised) and casadi
SX/MX symbols, so the same law can be used in a scipy right-hand side or a casadi integrator.
"""
from __future__ import annotations

import numpy as np


class _NumpyOps:
    exp = staticmethod(np.exp)
    abs = staticmethod(np.abs)
    sign = staticmethod(np.sign)
    tanh = staticmethod(np.tanh)
    sqrt = staticmethod(np.sqrt)
    sin = staticmethod(np.sin)

    @staticmethod
    def where(cond, a, b):
        return np.where(cond, a, b)

    @staticmethod
    def asarray(v):
        return np.asarray(v, dtype=float)

    @staticmethod
    def stack(items):
        return np.array([float(v) for v in items])


class _CasadiOps:
    def __init__(self):
        import casadi as ca

        self.exp, self.abs, self.sign, self.tanh, self.sqrt = ca.exp, ca.fabs, ca.sign, ca.tanh, ca.sqrt
        self.sin = ca.sin
        self._ca = ca

    def where(self, cond, a, b):
        return self._ca.if_else(cond, a, b)

    @staticmethod
    def asarray(v):
        return v

    def stack(self, items):
        return self._ca.vertcat(*items)


_NUMPY = _NumpyOps()
_CASADI = None


def is_symbolic(v) -> bool:
    return type(v).__module__.split(".")[0] == "casadi"


def ops_for(*values):
    """Return the operation set fitting ``values`` (casadi if any of them is a casadi object)."""
    global _CASADI
    if any(is_symbolic(v) for v in values):
        if _CASADI is None:
            _CASADI = _CasadiOps()
        return _CASADI
    return _NUMPY
