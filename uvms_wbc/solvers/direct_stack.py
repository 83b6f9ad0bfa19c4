"""HWBC's stack solver, the paper's baseline: the strict cascade of Algorithm 1 on a stack whose changes take
effect at once."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from uvms_wbc.solvers.activation import Activation
from uvms_wbc.solvers.diagnostics import SolveResult
from uvms_wbc.solvers.hierarchical import Bounds, HierarchicalSolver
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.stack_requests import QueuedStack


class DirectStack(QueuedStack):
    """The ordered stack of named levels an HWBC controller runs: every request whose time has come is
    applied at once, in order, and the step solves the new stack strictly (``phase = "direct"``,
    ``alpha = 1`` on a step that switched, with the switches named in ``diagnostics.transition``).

    ``stack = DirectStack(["L_c", "L_q"], n=12)``; ``stack.add("L_f", index=1, duration=0.0, t=now)``;
    ``stack.step(t, levels_by_name)`` returns :class:`SolveResult`. ``duration`` is accepted for the
    shared request API and not used. ``solver_options`` go to :class:`HierarchicalSolver`.
    """

    def __init__(self, names: Sequence[str], n: int, bounds: Bounds = None, *, on_failure: str = "raise",
                 **solver_options: Any) -> None:
        super().__init__(names, on_failure=on_failure)
        self.solver = HierarchicalSolver(n, bounds, **solver_options)

    @classmethod
    def configured(cls, names: Sequence[str], n: int, bounds: Bounds = None, *,
                   weights: Mapping[str, float] | None = None, activation: str | Activation = "cosine",
                   **solver_options: Any) -> DirectStack:
        """What :func:`make_stack_solver` makes: neither ``weights`` nor ``activation`` used."""
        return cls(names, n, bounds, **solver_options)

    def step(self, t: float, levels_by_name: Mapping[str, Level]) -> SolveResult:
        """Apply the requests due at ``t`` [s], then solve the stack."""
        switched = self.apply_due(self.step_time(t))
        self._alpha = 1.0 if switched else None
        levels = self.levels(self._names, levels_by_name)
        result = self.guard(lambda: self.solver.solve(levels), levels)
        if switched and not result.diagnostics.fallback:
            diag = result.diagnostics.replaced(phase="direct", alpha=1.0, transition="; ".join(switched))
            return SolveResult(result.zeta, diag)
        return result
