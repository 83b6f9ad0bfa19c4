"""OWBC's stack solver: the stack's levels in one weighted QP, changes taking effect at once."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.solvers.activation import Activation
from uvms_wbc.solvers.diagnostics import SolveResult
from uvms_wbc.solvers.hierarchical import Bounds
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.stack_requests import QueuedStack
from uvms_wbc.solvers.weighted import WeightedSolver


class WeightedStack(QueuedStack):
    """The ordered stack of named levels an OWBC controller runs: one weighted QP of the stack's levels
    (:class:`WeightedSolver`, warm-started from step to step), ``weights`` by level name; requests take
    effect at once at the first step whose time has come. The order is only a list here: the weights, not
    the priorities, decide (``phase`` is always ``"steady"``).

    ``weights`` must name every level the stack can hold: the initial ones and any later added.
    ``solver_options`` go to :class:`WeightedSolver`.
    """

    def __init__(self, names: Sequence[str], n: int, bounds: Bounds = None, *,
                 weights: Mapping[str, float], on_failure: str = "raise", **solver_options: Any) -> None:
        super().__init__(names, on_failure=on_failure)
        self.weights = dict(weights)
        self._check_weighted(self._names)
        self.solver = WeightedSolver(n, bounds, **solver_options)

    @classmethod
    def configured(cls, names: Sequence[str], n: int, bounds: Bounds = None, *,
                   weights: Mapping[str, float] | None = None, activation: str | Activation = "cosine",
                   **solver_options: Any) -> WeightedStack:
        """What :func:`make_stack_solver` makes: ``weights`` used, ``activation`` not."""
        return cls(names, n, bounds, weights=weights or {}, **solver_options)

    def _check_weighted(self, names: Sequence[str]) -> None:
        missing = [name for name in names if name not in self.weights]
        if missing:
            raise ParameterError(f"OWBC needs a weight for every level; missing {missing}")

    def add(self, name: str, index: int, duration: float, t: float | None = None) -> None:
        """Insert level ``name`` at ``index``; it must have a weight."""
        self._check_weighted([str(name)])
        super().add(name, index, duration, t)

    def step(self, t: float, levels_by_name: Mapping[str, Level]) -> SolveResult:
        """Apply the requests due at ``t`` [s], then solve the stack's weighted QP."""
        self.apply_due(self.step_time(t))
        levels = self.levels(self._names, levels_by_name)
        weights = [self.weights[name] for name in self._names]
        return self.guard(lambda: self.solver.solve(levels, weights), levels)
