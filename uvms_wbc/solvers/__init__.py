"""Solvers: weighted (OWBC), strict hierarchical (HWBC) and continuous transitions (CWBC)."""

from uvms_wbc.solvers.diagnostics import Diagnostics, LevelReport, SolveResult
from uvms_wbc.solvers.exceptions import (
    ActivationError,
    BoundsOrderError,
    IterationLimitError,
    SolverError,
    StackError,
    UnknownLevelError,
)
from uvms_wbc.solvers.hierarchical import HierarchicalSolver, solve_hierarchy
from uvms_wbc.solvers.level import Level

__all__ = [
    "ActivationError",
    "BoundsOrderError",
    "Diagnostics",
    "HierarchicalSolver",
    "IterationLimitError",
    "Level",
    "LevelReport",
    "SolveResult",
    "SolverError",
    "StackError",
    "UnknownLevelError",
    "solve_hierarchy",
]
