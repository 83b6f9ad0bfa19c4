"""The stack scheduler of a controller: named levels, queued add/remove/swap requests run one at a time
as CWBC transitions (:class:`~uvms_wbc.solvers.transitions.ContinuousSolver`) or applied at once (HWBC)."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uvms_wbc.exceptions import NonFiniteError
from uvms_wbc.solvers.activation import Activation, get_activation, transition_alpha
from uvms_wbc.solvers.diagnostics import Diagnostics, SolveResult
from uvms_wbc.solvers.exceptions import SolverError, SolverOptionError, StackError, UnknownLevelError
from uvms_wbc.solvers.hierarchical import Bounds
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.transitions import ContinuousSolver


@dataclass(frozen=True, slots=True)
class _Request:
    kind: str  # "add", "remove", "swap" (any two names) or "adjacent" (expanded swap step)
    name: str
    other: str  # swap partner ("" otherwise)
    index: int  # insertion index ("add")
    duration: float
    t: float  # earliest start time [s]


@dataclass(slots=True)
class _Running:
    request: _Request
    t0: float  # start time [s]
    index: int  # position the transition acts on (insert / remove / upper level of a swap)


class TransitionStack:
    """The ordered stack of named levels a controller runs, with smooth (CWBC) or direct switches.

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

    ``direct=True`` is the paper's HWBC baseline: every request whose time has come is applied at
    once, in order, and the step solves the new stack (``phase = "direct"``).

    ``on_failure``: ``"raise"`` (default) lets a :class:`SolverError` through; ``"hold"`` returns the
    previous zeta instead, with ``diagnostics.fallback = True`` and the error in
    ``diagnostics.message`` (it still raises if there is no previous zeta). Time goes on either way.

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
        direct: bool = False,
        on_failure: str = "raise",
        open_scale: float = 1.0,
        **solver_options: Any,
    ) -> None:
        names = [str(x) for x in names]
        if len(set(names)) != len(names):
            raise StackError(f"duplicate level names in {names}")
        if on_failure not in ("raise", "hold"):
            raise SolverOptionError(f"on_failure must be 'raise' or 'hold', got {on_failure!r}")
        self._names = names
        self._projected = list(names)
        self._queue: deque[_Request] = deque()
        self._running: _Running | None = None
        self._alpha: float | None = None
        self._profile = get_activation(activation)
        self.direct = bool(direct)
        self.on_failure = on_failure
        self.solver = ContinuousSolver(n, bounds, open_scale=open_scale, **solver_options)
        self._last: np.ndarray | None = None

    # ------------------------------------------------------------------ state
    @property
    def active_names(self) -> tuple[str, ...]:
        """The committed stack, highest first (during a transition: the stack it started from)."""
        return tuple(self._names)

    @property
    def final_names(self) -> tuple[str, ...]:
        """The stack once every running and queued request is done."""
        return tuple(self._projected)

    @property
    def in_transition(self) -> bool:
        """True while a transition runs (its last step, ``alpha = 1``, ends it)."""
        return self._running is not None

    @property
    def alpha(self) -> float | None:
        """``alpha`` of the last step's transition, ``None`` if that step had none."""
        return self._alpha

    @property
    def pending(self) -> int:
        """Number of queued requests not yet started."""
        return len(self._queue)

    @property
    def transition(self) -> str:
        """A short description of the running transition, ``""`` if none."""
        if self._running is None:
            return ""
        r = self._running.request
        return f"{r.kind} {r.name}" + (f" / {r.other}" if r.other else "")

    # ------------------------------------------------------------------ requests
    def add(self, name: str, index: int, duration: float, t: float | None = None) -> None:
        """Insert level ``name`` at position ``index`` (0 = top) over ``duration`` [s]."""
        name = str(name)
        if name in self._projected:
            raise StackError(f"level {name!r} is already in the stack {self._projected}")
        if not 0 <= int(index) <= len(self._projected):
            raise StackError(f"add index {index} out of range for a stack of {len(self._projected)} levels")
        self._enqueue(_Request("add", name, "", int(index), self._duration(duration), self._time(t)))
        self._projected.insert(int(index), name)

    def remove(self, name: str, duration: float, t: float | None = None) -> None:
        """Remove level ``name`` over ``duration`` [s]."""
        name = str(name)
        self._known(name)
        self._enqueue(_Request("remove", name, "", -1, self._duration(duration), self._time(t)))
        self._projected.remove(name)

    def swap(self, name_a: str, name_b: str, duration: float, t: float | None = None) -> None:
        """Exchange the priorities of levels ``name_a`` and ``name_b`` over ``duration`` [s]."""
        a, b = str(name_a), str(name_b)
        self._known(a)
        self._known(b)
        if a == b:
            raise StackError(f"cannot swap level {a!r} with itself")
        self._enqueue(_Request("swap", a, b, -1, self._duration(duration), self._time(t)))
        p, q = self._projected.index(a), self._projected.index(b)
        self._projected[p], self._projected[q] = b, a

    def _known(self, name: str) -> None:
        if name not in self._projected:
            raise UnknownLevelError(f"no level named {name!r} in the stack {self._projected}")

    @staticmethod
    def _duration(duration: float) -> float:
        d = float(duration)
        if not math.isfinite(d) or d < 0.0:
            raise SolverOptionError(f"duration must be a finite number >= 0 [s], got {duration!r}")
        return d

    @staticmethod
    def _time(t: float | None) -> float:
        if t is None:
            return -math.inf
        tt = float(t)
        if math.isnan(tt):
            raise NonFiniteError("t must not be NaN")
        return tt

    def _enqueue(self, req: _Request) -> None:
        self._queue.append(req)

    # ------------------------------------------------------------------ stepping
    def step(self, t: float, levels_by_name: Mapping[str, Level]) -> SolveResult:
        """Solve the stack at time ``t`` [s] with the current levels; advance any transition."""
        t = float(t)
        if math.isnan(t):
            raise NonFiniteError("t must not be NaN")
        if self.direct:
            return self._step_direct(t, levels_by_name)
        if self._running is None:
            self._start(t)
        run = self._running
        if run is None:
            self._alpha = None
            levels = self._levels(self._names, levels_by_name)
            return self._guard(lambda: self.solver.solve(levels), levels)
        req = run.request
        alpha = transition_alpha(t, run.t0, req.duration, self._profile)
        self._alpha = alpha
        s = self.solver
        if req.kind == "add":
            levels = self._levels(self._names, levels_by_name)
            new = self._levels([req.name], levels_by_name)[0]
            result = self._guard(lambda: s.insert(levels, run.index, new, alpha), [*levels, new])
            new_names = [*self._names[: run.index], req.name, *self._names[run.index :]]
        elif req.kind == "remove":
            levels = self._levels(self._names, levels_by_name)
            result = self._guard(lambda: s.remove(levels, run.index, alpha), levels)
            new_names = self._names[: run.index] + self._names[run.index + 1 :]
        else:  # adjacent swap
            levels = self._levels(self._names, levels_by_name)
            result = self._guard(lambda: s.swap(levels, run.index, alpha), levels)
            new_names = list(self._names)
            new_names[run.index], new_names[run.index + 1] = new_names[run.index + 1], new_names[run.index]
        if alpha >= 1.0:
            self._names = new_names
            self._running = None
        return result

    def _step_direct(self, t: float, levels_by_name: Mapping[str, Level]) -> SolveResult:
        switched = []
        while self._queue and self._queue[0].t <= t:
            req = self._queue.popleft()
            if req.kind == "add":
                self._names.insert(req.index, req.name)
            elif req.kind == "remove":
                self._names.remove(req.name)
            else:
                p, q = self._names.index(req.name), self._names.index(req.other)
                self._names[p], self._names[q] = self._names[q], self._names[p]
            switched.append(f"{req.kind} {req.name}" + (f" / {req.other}" if req.other else ""))
        self._alpha = 1.0 if switched else None
        levels = self._levels(self._names, levels_by_name)
        result = self._guard(lambda: self.solver.solve(levels), levels)
        if switched and not result.diagnostics.fallback:
            result.diagnostics.phase = "direct"
            result.diagnostics.alpha = 1.0
            result.diagnostics.transition = "; ".join(switched)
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
                self._queue.appendleft(_Request("adjacent", a, b, -1, step_d, -math.inf))
            req = self._queue.popleft()
        if req.kind == "add":
            index = req.index
        elif req.kind == "remove":
            index = self._names.index(req.name)
        else:
            index = self._names.index(req.name)
        self._running = _Running(req, t, index)

    def _levels(self, names: Sequence[str], levels_by_name: Mapping[str, Level]) -> list[Level]:
        out = []
        missing = []
        for nm in names:
            lev = levels_by_name.get(nm)
            if lev is None:
                missing.append(nm)
                continue
            if not isinstance(lev, Level):
                raise StackError(f"levels_by_name[{nm!r}] is a {type(lev).__name__}, not a Level")
            out.append(lev if lev.name == nm else lev.renamed(nm))
        if missing:
            raise UnknownLevelError(f"levels_by_name has no level for {missing} (needed: {list(names)})")
        return out

    def _guard(self, solve: Any, levels: Sequence[Level]) -> SolveResult:
        """Run a solve; apply the failure policy; remember the last good zeta."""
        try:
            result: SolveResult = solve()
        except SolverError as err:
            if self.on_failure != "hold" or self._last is None:
                raise
            z = self._last.copy()
            diag = Diagnostics(
                levels,
                z,
                [],
                [],
                [],
                alpha=self._alpha,
                phase="fallback",
                transition=self.transition,
                fallback=True,
                message=str(err),
            )
            return SolveResult(z, diag)
        self._last = result.zeta
        return result
