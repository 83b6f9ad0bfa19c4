"""What comes back with every answer: ``SolveResult(zeta, diagnostics)``.

The per-level residual norms are computed on first access (they cost a matrix-vector product per
level, which a control loop that does not read them should not pay).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uvms_wbc.solvers.level import Level

CLOSED_FORM = "closed-form"
"""Method tag: the level's equality relaxation was solved in closed form and certified feasible."""
QP = "qp"
"""Method tag: the level was solved by a ProxSuite QP."""
EMPTY = "empty"
"""Method tag: a level with no rows."""
SOLVED = "solved"
"""Status: solved to tolerance (or in closed form)."""
INACCURATE = "inaccurate"
"""Status: ProxSuite hit max_iter with residuals below the solver's ``accept_tol``."""


@dataclass(frozen=True, slots=True)
class LevelReport:
    """One level of the solved stack.

    ``residual_norm`` is ``||w||`` at the returned zeta with the level's true bounds (for a level
    in transition: its own bounds, not the interpolated ones); ``method`` is ``"closed-form"``,
    ``"qp"`` or ``"empty"``; ``status`` is ``"solved"`` or ``"inaccurate"`` (ProxSuite stopped at
    ``max_iter`` with residuals below the solver's ``accept_tol``).
    """

    name: str
    rows: int
    residual_norm: float
    method: str
    status: str
    iterations: int


class Diagnostics:
    """Diagnostics of one solve (or one transition step): an immutable value, every field set when it is made.

    Attributes:
        solve_time: wall time of the whole call [s].
        total_iterations: ProxSuite iterations summed over every QP of the call (all branches).
        qp_count: number of ProxSuite QPs solved (closed-form levels need none).
        alpha: transition coefficient in [0, 1], ``None`` outside a transition.
        phase: ``"steady"``, ``"insert"``, ``"remove"``, ``"swap"`` or ``"direct"``.
        transition: a short text naming the running transition, ``""`` if none.
        fallback: True when the solve failed and the previous zeta was held instead.
        message: the error text when ``fallback`` is True.
        infeasible: names of the levels that no zeta within the hard bounds meets, relaxed in the
            least-squares sense (a strict solver checks its top level: a lower level left with a residual
            is the priority order at work, not an infeasible stack); ``()`` when the stack is feasible.
        levels: per-level :class:`LevelReport` (computed on first access).
        statuses: each level's solve status, highest first (read without building the reports).
    """

    __slots__ = (
        "_iterations",
        "_levels",
        "_methods",
        "_names",
        "_reports",
        "_statuses",
        "_zeta",
        "alpha",
        "fallback",
        "infeasible",
        "message",
        "phase",
        "qp_count",
        "solve_time",
        "total_iterations",
        "transition",
    )

    def __init__(
        self,
        levels: Sequence[Level],
        zeta: np.ndarray,
        methods: Sequence[str],
        statuses: Sequence[str],
        iterations: Sequence[int],
        *,
        solve_time: float = 0.0,
        total_iterations: int = 0,
        qp_count: int = 0,
        alpha: float | None = None,
        phase: str = "steady",
        transition: str = "",
        fallback: bool = False,
        message: str = "",
        infeasible: tuple[str, ...] = (),
    ) -> None:
        put = object.__setattr__             # the one place the fields are set: the value is immutable after
        put(self, "_levels", tuple(levels))
        put(self, "_zeta", zeta)
        put(self, "_methods", tuple(methods))
        put(self, "_statuses", tuple(statuses))
        put(self, "_iterations", tuple(iterations))
        put(self, "_reports", None)
        put(self, "_names", None)
        put(self, "solve_time", solve_time)
        put(self, "total_iterations", total_iterations)
        put(self, "qp_count", qp_count)
        put(self, "alpha", alpha)
        put(self, "phase", phase)
        put(self, "transition", transition)
        put(self, "fallback", fallback)
        put(self, "message", message)
        put(self, "infeasible", tuple(infeasible))

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"Diagnostics are immutable: '{name}' is set when they are made "
                             "(a stack solver makes new ones with replaced())")

    def replaced(self, *, alpha: float | None, phase: str, transition: str) -> Diagnostics:
        """A copy that says the solve was a step of a stack change (``alpha``, ``phase``, ``transition``):
        what a stack solver adds to the diagnostics of the solve it ran."""
        out = Diagnostics(self._levels, self._zeta, self._methods, self._statuses, self._iterations,
                          solve_time=self.solve_time, total_iterations=self.total_iterations,
                          qp_count=self.qp_count, alpha=alpha, phase=phase, transition=transition,
                          fallback=self.fallback, message=self.message, infeasible=self.infeasible)
        object.__setattr__(out, "_reports", self._reports)
        return out

    @property
    def levels(self) -> tuple[LevelReport, ...]:
        """Per-level reports, highest priority first."""
        if self._reports is None:          # computed once, on first access (a cache, not a change of value)
            object.__setattr__(self, "_reports", tuple(
                LevelReport(
                    name=lev.name,
                    rows=lev.rows,
                    residual_norm=lev.residual_norm(self._zeta),
                    method=self._methods[i] if i < len(self._methods) else "",
                    status=self._statuses[i] if i < len(self._statuses) else "",
                    iterations=self._iterations[i] if i < len(self._iterations) else 0,
                )
                for i, lev in enumerate(self._levels)
            ))
        return self._reports

    @property
    def residual_norms(self) -> np.ndarray:
        """``||w_k||`` of every level at the returned zeta, highest priority first."""
        return np.array([r.residual_norm for r in self.levels])

    @property
    def names(self) -> tuple[str, ...]:
        """Level names, highest priority first."""
        if self._names is None:            # made once, on first access (a cache, not a change of value)
            object.__setattr__(self, "_names", tuple(lev.name for lev in self._levels))
        return self._names

    @property
    def statuses(self) -> tuple[str, ...]:
        """Each level's solve status as the solver gave it, highest priority first (without building the
        per-level reports of :attr:`levels`)."""
        return self._statuses

    def as_dict(self) -> dict[str, object]:
        """A plain-data copy (for logs and JSON)."""
        return {
            "solve_time": self.solve_time,
            "total_iterations": self.total_iterations,
            "qp_count": self.qp_count,
            "alpha": self.alpha,
            "phase": self.phase,
            "transition": self.transition,
            "fallback": self.fallback,
            "infeasible": list(self.infeasible),
            "message": self.message,
            "levels": [
                {
                    "name": r.name,
                    "rows": r.rows,
                    "residual_norm": r.residual_norm,
                    "method": r.method,
                    "status": r.status,
                    "iterations": r.iterations,
                }
                for r in self.levels
            ],
        }

    def __repr__(self) -> str:
        a = "None" if self.alpha is None else f"{self.alpha:.3f}"
        return (
            f"Diagnostics(phase={self.phase!r}, alpha={a}, qp_count={self.qp_count}, "
            f"iterations={self.total_iterations}, time={self.solve_time * 1e6:.1f} us, "
            f"fallback={self.fallback}, infeasible={self.infeasible})"
        )


@dataclass(frozen=True, slots=True)
class SolveResult:
    """``zeta`` (n,) and its :class:`Diagnostics`."""

    zeta: np.ndarray
    diagnostics: Diagnostics
