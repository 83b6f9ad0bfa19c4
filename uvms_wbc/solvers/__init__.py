"""Solvers for stacks of :class:`Level` (rows ``lower <= J zeta <= upper``), highest priority first.

- OWBC, one weighted QP: :func:`solve_weighted`, :class:`WeightedSolver`.
- HWBC, the strict cascade of Algorithm 1: :func:`solve_hierarchy`, :class:`HierarchicalSolver`, its settings
  as one :class:`SolverOptions` value (mirrored by the compiled ``CascadeOptions``).
- CWBC, continuous transitions (Algorithms 2 and 3): :func:`solve_insert`, :func:`solve_remove`,
  :func:`solve_swap`, :class:`ContinuousSolver`.
- Stack solvers, one protocol (``add``, ``remove``, ``swap``, ``step``) chosen by name from
  :data:`STACK_SOLVERS` (:func:`make_stack_solver`): :class:`WeightedStack` (OWBC), :class:`DirectStack` (HWBC)
  and :class:`TransitionStack` (CWBC).
- Activation profiles for ``alpha(t)``: :data:`ACTIVATIONS`, :func:`get_activation`.

The solvers know nothing of UVMSs: they take matrices and bounds.
"""

from uvms_wbc.solvers.activation import (
    ACTIVATIONS,
    cosine_ramp,
    get_activation,
    linear,
    sigmoid,
    smootherstep,
    smoothstep,
    transition_alpha,
)
from uvms_wbc.solvers.diagnostics import Diagnostics, LevelReport, SolveResult
from uvms_wbc.solvers.direct_stack import DirectStack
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
from uvms_wbc.solvers.options import SolverOptions
from uvms_wbc.solvers.stack_solvers import STACK_SOLVERS, make_stack_solver
from uvms_wbc.solvers.transition_stack import TransitionStack
from uvms_wbc.solvers.transitions import (
    ContinuousSolver,
    solve_insert,
    solve_remove,
    solve_swap,
)
from uvms_wbc.solvers.weighted import WeightedSolver, solve_weighted
from uvms_wbc.solvers.weighted_stack import WeightedStack

__all__ = [
    "ACTIVATIONS",
    "STACK_SOLVERS",
    "ActivationError",
    "BoundsOrderError",
    "ContinuousSolver",
    "Diagnostics",
    "DirectStack",
    "HierarchicalSolver",
    "IterationLimitError",
    "Level",
    "LevelReport",
    "SolveResult",
    "SolverError",
    "SolverOptions",
    "StackError",
    "TransitionStack",
    "UnknownLevelError",
    "WeightedSolver",
    "WeightedStack",
    "cosine_ramp",
    "get_activation",
    "linear",
    "make_stack_solver",
    "sigmoid",
    "smootherstep",
    "smoothstep",
    "solve_hierarchy",
    "solve_insert",
    "solve_remove",
    "solve_swap",
    "solve_weighted",
    "transition_alpha",
]
