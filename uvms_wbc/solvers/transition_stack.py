"""CWBC's stack solver: named levels whose add/remove/swap requests run one at a time as continuous
transitions (:class:`~uvms_wbc.solvers.transitions.ContinuousSolver`), each blended in over its duration."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.solvers.activation import Activation, get_activation, transition_alpha
from uvms_wbc.solvers.diagnostics import SolveResult
from uvms_wbc.solvers.hierarchical import Bounds
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.stack_requests import QueuedStack, Request, check_levels_by_name
from uvms_wbc.solvers.transitions import ContinuousSolver


@dataclass(slots=True)
class _Running:
    request: Request
    t0: float  # start time [s]
    index: int  # position the transition acts on (insert / remove / upper level of a swap)


class TransitionStack(QueuedStack):
    """The ordered stack of named levels a CWBC controller runs, every change blended in continuously.

    ``stack = TransitionStack(["L_c", "L_q", "L_pn", "L_ps", "L_pr"], n=12, activation="cosine")``;
    ``stack.add("L_f", index=1, duration=1.0, t=now)``; each control step
    ``result = stack.step(t, levels_by_name)`` returns :class:`SolveResult` (``result.zeta``,
    ``result.diagnostics`` with ``alpha`` and ``phase``).

    Time: the simulator owns it. ``step`` is given ``t`` [s] and the stack keeps no clock; ``alpha``
    is ``activation((t - t0) / duration)``, clamped to [0, 1].

    Queue rule (FIFO): requests (``add``, ``remove``, ``swap``) are checked when made, against the
    stack as it will be after every request already queued, and run one at a time in the order
    made. A request starts at the first ``step`` whose ``t`` is at least its ``t`` (default: the
    next step) and at which no other transition runs; its ``t0`` is that step's time, so its first
    step has ``alpha = 0`` and returns the old stack's answer. It ends at the first step with
    ``t >= t0 + duration``, which returns the new stack's answer (``alpha = 1``) and commits it; the
    next request can start at the following step. A swap of two non-adjacent levels becomes a
    sequence of adjacent swaps (the upper one moves down to the other's place, then the other moves
    up), sharing the duration equally.

    The paper's HWBC baseline, every request applied at once, is
    :class:`~uvms_wbc.solvers.direct_stack.DirectStack`; OWBC's weighted stack is
    :class:`~uvms_wbc.solvers.weighted_stack.WeightedStack` (the same requests and results).

    ``on_failure``: ``"raise"`` or ``"hold"`` (:class:`~uvms_wbc.solvers.stack_requests.QueuedStack`).

    ``levels_by_name`` must hold a :class:`Level` for every name the step needs (the stack, plus a
    level being inserted); extra names are ignored. A level whose ``name`` differs from its key is
    renamed to the key.
    """

    def __init__(
        self,
        names: Sequence[str],
        n: int,
        bounds: Bounds = None,
        activation: str | Activation = "cosine",
        *,
        on_failure: str = "raise",
        open_scale: float = 1.0,
        **solver_options: Any,
    ) -> None:
        super().__init__(names, on_failure=on_failure)
        self._running: _Running | None = None
        self._t_last = -math.inf                        # the last step's time [s], for a running transition
        self._blending: tuple[str, ...] = ()            # the levels the last step blended
        self._blend_stack: tuple[str, ...] | None = None   # and the stack that places them (None: the active)
        self._profile = get_activation(activation)
        self.solver = ContinuousSolver(n, bounds, open_scale=open_scale, **solver_options)

    @classmethod
    def configured(cls, names: Sequence[str], n: int, bounds: Bounds = None, *,
                   weights: Mapping[str, float] | None = None, activation: str | Activation = "cosine",
                   **solver_options: Any) -> TransitionStack:
        """What :func:`make_stack_solver` makes: ``activation`` used, ``weights`` not."""
        return cls(names, n, bounds, activation, **solver_options)

    @property
    def in_transition(self) -> bool:
        """True while a transition runs (its last step, ``alpha = 1``, ends it)."""
        return self._running is not None

    @property
    def transition(self) -> str:
        """A short description of the running transition, ``""`` if none."""
        return "" if self._running is None else self._running.request.label

    @property
    def blending(self) -> tuple[str, ...]:
        """The levels the last step blended: the level being inserted or removed, or the two of an adjacent
        swap; ``()`` when the step had no transition or was its last (``alpha = 1``: the new stack's answer)."""
        return self._blending

    @property
    def blend_stack(self) -> tuple[str, ...]:
        """The stack that places the last step's blending levels: for an insertion the stack it goes to (the
        new level at its index), for a removal or a swap the stack it comes from; else :attr:`active_names`."""
        return self._blend_stack if self._blend_stack is not None else self.active_names

    # ------------------------------------------------------------------ stepping
    def step(self, t: float, levels_by_name: Mapping[str, Level]) -> SolveResult:
        """Solve the stack at time ``t`` [s] with the current levels; advance any transition."""
        t = self.step_time(t)
        check_levels_by_name(levels_by_name, "TransitionStack.step")   # before a transition starts or time moves on
        if self._running is not None and t < self._t_last:
            raise ParameterError(f"step: t = {t:g} s is before the previous step's t = {self._t_last:g} s inside "
                                 f"the running transition ({self.transition}): time must not go backwards")
        self._t_last = t
        if self._running is None:
            self._start(t)
        run = self._running
        self._blending, self._blend_stack = (), None
        if run is None:
            self._alpha = None
            levels = self.levels(self._names, levels_by_name)
            return self.guard(lambda: self.solver.solve(levels), levels)
        req = run.request
        alpha = transition_alpha(t, run.t0, req.duration, self._profile)
        self._alpha = alpha
        s = self.solver
        if req.kind == "add":
            levels = self.levels(self._names, levels_by_name)
            new = self.levels([req.name], levels_by_name)[0]
            result = self.guard(lambda: s.insert(levels, run.index, new, alpha), [*levels, new])
            new_names = [*self._names[: run.index], req.name, *self._names[run.index :]]
        elif req.kind == "remove":
            levels = self.levels(self._names, levels_by_name)
            result = self.guard(lambda: s.remove(levels, run.index, alpha), levels)
            new_names = self._names[: run.index] + self._names[run.index + 1 :]
        else:  # adjacent swap
            levels = self.levels(self._names, levels_by_name)
            result = self.guard(lambda: s.swap(levels, run.index, alpha), levels)
            new_names = list(self._names)
            new_names[run.index], new_names[run.index + 1] = new_names[run.index + 1], new_names[run.index]
        if alpha >= 1.0:
            self._names = new_names
            self._running = None
        else:           # the levels this step blended, placed in the stack with them
            self._blending = (req.name,) if req.kind != "adjacent" else (req.name, req.other)
            self._blend_stack = tuple(new_names if req.kind == "add" else self._names)
        return result

    def _start(self, t: float) -> None:
        """Start the queue head if its time has come (expanding a swap into adjacent swaps)."""
        if not self._queue or self._queue[0].t > t:
            return
        req = self._queue.popleft()
        if req.kind == "swap":
            p, q = sorted((self._names.index(req.name), self._names.index(req.other)))
            order = list(self._names)
            pairs: list[tuple[str, str]] = []
            for k in [*range(p, q), *range(q - 2, p - 1, -1)]:  # upper one down, then the other up
                pairs.append((order[k], order[k + 1]))
                order[k], order[k + 1] = order[k + 1], order[k]
            step_d = req.duration / len(pairs)
            for a, b in reversed(pairs):
                self._queue.appendleft(Request("adjacent", a, b, -1, step_d, -math.inf))
            req = self._queue.popleft()
        # an insertion acts at its index; a removal or an adjacent swap at the (upper) level it moves
        index = req.index if req.kind == "add" else self._names.index(req.name)
        self._running = _Running(req, t, index)
