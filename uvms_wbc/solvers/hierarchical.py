"""HWBC: the strict-priority cascade of Algorithm 1 (paper (42)) on ProxSuite's dense QP.

Problem. Levels ``L_1 .. L_N`` (highest first), each ``lower_k <= J_k zeta <= upper_k``, and optional
hard variable bounds ``lb <= zeta <= ub`` above every level. Level k minimises its slack
``||w_k||^2`` over the set ``S_{k-1}`` that the levels above leave free:

    S_0 = {lb <= zeta <= ub},
    S_k = argmin_{zeta in S_{k-1}} ||w_k(zeta)||^2,   w_k(zeta) = J_k zeta - clip(J_k zeta, lower_k, upper_k),

and the answer is the minimum-norm point of ``S_N`` (a final level ``min ||zeta||^2``), so it is
unique. No lower level can make a higher level's residual worse, by construction.

Formulation (our choice; exact up to the tolerances below):

- What the levels above leave is an affine set ``zeta_cur + span(N)`` (N: orthonormal basis of the
  free directions, from SVDs of the rows each level freezes) intersected with the relaxed
  inequality rows of (42), ``l_j + w_j* - tol <= J_j zeta <= u_j + w_j* + tol``, and the bounds. A
  level freezes ``J_E zeta`` of its equality rows (the same at every optimal point), and
  ``J_r zeta = bound + w_r*`` of every violated inequality row; those directions leave N. A row
  that a lower level repeats is dependent on frozen directions, and the SVD sees it: no
  accumulation of 1e-9 inconsistencies between "fixed" equalities can make a QP infeasible.
- Closed-form certificate (``closed_form=True``, the default). The chain of equality relaxations
  (drop every inequality row; each level a least-squares step ``zeta + N y`` from an SVD, then the
  minimum-norm point) is computed first. (Undamped and ending in the minimum-norm point, the chain
  factors each level's rows projected on the free space by a one-sided Jacobi SVD: the same
  singular values, so the same rank decisions, and the same point to rounding; the basis of what
  stays free is built only if that state is advanced again.) If its end point satisfies every inequality row and bound
  it lies in every level's relaxed optimal set, which certifies every level at once (a
  relaxation's minimiser that is feasible is a minimiser), and no QP is solved. Otherwise the
  levels are taken one by one: a level whose closed-form point is feasible (or an inequality-only
  level whose rows the current point satisfies, ``w* = 0``) is certified. An equality-only level
  whose closed-form point crosses rows above (or bounds) is solved in closed form by a primal
  active set from the current point (which meets every row above): each step goes to the
  least-squares minimiser on the rows held so far, shortened at the first row it would cross,
  which is then held at that bound; a held row whose multiplier has the wrong sign is released
  (our choice: at most 4 + 2 m steps for m rows). It ends on its held set's minimum-norm point
  and is certified only if its KKT conditions hold (every row within tolerance, stationarity,
  every held row's multiplier of the right sign). A level with inequality rows of its own whose
  closed-form point is not certified is solved the same way in closed form (``active_set=True``, the
  default): the level QP below, ``min ||J_E N y - e||^2 + ||w||^2`` with the slacks ``w`` as variables,
  by the primal active set from ``y = 0`` and ``w`` the current point's slack (feasible), certified on
  the same KKT conditions (primal feasibility of every row of the level and of the rows above,
  stationarity, multiplier signs); so is the final minimum-norm level when its point crosses rows above.
  Each (branch, level position) keeps the held set it was certified on, and the next call tries that
  set first (its point and certificate: one factorisation, no iteration), which is what a control
  loop's slowly moving stack needs. Only when no certificate holds does the level go to ProxSuite.
  While rows keep binding, the whole-chain attempt is skipped for that stack until a level-by-level
  pass needs no QP again (a pass with held rows only does not skip it: rows that a level's own step
  crosses often do not bind at the answer, which the chain then certifies). With
  ``closed_form=False`` every level and the final minimum-norm level are QPs. Both modes give the
  same answer (the tests check it). With ``active_set=False`` the levels with inequality rows and the
  final level go to ProxSuite as before the active set (the answers differ by the QPs' tolerance).
- The level QP is posed in the free coordinates, ``zeta = zeta_cur + N y``, over ``x = (y, w_I)``::

      min  ||J_E N y - e||^2 + ||w_I||^2 + damping ||zeta_cur + N y||^2      (e = b - J_E zeta_cur)
      s.t. l_I - J_I zeta_cur <= J_I N y - w_I <= u_I - J_I zeta_cur          (own rows, (42))
           relaxed rows above and the bounds, as rows on y

  so no equality block is needed, and the fixed directions stay fixed to rounding. Equality rows
  need no slack: their least-squares term is (42) with ``w = J zeta - b`` eliminated. Before a QP,
  rows with no component left in span(N) (constant from here on) are dropped and rows that are
  parallel in span(N) are merged (bounds intersected): degenerate copies of one constraint made
  ProxSuite stall at max_iter on a feasible problem.
- Warm start and failure policy: one ProxSuite ``dense.QP`` per (branch, level position), kept
  between calls and rebuilt only when its sizes change (free dimension, a level's row count, or the
  number of inequality rows above it): constant while the stack's structure is. A failed QP is
  retried as :mod:`~uvms_wbc.solvers.qp_pool` describes (one policy, cpp/qp_pool.hpp, for both solvers); if
  all attempts fail, :class:`IterationLimitError` or :class:`SolverError` is raised, naming the
  level: nothing is returned. (:class:`~uvms_wbc.solvers.transition_stack.TransitionStack` can hold
  the previous zeta instead, flagged.)
- Implementation: the whole cascade of one call (null spaces, the certified closed-form path, the level
  QPs and their retry policy, the per-level log) runs in the compiled core (``uvms_wbc._core.Cascade``,
  sources cpp/cascade.cpp, cpp/chain.cpp, cpp/held_rows.cpp, cpp/active_set.cpp, cpp/qp_pool.cpp and .hpp,
  cpp/linalg.cpp); a level's ``J, lower, upper`` are copied straight into buffers it owns. A cascade state
  (``uvms_wbc._core.CascadeState``) is a value: :meth:`HierarchicalSolver.advance` leaves its input as is,
  so the CWBC transition steps branch below a shared solved prefix. A state knows the n of the solver
  whose ``begin`` made it, and ``advance`` refuses one of another n (:class:`~uvms_wbc.exceptions.ShapeError`).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc._core import STATUS_MAX_ITER as _STATUS_MAX_ITER
from uvms_wbc._core import Cascade, CascadeState, level_residual_norm, set_error_types, set_level_type, status_name
from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers.diagnostics import Diagnostics, SolveResult
from uvms_wbc.solvers.exceptions import (
    BoundsOrderError,
    InfeasibleStackWarning,
    IterationLimitError,
    SolverError,
    SolverOptionError,
    StackError,
)
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.options import MAX_VARIABLES, SolverOptions
from uvms_wbc.validation import as_sequence, as_vector, short_repr

Bounds = tuple[ArrayLike, ArrayLike] | None

# The compiled cascade rejects a stack entry that is not a Level (a TypeError that ``advance`` turns into the
# StackError naming it), so ``solve`` needs no Python loop over the levels; the column count it checks as well.
set_level_type(Level)
# A cascade state begun by a solver of another n is refused with the package's ShapeError (in the compiled core).
set_error_types(ShapeError)

__all__ = ["Bounds", "CascadeState", "HierarchicalSolver", "check_bounds", "check_levels", "infer_n", "solve_hierarchy"]


def check_bounds(bounds: Bounds, n: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Validate ``(lb, ub)`` variable bounds of size n (``+-inf`` allowed); ``None`` if absent or all infinite."""
    if bounds is None:
        return None
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise ShapeError("bounds must be a pair (lower, upper) of arrays of size n") from None
    lb = np.array(as_vector(lo, n, "bounds lower", allow_inf=True), dtype=float)
    ub = np.array(as_vector(hi, n, "bounds upper", allow_inf=True), dtype=float)
    bad = (lb > ub) | (lb == np.inf) | (ub == -np.inf)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise BoundsOrderError(f"bounds: variable {i} has lower={lb[i]} > upper={ub[i]}")
    if np.all(np.isinf(lb)) and np.all(np.isinf(ub)):
        return None
    return lb, ub


