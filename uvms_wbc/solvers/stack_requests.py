"""What every stack solver shares: an ordered stack of named levels and the queue of the requests made on it.

``add``, ``remove`` and ``swap`` are checked when made, against the stack as it will be after every request
already queued (:attr:`QueuedStack.final_names`), and queued with the earliest time they may take effect.
How a request takes effect is the solver's: :class:`~uvms_wbc.solvers.transition_stack.TransitionStack`
blends it in over its duration (CWBC); :class:`~uvms_wbc.solvers.direct_stack.DirectStack` (HWBC) and
:class:`~uvms_wbc.solvers.weighted_stack.WeightedStack` (OWBC) apply it at once at the first step whose
time has come (:meth:`QueuedStack.apply_due`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.solvers.diagnostics import Diagnostics, SolveResult
from uvms_wbc.solvers.exceptions import SolverError, SolverOptionError, StackError, UnknownLevelError
from uvms_wbc.solvers.level import Level
from uvms_wbc.validation import as_scalar, short_repr


def level_name(name: object, where: str) -> str:
    """``name`` as a level name: a non-empty string (a ``numpy.str_`` too), else :class:`StackError` naming
    ``where``."""
    if type(name) is not str:
        if not isinstance(name, str):
            raise StackError(f"{where}: a level name must be a non-empty string, got {type(name).__name__} "
                             f"{short_repr(name)}")
        name = str(name)
    if not name:
        raise StackError(f"{where}: a level name must be a non-empty string, got ''")
    return name


def check_levels_by_name(levels_by_name: object, where: str) -> None:
    """Raise :class:`StackError` unless ``levels_by_name`` is a mapping (level name -> :class:`Level`)."""
    if not isinstance(levels_by_name, Mapping):
        raise StackError(f"{where}: levels_by_name must be a mapping of level name -> Level (a dict), got "
                         f"{type(levels_by_name).__name__} {short_repr(levels_by_name)}")


@dataclass(frozen=True, slots=True)
class Request:
    """One change of the stack: ``kind`` is ``"add"``, ``"remove"``, ``"swap"`` (any two names) or
    ``"adjacent"`` (one step of a swap expanded into neighbour exchanges)."""

    kind: str
    name: str
    other: str  # swap partner ("" otherwise)
    index: int  # insertion index ("add")
    duration: float  # [s]
    t: float  # earliest start time [s]

    @property
    def label(self) -> str:
        """``"add L_f"``, ``"swap A / B"``: what the request does."""
        return f"{self.kind} {self.name}" + (f" / {self.other}" if self.other else "")


class QueuedStack:
    """The stack (highest priority first), its request queue and the failure policy every solver shares.

    ``on_failure``: ``"raise"`` (default) lets a :class:`SolverError` through; ``"hold"`` returns the
    previous zeta instead, with ``diagnostics.fallback = True`` and the error in ``diagnostics.message``
    (it still raises if there is no previous zeta). Time goes on either way.
    """

    def __init__(self, names: Sequence[str], *, on_failure: str = "raise") -> None:
        where = f"{type(self).__name__}: names"
        if isinstance(names, str | bytes) or not hasattr(names, "__iter__"):
            raise StackError(f"{where} must be a sequence of level names (highest first), got "
                             f"{type(names).__name__} {short_repr(names)}")
        names = [level_name(x, f"{where}[{k}]") for k, x in enumerate(names)]
        if len(set(names)) != len(names):
            raise StackError(f"duplicate level names in {names}")
        if on_failure not in ("raise", "hold"):
            raise SolverOptionError(f"on_failure must be 'raise' or 'hold', got {on_failure!r}")
        self._names = names
        self._projected = list(names)
        self._queue: deque[Request] = deque()
        self._alpha: float | None = None
        self.on_failure = on_failure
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
        """True while a transition runs (never for a solver that switches at once)."""
        return False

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
        return ""

    @property
    def blending(self) -> tuple[str, ...]:
        """The levels the last step blended (in, out or past each other), ``()`` if none: never for a solver
        that switches at once."""
        return ()

    @property
    def blend_stack(self) -> tuple[str, ...]:
        """The stack that places the last step's blending levels, highest first: the stack a level being
        inserted goes to, the one a level being removed or swapped comes from; outside a blend,
        :attr:`active_names`."""
        return self.active_names

    # ------------------------------------------------------------------ requests
    def add(self, name: str, index: int, duration: float, t: float | None = None) -> None:
        """Insert level ``name`` at position ``index`` (0 = top) over ``duration`` [s], from time ``t`` [s]
        (default: the next step)."""
        name = level_name(name, f"{type(self).__name__}.add: name")
        if name in self._projected:
            raise StackError(f"level {name!r} is already in the stack {self._projected}")
        if isinstance(index, bool | np.bool_) or not isinstance(index, int | np.integer):
            raise StackError(f"add: index must be an integer position in the stack, got {type(index).__name__} "
                             f"{index!r}")
        index = int(index)
        if not 0 <= index <= len(self._projected):
            raise StackError(f"add index {index} out of range for a stack of {len(self._projected)} levels")
        self._queue.append(Request("add", name, "", index, self._duration(duration), self._time(t)))
        self._projected.insert(index, name)

    def remove(self, name: str, duration: float, t: float | None = None) -> None:
        """Remove level ``name`` over ``duration`` [s], from time ``t`` [s]."""
        name = level_name(name, f"{type(self).__name__}.remove: name")
        self._known(name)
        self._queue.append(Request("remove", name, "", -1, self._duration(duration), self._time(t)))
        self._projected.remove(name)

    def swap(self, name_a: str, name_b: str, duration: float, t: float | None = None) -> None:
        """Exchange the priorities of levels ``name_a`` and ``name_b`` over ``duration`` [s], from time ``t``."""
        where = f"{type(self).__name__}.swap"
        a, b = level_name(name_a, f"{where}: name_a"), level_name(name_b, f"{where}: name_b")
        self._known(a)
        self._known(b)
        if a == b:
            raise StackError(f"cannot swap level {a!r} with itself")
        self._queue.append(Request("swap", a, b, -1, self._duration(duration), self._time(t)))
        p, q = self._projected.index(a), self._projected.index(b)
        self._projected[p], self._projected[q] = b, a

    def _known(self, name: str) -> None:
        if name not in self._projected:
            raise UnknownLevelError(f"no level named {name!r} in the stack {self._projected}")

    @staticmethod
    def _duration(duration: float) -> float:
        try:
            return as_scalar(duration, "duration [s]", low=0.0)
        except UvmsWbcError as e:
            raise SolverOptionError(str(e)) from None

    @staticmethod
    def _time(t: float | None) -> float:
        if t is None:
            return -math.inf
        return as_scalar(t, "t [s] of a request")

    @staticmethod
    def step_time(t: float) -> float:
        """``t`` [s] as a float; NaN, Inf and what is not a real number refused."""
        return as_scalar(t, "step: t [s]")

    def apply_due(self, t: float) -> list[str]:
        """Apply at once, in order, every queued request whose time has come; their labels."""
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
            switched.append(req.label)
        return switched

    # ------------------------------------------------------------------ solving
    def levels(self, names: Sequence[str], levels_by_name: Mapping[str, Level]) -> list[Level]:
        """The levels of ``names`` from ``levels_by_name`` (each renamed to its key if it differs)."""
        check_levels_by_name(levels_by_name, f"{type(self).__name__}.step")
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

    def guard(self, solve: Callable[[], SolveResult], levels: Sequence[Level]) -> SolveResult:
        """Run a solve; apply the failure policy; remember the last good zeta."""
        try:
            result: SolveResult = solve()
        except SolverError as err:
            if self.on_failure != "hold" or self._last is None:
                raise
            z = self._last.copy()
            diag = Diagnostics(levels, z, [], [], [], alpha=self._alpha, phase="fallback",
                               transition=self.transition, fallback=True, message=str(err))
            return SolveResult(z, diag)
        self._last = result.zeta
        return result
