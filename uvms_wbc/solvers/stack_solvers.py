"""The three stack solvers, chosen by name as a QP back-end is: ``owbc`` (:class:`WeightedStack`), ``hwbc``
(:class:`DirectStack`) and ``cwbc`` (:class:`TransitionStack`).

Each takes the same requests (``add``, ``remove``, ``swap``, each with a duration and a start time), is stepped
the same way (``step(t, levels_by_name)``) and returns the same :class:`SolveResult`; only how a request takes
effect and how a stack is solved differ.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from uvms_wbc.solvers.activation import Activation
from uvms_wbc.solvers.direct_stack import DirectStack
from uvms_wbc.solvers.exceptions import SolverOptionError
from uvms_wbc.solvers.hierarchical import Bounds
from uvms_wbc.solvers.transition_stack import TransitionStack
from uvms_wbc.solvers.weighted_stack import WeightedStack

StackSolver = WeightedStack | DirectStack | TransitionStack
"""Any of the three (they share :class:`~uvms_wbc.solvers.stack_requests.QueuedStack`'s requests)."""

STACK_SOLVERS: dict[str, type[StackSolver]] = {"owbc": WeightedStack, "hwbc": DirectStack, "cwbc": TransitionStack}
"""The stack solvers by name: weighted (OWBC), strict with direct switches (HWBC), strict with continuous
transitions (CWBC)."""


def make_stack_solver(kind: str, names: Sequence[str], n: int, bounds: Bounds = None, *,
                      weights: Mapping[str, float] | None = None, activation: str | Activation = "cosine",
                      **solver_options: Any) -> StackSolver:
    """The stack solver called ``kind`` on the stack ``names`` (highest first) of ``n`` variables.

    ``weights`` (by level name) are the weighted solver's and ``activation`` the continuous one's; each
    solver is given what it uses. ``solver_options`` go to the solver underneath (tolerances, ``max_iter``,
    ``on_failure``, ...)."""
    cls = STACK_SOLVERS.get(kind)
    if cls is None:
        raise SolverOptionError(f"unknown stack solver {kind!r} (choose from {', '.join(STACK_SOLVERS)})")
    return cls.configured(names, n, bounds, weights=weights, activation=activation, **solver_options)