def bound_rows(bounds: tuple[np.ndarray, np.ndarray] | None, n: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The rows ``lb_i <= zeta_i <= ub_i`` of the variables with a finite bound, as ``(I_rows, lb, ub)``; None
    without bounds (``bounds`` as :func:`check_bounds` returns them)."""
    if bounds is None:
        return None
    lb, ub = bounds
    idx = np.flatnonzero(np.isfinite(lb) | np.isfinite(ub))
    return np.eye(n)[idx], lb[idx], ub[idx]


def infer_n(levels: Sequence[Level], n: int | None, where: str = "") -> int:
    """The number of variables: ``n`` if given, else the column count of the levels (all must agree).

    ``n`` must be an integer in ``[1, MAX_VARIABLES]`` (not ``True``, not ``2.0``), the rule of the solvers'
    constructors; ``where`` (the public function) prefixes the errors."""
    at = f"{where}: " if where else ""
    for k, lev in enumerate(levels):
        if not isinstance(lev, Level):
            raise StackError(f"{at}stack entry {k} is a {type(lev).__name__}, not a Level")
    if n is None:
        if not levels:
            raise StackError(f"{at}cannot infer n from an empty stack; pass n")
        n = levels[0].n
    elif isinstance(n, bool | np.bool_) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_VARIABLES:
        raise ShapeError(f"{at}n must be an integer in [1, {MAX_VARIABLES}], got {type(n).__name__} {short_repr(n)}")
    for k, lev in enumerate(levels):
        if lev.n != n:
            raise ShapeError(f"{at}level {k} ({lev.name!r}) has {lev.n} columns, expected n = {n}")
    return int(n)


def check_levels(levels: Sequence[Level], n: int) -> None:
    """Cheap per-step check: every entry is a Level with n columns."""
    for k, lev in enumerate(levels):
        if not isinstance(lev, Level):
            raise StackError(f"stack entry {k} is a {type(lev).__name__}, not a Level")
        if lev.J.shape[1] != n:
            raise ShapeError(f"level {k} ({lev.name!r}) has {lev.J.shape[1]} columns, expected n = {n}")


class HierarchicalSolver:
    """Stateful HWBC cascade (Algorithm 1) for stacks of :class:`Level` with ``n`` variables.

    Args:
        n: number of variables (12 for the UVMS: ``zeta = [v1; v2; qdot]``).
        bounds: optional hard variable bounds ``(lb, ub)``, arrays of size n (``+-inf`` allowed),
            placed above every level.
        options: the settings as one :class:`SolverOptions` value, or as its keywords (``damping``,
            ``closed_form``, ``eps_abs``, ``max_iter``, ``accept_tol``, ``feasibility_tol``, ``rank_tol``,
            ``violation_tol``: their meaning there); not both.

    ``solve(levels)`` returns a :class:`SolveResult`; :func:`solve_hierarchy` is the functional form.
    The lower-level API ``begin`` / ``advance`` runs a cascade in pieces and lets
    :mod:`~uvms_wbc.solvers.transitions` share a solved prefix between several stacks.
    """

    def __init__(self, n: int, bounds: Bounds = None, *, options: SolverOptions | None = None,
                 **keywords: Any) -> None:
        if not isinstance(n, int | np.integer) or isinstance(n, bool) or not 1 <= n <= MAX_VARIABLES:
            raise ShapeError(f"n must be an integer in [1, {MAX_VARIABLES}], got {short_repr(n)}")
        if options is not None and keywords:
            raise SolverOptionError(f"give options or keywords {sorted(keywords)}, not both")
        self.options = options if options is not None else SolverOptions.from_keywords(keywords)
        if not isinstance(self.options, SolverOptions):
            raise SolverOptionError(f"options must be a SolverOptions, got {type(self.options).__name__}")
        self.n = int(n)
        self.bounds = check_bounds(bounds, self.n)
        self._bound_rows = bound_rows(self.bounds, self.n)
        lb, ub = self.bounds if self.bounds is not None else (np.zeros(self.n), np.zeros(self.n))
        self._engine = Cascade(self.n, lb, ub, self.bounds is not None, self.options.core())
        self._warned_infeasible = False

    # the settings, read from the one value that holds them
    damping = property(lambda self: self.options.damping, doc="See :class:`SolverOptions`.")
    closed_form = property(lambda self: self.options.closed_form, doc="See :class:`SolverOptions`.")
    eps_abs = property(lambda self: self.options.eps_abs, doc="See :class:`SolverOptions`.")
    max_iter = property(lambda self: self.options.max_iter, doc="See :class:`SolverOptions`.")
    accept_tol = property(lambda self: self.options.accept_tol, doc="See :class:`SolverOptions`.")
    feasibility_tol = property(lambda self: self.options.feasibility_tol, doc="See :class:`SolverOptions`.")
    rank_tol = property(lambda self: self.options.rank_tol, doc="See :class:`SolverOptions`.")
    violation_tol = property(lambda self: self.options.violation_tol, doc="See :class:`SolverOptions`.")

    # ------------------------------------------------------------------ public API
    def solve(self, levels: Sequence[Level]) -> SolveResult:
        """Solve the strict cascade of ``levels`` (highest priority first); return zeta and diagnostics."""
        t0 = time.perf_counter()
        levels = as_sequence(levels, "solve: levels")
        # advance checks every entry (a Level of n columns) in the compiled core, naming a bad one
        st = self.advance(self.begin(), levels, "main", minimum_norm=True)
        z, methods, statuses, iters, total_iterations, qp_count, top_residual = st.log
        infeasible = ()
        if levels and (top_residual is None or top_residual > self.accept_tol):  # else infeasible_top is ()
            infeasible = self.infeasible_top(z, levels[0], top_residual)
        diag = Diagnostics(
            levels,
            z,
            methods,
            statuses,
            iters,
            solve_time=time.perf_counter() - t0,
            total_iterations=total_iterations,
            qp_count=qp_count,
            infeasible=infeasible,
        )
        return SolveResult(z, diag)

    def infeasible_top(self, zeta: np.ndarray, top: Level | None, residual: float | None = None) -> tuple[str, ...]:
        """``(top.name,)`` if the answer ``zeta`` leaves ``top`` with a residual above ``accept_tol`` (for
        the diagnostics' ``infeasible``), else ``()``: only the hard bounds are above the top level, so no zeta
        meets it (e.g. ``zeta_0 = 5`` against ``|zeta_0| <= 1``: the answer is 1, residual 4). Warns once per
        solver (:class:`InfeasibleStackWarning`). Off with ``damping > 0``: a damped solve leaves a residual on
        purpose. ``residual``: ``top``'s ``||w||`` at the answer if already known (the compiled cascade
        computes it)."""
        if top is None or top.rows == 0 or self.damping > 0.0:
            return ()
        if residual is None:
            residual = level_residual_norm(top, np.ascontiguousarray(zeta, dtype=float))
        if not residual > self.accept_tol:
            return ()
        if not self._warned_infeasible:
            self._warned_infeasible = True
            warnings.warn(f"the top level {top.name!r} cannot be met within the bounds: relaxed in the "
                          f"least-squares sense, residual {residual:.3g} (warned once per solver)",
                          InfeasibleStackWarning, stacklevel=3)
        return (top.name,)

    def check(self, levels: Sequence[Level]) -> None:
        """Cheap per-step check: every entry is a Level with n columns."""
        check_levels(levels, self.n)

    def reset(self) -> None:
        """Drop every ProxSuite workspace (the next solve starts cold)."""
        self._engine.reset()

    @property
    def workspace_count(self) -> int:
        """Number of ProxSuite QP objects kept for warm starts."""
        return self._engine.workspace_count

    @property
    def workspaces_built(self) -> int:
        """ProxSuite QP objects built so far (``init`` calls): constant while the stack's sizes are."""
        return self._engine.workspaces_built

    @property
    def bound_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The bounded variables as rows ``lo <= B zeta <= hi`` (``B`` rows of the identity), ``None`` if unbounded."""
        return self._bound_rows

    def begin(self) -> CascadeState:
        """An empty cascade: ``S_0`` is the variable box, the current point its min-norm point."""
        return self._engine.begin()

    def advance(
        self,
        st: CascadeState,
        levels: Sequence[Level],
        branch: str = "main",
        *,
        minimum_norm: bool = False,
    ) -> CascadeState:
        """Solve ``levels`` below the state ``st`` and return the new state (``st`` is left as is).

        With ``minimum_norm`` the final minimum-norm level is solved too, and the new state's ``z``
        is the answer (clipped to the bounds). ``branch`` names the sequence of stacks these levels
        belong to; with the level's depth it selects the ProxSuite workspace, so each branch
        warm-starts from its own past. Used by :mod:`~uvms_wbc.solvers.transitions` to share a
        solved prefix between the stacks of one transition step.

        Closed-form first: the whole chain of equality relaxations is solved and its end point
        checked once against every inequality row and bound; a feasible end point certifies every
        level at once (it lies in every level's relaxed optimal set). Otherwise the levels are
        solved one by one, each certified or handed to ProxSuite.
        """
        try:
            out = self._engine.advance(st, levels, branch, minimum_norm)
        except (TypeError, ValueError):
            check_levels(levels, self.n)   # names the entry that is not a Level of n columns
            raise
        if out.failed:
            raise self._error(out, st, levels)
        return out

    def _error(self, out: CascadeState, st: CascadeState, levels: Sequence[Level]) -> SolverError:
        """The error of a failed QP, naming its level."""
        index, branch, status, iters, attempts, primal, dual = out.failure
        name = "<minimum norm>" if index < 0 else levels[index - st.depth].name
        cls = IterationLimitError if status == _STATUS_MAX_ITER else SolverError
        return cls(
            f"ProxSuite failed on level {index} ({name!r}, branch {branch!r}): "
            f"{status_name(status)} after {iters} iterations in {attempts} attempts "
            f"(max_iter={self.max_iter}, primal residual {primal:.2e}, dual residual {dual:.2e})",
            level_name=name,
            level_index=index,
            branch=branch,
            status=status_name(status),
            iterations=iters,
        )


def solve_hierarchy(
    levels: Sequence[Level],
    n: int | None = None,
    bounds: Bounds = None,
    **options: Any,
) -> np.ndarray:
    """HWBC (Algorithm 1): the strict-priority solution zeta (n,) of ``levels``, highest first.

    ``options`` go to :class:`HierarchicalSolver` (``damping``, ``closed_form``, ``eps_abs``, ...).
    For diagnostics, or to reuse workspaces across control steps, use ``HierarchicalSolver.solve``.
    """
    levels = as_sequence(levels, "solve_hierarchy: levels")
    n = infer_n(levels, n, "solve_hierarchy")
    return HierarchicalSolver(n, bounds, **options).solve(levels).zeta
