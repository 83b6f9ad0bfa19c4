"""CWBC: continuous task transitions (paper Sec. 4, Algorithms 2 and 3) and their scheduler.

One transition coefficient ``alpha`` in [0, 1] at a time; ``alpha = 0`` gives the old stack's answer,
``alpha = 1`` the new stack's, and the answer moves continuously in between.

- Insert ``L_p`` at position m (Algorithm 2): solve the old stack for ``zeta_1``, then the new stack
  with ``L_p`` replaced by ``L_p,alpha``: bounds ``alpha x_p + (1 - alpha) J_p zeta_1``.
- Remove (the paper: "the same path run backwards"): the insertion of that level into the stack
  without it, with ``1 - alpha``.
- Swap adjacent ``L_i`` above ``L_j`` (Algorithm 3): ``zeta_ij`` solves
  ``{.., L_i((1 - alpha) x_i), L_j, ..}``, ``zeta_ji`` solves ``{.., L_j(alpha x_j), L_i, ..}``, and the
  answer solves ``{.., L_ci, L_cj, ..}`` with ``L_ci = (1 - alpha) x_i + alpha J_i zeta_ji`` and
  ``L_cj = alpha x_j + (1 - alpha) J_j zeta_ij``, lower and upper bounds alike.

Our additions, all exact at the endpoints:

- Infinite bounds. ``alpha x + (1 - alpha) a`` is undefined for ``x = +-inf`` at ``alpha = 0`` and, read
  as ``+-inf`` for ``alpha > 0``, would jump from the equality ``J zeta = a`` to a half-space at once
  (a jump in zeta). We open an infinite side gradually instead:
  ``upper = max(a, lower) + open_scale * beta / (1 - beta)`` (``beta`` the weight of the true bound),
  which is ``a`` at ``beta = 0``, grows without limit, and is ``+inf`` at ``beta = 1``; mirrored for an
  infinite lower bound. ``open_scale`` is in the row's units (default 1). Scaling a bound,
  ``(1 - alpha) x``, keeps an infinite bound infinite (its limit).
- Shared work. The levels above the transition are the same in every stack of one step: they are
  solved once and the branches start from that state (:meth:`HierarchicalSolver.advance`). In a
  swap, ``zeta_ij`` is only used through ``J_j zeta_ij``, which the levels below ``L_j`` cannot change
  when ``L_j`` is an equality level, so that branch stops after ``L_j`` (likewise ``zeta_ji`` after
  ``L_i``); at ``alpha = 0`` the ``zeta_ji`` branch has zero weight and is skipped, at ``alpha = 1`` the
  ``zeta_ij`` branch. The answers are the same as the full algorithm's.

:class:`~uvms_wbc.solvers.transition_stack.TransitionStack` is the stateful scheduler a controller
uses (see its docstring for the queue rule).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.solvers.diagnostics import Diagnostics, SolveResult
from uvms_wbc.solvers.exceptions import SolverOptionError, StackError
from uvms_wbc.solvers.hierarchical import Bounds, CascadeState, HierarchicalSolver, infer_n
from uvms_wbc.solvers.level import Level
from uvms_wbc.validation import as_scalar, as_sequence, short_repr


# ---------------------------------------------------------------------- transition levels
def _scaled(level: Level, factor: float) -> Level:
    """``L(J, factor * lower, factor * upper)``; an infinite bound stays infinite (its limit)."""
    with np.errstate(invalid="ignore"):
        lo = np.where(np.isfinite(level.lower), factor * level.lower, level.lower)
        hi = np.where(np.isfinite(level.upper), factor * level.upper, level.upper)
    return Level.unchecked(level.J, lo, hi, level.name)


def _blended(level: Level, anchor: np.ndarray, beta: float, open_scale: float) -> Level:
    """Bounds ``beta * x + (1 - beta) * anchor`` (``anchor = J zeta*``), infinite sides opened gradually."""
    if beta >= 1.0:
        return level
    if beta <= 0.0:
        a = anchor.copy()
        return Level.unchecked(level.J, a, a.copy(), level.name)
    eq = level.equality_rows
    if eq.all():  # equality rows (finite bounds): the arithmetic below without its masks; they stay equalities
        hi = beta * level.upper + (1.0 - beta) * anchor
        return Level.unchecked(level.J, hi.copy(), hi, level.name)
    if math.isfinite(float(level.lower.sum())) and math.isfinite(float(level.upper.sum())):
        # every bound finite: the same arithmetic as below, without its masks
        hi = beta * level.upper + (1.0 - beta) * anchor
        lo = beta * level.lower + (1.0 - beta) * anchor
        return Level.unchecked(level.J, np.where(eq, hi, lo) if eq.any() else lo, hi, level.name)
    lo_fin = np.isfinite(level.lower)
    hi_fin = np.isfinite(level.upper)
    with np.errstate(invalid="ignore"):
        lo = np.where(lo_fin, beta * level.lower + (1.0 - beta) * anchor, anchor)
        hi = np.where(hi_fin, beta * level.upper + (1.0 - beta) * anchor, anchor)
    if not (lo_fin.all() and hi_fin.all()):
        opening = open_scale * beta / (1.0 - beta)
        hi2 = np.where(hi_fin, hi, np.maximum(hi, lo) + opening)
        lo2 = np.where(lo_fin, lo, np.minimum(lo, hi) - opening)
        lo, hi = lo2, hi2
    if eq.any():  # an equality row stays an exact equality (no rounding gap between its bounds)
        lo = np.where(eq, hi, lo)
    return Level.unchecked(level.J, lo, hi, level.name)


def _check_alpha(alpha: float, where: str) -> float:
    """``alpha`` as a float in [0, 1]; anything else a :class:`SolverOptionError` naming ``where``."""
    try:
        return as_scalar(alpha, f"{where}: alpha", low=0.0, high=1.0)
    except UvmsWbcError as e:
        raise SolverOptionError(str(e)) from None


def _check_index(index: int, high: int, size: int, where: str, what: str) -> int:
    """``index`` as an int in ``[0, high]`` (``size``: the stack's length, for the message): an integer (not
    ``True``, not ``1.0``), else :class:`StackError` naming ``where`` and the index (``what``)."""
    if isinstance(index, bool | np.bool_) or not isinstance(index, int | np.integer):
        raise StackError(f"{where}: {what} must be an integer position in the stack, got {type(index).__name__} "
                         f"{short_repr(index)}")
    index = int(index)
    if not 0 <= index <= high:
        want = f"an integer in [0, {high}] is expected" if high >= 0 else "no position is valid"
        raise StackError(f"{where}: {what} {index} out of range for a stack of {size} levels ({want})")
    return index


def _as_levels(levels: Sequence[Level], where: str) -> list[Level]:
    """``levels`` as a list (a generator read once)."""
    seq = as_sequence(levels, f"{where}: levels")
    if isinstance(seq, str | bytes):
        raise StackError(f"{where}: levels is a string ({short_repr(seq)}), not a sequence of Level")
    return list(seq)


class ContinuousSolver(HierarchicalSolver):
    """HWBC plus the CWBC transition steps, with warm-started workspaces for every branch.

    Same arguments as :class:`HierarchicalSolver`, plus ``open_scale`` (see the module docstring).
    ``insert``, ``remove`` and ``swap`` return a :class:`SolveResult` whose diagnostics report the
    levels of the transition stack with their true bounds, ``alpha`` and the ``phase``.
    """

    def __init__(self, n: int, bounds: Bounds = None, *, open_scale: float = 1.0, **options: Any) -> None:
        super().__init__(n, bounds, **options)
        try:
            open_scale = as_scalar(open_scale, "ContinuousSolver: open_scale", low=0.0, low_open=True)
        except UvmsWbcError as e:
            raise SolverOptionError(str(e)) from None
        self.open_scale = float(open_scale)

    # ------------------------------------------------------------------ Algorithm 2 and its reverse
    def insert(self, levels: Sequence[Level], index: int, new_level: Level, alpha: float) -> SolveResult:
        """Insert ``new_level`` at position ``index`` (0 = top) of ``levels``, at ``alpha``."""
        t0 = time.perf_counter()
        alpha = _check_alpha(alpha, "ContinuousSolver.insert")
        levels = _as_levels(levels, "ContinuousSolver.insert")
        index = _check_index(index, len(levels), len(levels), "ContinuousSolver.insert", "insert index")
        self.check([*levels, new_level])
        res = self._insert(levels, index, new_level, alpha, "main", "cwbc")
        shown = [*levels[:index], new_level, *levels[index:]]
        return self._result(res, shown, t0, alpha, "insert", f"insert {new_level.name!r} at {index}", index > 0)

    def remove(self, levels: Sequence[Level], index: int, alpha: float) -> SolveResult:
        """Remove the level at position ``index`` of ``levels``, at ``alpha``."""
        t0 = time.perf_counter()
        alpha = _check_alpha(alpha, "ContinuousSolver.remove")
        levels = _as_levels(levels, "ContinuousSolver.remove")
        index = _check_index(index, len(levels) - 1, len(levels), "ContinuousSolver.remove", "remove index")
        self.check(levels)
        rest = levels[:index] + levels[index + 1 :]
        res = self._insert(rest, index, levels[index], 1.0 - alpha, "cwbc-base", "main")
        return self._result(res, levels, t0, alpha, "remove", f"remove {levels[index].name!r} from {index}",
                            index > 0)

    def _insert(
        self, levels: list[Level], index: int, new_level: Level, beta: float, base: str, branch: str
    ) -> tuple[CascadeState, list[CascadeState], CascadeState]:
        prefix = self.advance(self.begin(), levels[:index], "main")
        old = self.advance(prefix, levels[index:], base, minimum_norm=True)
        lp = _blended(new_level, new_level.J @ old.z, beta, self.open_scale)
        new = self.advance(prefix, [lp, *levels[index:]], branch, minimum_norm=True)
        return new, [old], prefix

    # ------------------------------------------------------------------ Algorithm 3
    def swap(self, levels: Sequence[Level], i: int, alpha: float) -> SolveResult:
        """Levels ``i`` and ``i + 1`` of ``levels`` trade places, at ``alpha``."""
        t0 = time.perf_counter()
        alpha = _check_alpha(alpha, "ContinuousSolver.swap")
        levels = _as_levels(levels, "ContinuousSolver.swap")
        i = _check_index(i, len(levels) - 2, len(levels), "ContinuousSolver.swap", "swap index i")
        self.check(levels)
        li, lj = levels[i], levels[i + 1]
        rest = levels[i + 2 :]
        prefix = self.advance(self.begin(), levels[:i], "main")
        others: list[CascadeState] = []
        lci, lcj = li, lj
        if alpha > 0.0:  # zeta_ji: {.., L_j(alpha x_j), L_i, ..}; only J_i zeta_ji is used
            full = not li.is_equality
            st = self.advance(prefix, [_scaled(lj, alpha), li, *(rest if full else [])], "swap-ji", minimum_norm=full)
            others.append(st)
            lci = _blended(li, li.J @ st.z, 1.0 - alpha, self.open_scale)
        if alpha < 1.0:  # zeta_ij: {.., L_i((1 - alpha) x_i), L_j, ..}; only J_j zeta_ij is used
            full = not lj.is_equality
            st = self.advance(
                prefix, [_scaled(li, 1.0 - alpha), lj, *(rest if full else [])], "swap-ij", minimum_norm=full
            )
            others.append(st)
            lcj = _blended(lj, lj.J @ st.z, alpha, self.open_scale)
        final = self.advance(prefix, [lci, lcj, *rest], "main", minimum_norm=True)
        return self._result((final, others, prefix), levels, t0, alpha, "swap", f"swap {li.name!r} below {lj.name!r}",
                            i > 0)

    # ------------------------------------------------------------------ diagnostics
    def _result(
        self,
        res: tuple[CascadeState, list[CascadeState], CascadeState],
        shown: Sequence[Level],
        t0: float,
        alpha: float,
        phase: str,
        text: str,
        top_is_steady: bool,
    ) -> SolveResult:
        final, others, prefix = res
        z, methods, statuses, level_iters, total, qp_count, _ = final.log
        iters = total + sum(o.total_iterations - prefix.total_iterations for o in others)
        qps = qp_count + sum(o.qp_count - prefix.qp_count for o in others)
        # the top level is checked when it is not the one in transition (whose blended bounds it follows)
        infeasible = self.infeasible_top(z, shown[0]) if top_is_steady else ()
        diag = Diagnostics(
            shown,
            z,
            methods,
            statuses,
            level_iters,
            solve_time=time.perf_counter() - t0,
            total_iterations=iters,
            qp_count=qps,
            alpha=alpha,
            phase=phase,
            transition=text,
            infeasible=infeasible,
        )
        return SolveResult(z, diag)


# ---------------------------------------------------------------------- functional forms
def solve_insert(
    levels: Sequence[Level],
    index: int,
    new_level: Level,
    alpha: float,
    n: int | None = None,
    bounds: Bounds = None,
    **options: Any,
) -> np.ndarray:
    """CWBC insertion (Algorithm 2): zeta at ``alpha`` while ``new_level`` enters at ``index``."""
    levels = _as_levels(levels, "solve_insert")
    _check_alpha(alpha, "solve_insert")
    _check_index(index, len(levels), len(levels), "solve_insert", "insert index")
    n = infer_n([*levels, new_level], n, "solve_insert")
    return ContinuousSolver(n, bounds, **options).insert(levels, index, new_level, alpha).zeta


def solve_remove(
    levels: Sequence[Level],
    index: int,
    alpha: float,
    n: int | None = None,
    bounds: Bounds = None,
    **options: Any,
) -> np.ndarray:
    """CWBC removal: zeta at ``alpha`` while the level at ``index`` leaves (``alpha = 1``: gone)."""
    levels = _as_levels(levels, "solve_remove")
    _check_alpha(alpha, "solve_remove")
    _check_index(index, len(levels) - 1, len(levels), "solve_remove", "remove index")
    n = infer_n(levels, n, "solve_remove")
    return ContinuousSolver(n, bounds, **options).remove(levels, index, alpha).zeta


def solve_swap(
    levels: Sequence[Level],
    i: int,
    alpha: float,
    n: int | None = None,
    bounds: Bounds = None,
    **options: Any,
) -> np.ndarray:
    """CWBC priority swap (Algorithm 3): zeta at ``alpha`` while levels ``i`` and ``i + 1`` trade places."""
    levels = _as_levels(levels, "solve_swap")
    _check_alpha(alpha, "solve_swap")
    _check_index(i, len(levels) - 2, len(levels), "solve_swap", "swap index i")
    n = infer_n(levels, n, "solve_swap")
    return ContinuousSolver(n, bounds, **options).swap(levels, i, alpha).zeta
