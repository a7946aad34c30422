"""Sensitivity and identifiability, one module per method with the same signature:
``local.analyze(problem, ...)``, ``morris.analyze(problem, ...)``, ``sobol.analyze(problem, ...)``."""
from calib.sensitivity import local, morris, sobol

METHODS = {"local": local.analyze, "morris": morris.analyze, "sobol": sobol.analyze}

__all__ = ["METHODS", "local", "morris", "sobol"]
