"""Whole-body controllers: the task stack, solved as OWBC (weights), HWBC (strict, direct switching) or
CWBC (strict, continuous transitions), turns an observation into the reference velocity zeta*.

The controller owns the tasks and the order of the stack; the transition scheduler
(:class:`~uvms_wbc.solvers.TransitionStack`) owns alpha(t); the simulator owns time and passes it in.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.scene import Observation
from uvms_wbc.solvers import Level, TransitionStack, WeightedSolver
from uvms_wbc.tasks import Task

MODES = ("owbc", "hwbc", "cwbc")


@dataclass(frozen=True)
class WholeBodyOutput:
    """zeta* (nv,) with the solve's diagnostics, the active stack (highest first) and alpha (NaN if none)."""

    zeta: np.ndarray
    diagnostics: object
    active: tuple[str, ...]
    alpha: float
    phase: str
    levels: dict[str, Level]


class WholeBodyController:
    """``tasks``: every task the run may use, by name; ``stack``: the initial order (highest first).

    ``mode``: ``"owbc"`` (one weighted QP, ``weights`` by task name), ``"hwbc"`` (strict cascade, stack
    changes take effect at once) or ``"cwbc"`` (strict cascade, changes blended over ``transition_duration``
    seconds with the ``activation`` profile). ``bounds``: hard limits ``(lower, upper)`` on zeta.

    ``velocity_cost`` (n,), optional: what a unit of each component of zeta costs in the solution's final
    minimum-norm choice, ``min sum_i c_i zeta_i^2`` over what the levels leave free. The levels are solved in
    the scaled variables ``zeta = S z``, ``S = diag(c^-1/2)``: a change of variables, so every level's optimum
    (the hierarchy) is unchanged; only the use of the redundancy is.
    """

    def __init__(self, tasks: Mapping[str, Task] | Sequence[Task], stack: Sequence[str], mode: str, n: int,
                 bounds: tuple[np.ndarray, np.ndarray] | None = None, weights: Mapping[str, float] | None = None,
                 transition_duration: float = 1.0, activation: str = "cosine",
                 velocity_cost: np.ndarray | None = None, **solver_options):
        if mode not in MODES:
            raise ParameterError(f"unknown controller '{mode}' (choose from {', '.join(MODES)})")
        self.tasks: dict[str, Task] = dict(tasks) if isinstance(tasks, Mapping) else {t.name: t for t in tasks}
        unknown = [name for name in stack if name not in self.tasks]
        if unknown:
            raise ParameterError(f"stack names unknown task(s) {unknown} (tasks: {sorted(self.tasks)})")
        self.mode, self.n = mode, n
        if velocity_cost is not None:
            cost = np.asarray(velocity_cost, float)
            if cost.shape != (n,) or np.any(~(cost > 0)):
                raise ParameterError(f"velocity_cost must be {n} positive numbers, got {velocity_cost!r}")
            self._scale = 1.0 / np.sqrt(cost)
        else:
            self._scale = None
        if bounds is not None and self._scale is not None:
            bounds = (np.asarray(bounds[0]) / self._scale, np.asarray(bounds[1]) / self._scale)
        self.bounds = bounds
        self.transition_duration = float(transition_duration)
        if mode == "owbc":
            weights = dict(weights or {})
            missing = [name for name in self.tasks if name not in weights]
            if missing:
                raise ParameterError(f"OWBC needs a weight for every task; missing {missing}")
            self.weights = weights
            self._active = list(stack)
            self._stack = None
            self._weighted = WeightedSolver(n, bounds, **solver_options)   # warm-started from step to step
        else:
            self.weights = None
            self._stack = TransitionStack(list(stack), n=n, bounds=bounds, activation=activation,
                                          direct=(mode == "hwbc"), **solver_options)

    @property
    def active(self) -> tuple[str, ...]:
        return tuple(self._active) if self._stack is None else tuple(self._stack.active_names)

    def add(self, name: str, index: int, t: float) -> None:
        """Insert task ``name`` at priority ``index`` (0 = top) at time ``t`` [s]."""
        if name not in self.tasks:
            raise ParameterError(f"unknown task '{name}'")
        if self._stack is None:
            self._active.insert(index, name)
        else:
            self._stack.add(name, index, self.transition_duration, t=t)

    def remove(self, name: str, t: float) -> None:
        if self._stack is None:
            self._active.remove(name)
        else:
            self._stack.remove(name, self.transition_duration, t=t)

    def step(self, t: float, obs: Observation) -> WholeBodyOutput:
        """zeta* at time ``t`` [s] for the observation ``obs``."""
        levels = {name: task.level(obs, t) for name, task in self.tasks.items()}
        solved = levels if self._scale is None else {
            name: Level(lv.J * self._scale, lv.lower, lv.upper, name) for name, lv in levels.items()}
        if self._stack is None:
            active = [solved[name] for name in self._active]
            result = self._weighted.solve(active, [self.weights[name] for name in self._active])
            return WholeBodyOutput(self._unscale(result.zeta), result.diagnostics, tuple(self._active), float("nan"),
                                   "steady", levels)
        result = self._stack.step(t, solved)
        d = result.diagnostics
        alpha = d.alpha if d.alpha is not None else float("nan")
        return WholeBodyOutput(self._unscale(result.zeta), d, tuple(self._stack.active_names), alpha, d.phase,
                               levels)

    def _unscale(self, z: np.ndarray) -> np.ndarray:
        return z if self._scale is None else z * self._scale
