"""Linear stability about steady sliding (thesis eq. 2.5, 2.9; Figs. 2.8, 2.9).

:mod:`model.stability.linear`: linearization, the quadratic eigenproblem, the negative-damping
criterion; :mod:`model.stability.bifurcation`: eigenvalues over a parameter and their crossings.
"""
from model.stability.bifurcation import BifurcationMap, RealPartCrossing, bifurcation_map, real_part_crossings
from model.stability.linear import (
    CriterionResult,
    LinearizedSystem,
    QuadraticModes,
    linearize_sliding,
    negative_damping_criterion,
    quadratic_eigenvalues,
    sliding_eigenvalues,
)

__all__ = ["BifurcationMap", "RealPartCrossing", "bifurcation_map", "real_part_crossings", "CriterionResult",
           "LinearizedSystem", "QuadraticModes", "linearize_sliding", "negative_damping_criterion",
           "quadratic_eigenvalues", "sliding_eigenvalues"]
