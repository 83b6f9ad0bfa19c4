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
  minimum-norm point) is computed first. If its end point satisfies every inequality row and bound
  it lies in every level's relaxed optimal set, which certifies every level at once (a
  relaxation's minimiser that is feasible is a minimiser), and no QP is solved. Otherwise the
  levels are taken one by one: a level whose closed-form point is feasible (or an inequality-only
  level whose rows the current point satisfies, ``w* = 0``) is certified; the others go to
  ProxSuite. (While rows keep binding, the whole-chain attempt is skipped for that stack until a
  level-by-level pass needs no QP again.) With ``closed_form=False`` every level and the final
  minimum-norm level are QPs. Both modes give the same answer (the tests check it).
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
  between calls in a :class:`~uvms_wbc.solvers.qp_pool.QPPool`, rebuilt only when its sizes change
  (free dimension, a level's row count, or the number of inequality rows above it): constant while
  the stack's structure is. A failed QP is retried as the pool's docstring says; if all attempts
  fail, :class:`IterationLimitError` or :class:`SolverError` is raised, naming the level: nothing is
  returned. (:class:`~uvms_wbc.solvers.transition_stack.TransitionStack` can hold the previous zeta
  instead, flagged.) The null-space helpers are in :mod:`~uvms_wbc.solvers.null_space`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers.diagnostics import CLOSED_FORM, EMPTY, QP, SOLVED, Diagnostics, SolveResult
from uvms_wbc.solvers.exceptions import (
    BoundsOrderError,
    InfeasibleStackWarning,
    SolverOptionError,
    StackError,
)
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.null_space import DEAD_ROW, ls_increment, merge_parallel_rows, numerical_rank, svd
from uvms_wbc.solvers.qp_pool import QPPool, Workspace
from uvms_wbc.validation import as_vector

Bounds = tuple[ArrayLike, ArrayLike] | None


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


def infer_n(levels: Sequence[Level], n: int | None) -> int:
    """The number of variables: ``n`` if given, else the column count of the levels (all must agree)."""
    if n is None:
        if not levels:
            raise StackError("cannot infer n from an empty stack; pass n")
        n = levels[0].n
    for k, lev in enumerate(levels):
        if not isinstance(lev, Level):
            raise StackError(f"stack entry {k} is a {type(lev).__name__}, not a Level")
        if lev.n != n:
            raise ShapeError(f"level {k} ({lev.name!r}) has {lev.n} columns, expected n = {n}")
    return int(n)


def check_levels(levels: Sequence[Level], n: int) -> None:
    """Cheap per-step check: every entry is a Level with n columns."""
    for k, lev in enumerate(levels):
        if not isinstance(lev, Level):
            raise StackError(f"stack entry {k} is a {type(lev).__name__}, not a Level")
        if lev.J.shape[1] != n:
            raise ShapeError(f"level {k} ({lev.name!r}) has {lev.J.shape[1]} columns, expected n = {n}")


class CascadeState:
    """What the levels solved so far leave: the current point and the rows that bind the rest.

    ``z`` is a point of ``S_k``; ``N`` an orthonormal basis (n x d) of the directions still free
    (``None`` = all of R^n); ``C, cl, cu`` the stacked inequality rows of the levels so far with
    their relaxed bounds. ``methods``, ``statuses``, ``iters`` log one entry per level.
    """

    __slots__ = (
        "C",
        "N",
        "cl",
        "csq",
        "cu",
        "depth",
        "iters",
        "methods",
        "qp_count",
        "statuses",
        "total_iterations",
        "z",
    )

    def __init__(self, z: np.ndarray) -> None:
        self.z = z
        self.N: np.ndarray | None = None
        self.C: np.ndarray | None = None
        self.cl: np.ndarray | None = None
        self.cu: np.ndarray | None = None
        self.csq: np.ndarray | None = None  # squared row norms of C
        self.depth = 0
        self.methods: list[str] = []
        self.statuses: list[str] = []
        self.iters: list[int] = []
        self.total_iterations = 0
        self.qp_count = 0

    def copy(self) -> CascadeState:
        """A branch: later levels on the copy leave this state unchanged (arrays are never mutated)."""
        c = CascadeState.__new__(CascadeState)
        c.z, c.N, c.C, c.cl, c.cu, c.csq = self.z, self.N, self.C, self.cl, self.cu, self.csq
        c.depth = self.depth
        c.methods, c.statuses, c.iters = list(self.methods), list(self.statuses), list(self.iters)
        c.total_iterations, c.qp_count = self.total_iterations, self.qp_count
        return c

    @property
    def free_dim(self) -> int:
        """Dimension d of the directions still free."""
        return self.z.shape[0] if self.N is None else self.N.shape[1]


class HierarchicalSolver:
    """Stateful HWBC cascade (Algorithm 1) for stacks of :class:`Level` with ``n`` variables.

    Args:
        n: number of variables (12 for the UVMS: ``zeta = [v1; v2; qdot]``).
        bounds: optional hard variable bounds ``(lb, ub)``, arrays of size n (``+-inf`` allowed),
            placed above every level.
        damping: ``lambda >= 0``; adds ``lambda ||zeta||^2`` to every level's objective (damped least
            squares) to bound zeta near singular Jacobians. 0 gives the exact cascade.
        closed_form: try the certified closed-form step before each QP (see the module docstring).
        eps_abs: ProxSuite absolute tolerance.
        max_iter: ProxSuite iteration limit per QP.
        accept_tol: a QP stopped by ``max_iter`` is still accepted (status ``"inaccurate"``) when its
            primal and dual residuals are below this and its duality gap below
            ``sqrt(accept_tol) * (1 + |objective|)``; 0 makes every stop an error.
        feasibility_tol: widening of the fixed inequality rows of the levels above, and the tolerance
            of the closed-form certificate and of the bounds.
        rank_tol: singular values below ``rank_tol * max(1, s_max)`` do not fix a direction.
        violation_tol: an inequality row with ``|w*| > violation_tol`` is frozen as an equality.

    ``solve(levels)`` returns a :class:`SolveResult`; :func:`solve_hierarchy` is the functional form.
    The lower-level API ``begin`` / ``advance`` runs a cascade in pieces and lets
    :mod:`~uvms_wbc.solvers.transitions` share a solved prefix between several stacks.
    """

    def __init__(
        self,
        n: int,
        bounds: Bounds = None,
        *,
        damping: float = 0.0,
        closed_form: bool = True,
        eps_abs: float = 1e-9,
        max_iter: int = 200,
        accept_tol: float = 1e-6,
        feasibility_tol: float = 1e-8,
        rank_tol: float = 1e-9,
        violation_tol: float = 1e-7,
    ) -> None:
        if not isinstance(n, int | np.integer) or n < 1:
            raise ShapeError(f"n must be a positive integer, got {n!r}")
        for label, val in (
            ("damping", damping),
            ("eps_abs", eps_abs),
            ("accept_tol", accept_tol),
            ("feasibility_tol", feasibility_tol),
            ("rank_tol", rank_tol),
            ("violation_tol", violation_tol),
        ):
            if not np.isfinite(val) or val < 0.0:
                raise SolverOptionError(f"{label} must be a finite number >= 0, got {val!r}")
        if int(max_iter) < 1:
            raise SolverOptionError(f"max_iter must be >= 1, got {max_iter!r}")
        self.n = int(n)
        self.bounds = check_bounds(bounds, self.n)
        self.damping = float(damping)
        self.closed_form = bool(closed_form)
        self.eps_abs = float(eps_abs)
        self.max_iter = int(max_iter)
        self.accept_tol = float(accept_tol)
        self.feasibility_tol = float(feasibility_tol)
        self.rank_tol = float(rank_tol)
        self.violation_tol = float(violation_tol)
        if self.bounds is None:
            self._z0 = np.zeros(self.n)
            self._lbt = self._ubt = None
        else:
            lb, ub = self.bounds
            self._z0 = np.clip(np.zeros(self.n), lb, ub)
            self._lbt = lb - self.feasibility_tol
            self._ubt = ub + self.feasibility_tol
            self._bounded = np.flatnonzero(np.isfinite(lb) | np.isfinite(ub))
            self._bound_rows = np.eye(self.n)[self._bounded]
        self.pool = QPPool(self.eps_abs, self.max_iter, self.accept_tol)
        """The warm-started level QPs and their retry policy."""
        self._chain_failed: dict[tuple[str, int], bool] = {}
        self._warned_infeasible = False

    # ------------------------------------------------------------------ public API
    def solve(self, levels: Sequence[Level]) -> SolveResult:
        """Solve the strict cascade of ``levels`` (highest priority first); return zeta and diagnostics."""
        t0 = time.perf_counter()
        self.check(levels)
        st = self.advance(self.begin(), levels, "main", minimum_norm=True)
        diag = Diagnostics(
            levels,
            st.z,
            st.methods,
            st.statuses,
            st.iters,
            solve_time=time.perf_counter() - t0,
            total_iterations=st.total_iterations,
            qp_count=st.qp_count,
        )
        self.flag_infeasible(diag, levels[0] if levels else None)
        return SolveResult(st.z, diag)

    def flag_infeasible(self, diag: Diagnostics, top: Level | None) -> None:
        """Flag ``top`` in ``diag.infeasible`` if the answer leaves it with a residual above ``accept_tol``:
        only the hard bounds are above the top level, so no zeta meets it (e.g. ``zeta_0 = 5`` against
        ``|zeta_0| <= 1``: the answer is 1, residual 4). Warns once per solver (:class:`InfeasibleStackWarning`).
        Off with ``damping > 0``: a damped solve leaves a residual on purpose."""
        if top is None or top.rows == 0 or self.damping > 0.0:
            return
        residual = top.residual_norm(diag._zeta)
        if not residual > self.accept_tol:
            return
        diag.infeasible = (top.name,)
        if not self._warned_infeasible:
            self._warned_infeasible = True
            warnings.warn(f"the top level {top.name!r} cannot be met within the bounds: relaxed in the "
                          f"least-squares sense, residual {residual:.3g} (warned once per solver)",
                          InfeasibleStackWarning, stacklevel=3)

    def check(self, levels: Sequence[Level]) -> None:
        """Cheap per-step check: every entry is a Level with n columns."""
        check_levels(levels, self.n)

    def reset(self) -> None:
        """Drop every ProxSuite workspace (the next solve starts cold)."""
        self.pool.clear()
        self._chain_failed.clear()

    @property
    def workspace_count(self) -> int:
        """Number of ProxSuite QP objects kept for warm starts."""
        return len(self.pool)

    @property
    def workspaces_built(self) -> int:
        """ProxSuite QP objects built so far (``init`` calls): constant while the stack's sizes are."""
        return self.pool.workspaces_built

    @property
    def start_point(self) -> np.ndarray:
        """The minimum-norm point of the variable box (the cascade's start, ``S_0``)."""
        return self._z0

    @property
    def bound_rows(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The bounded variables as rows ``lo <= B zeta <= hi`` (``B`` rows of the identity), ``None`` if unbounded."""
        if self.bounds is None:
            return None
        idx = self._bounded
        return self._bound_rows, self.bounds[0][idx], self.bounds[1][idx]

    def begin(self) -> CascadeState:
        """An empty cascade: ``S_0`` is the variable box, the current point its min-norm point."""
        return CascadeState(self._z0)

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
        cache: list[Any] | None = None
        skip = self._chain_failed.get((branch, st.depth), False)
        if self.closed_form and not skip:
            out, cache = self._chain(st, levels, minimum_norm)
            if out is not None:
                return out
        new = st.copy()
        qps = new.qp_count
        for k, lev in enumerate(levels):
            self._push(new, lev, branch, None if cache is None else cache[k])
        if minimum_norm:
            self._finish(new, branch)
        # While inequality rows bind, the whole-chain attempt fails every step: skip it until a
        # level-by-level pass gets through without a QP again (each level is still certified).
        self._chain_failed[(branch, st.depth)] = new.qp_count > qps
        return new

    # ------------------------------------------------------------------ internals
    def _chain(
        self, st: CascadeState, levels: Sequence[Level], minimum_norm: bool
    ) -> tuple[CascadeState | None, list[Any]]:
        """Closed-form cascade of the equality relaxations, certified by one feasibility check.

        Returns the new state (or None if the end point violates an inequality row or a bound) and
        the per-level SVDs, which the level-by-level pass reuses while its free subspace is the same.
        """
        z = st.z
        N = st.N
        cache: list[Any] = []
        ineq: list[Level] = []
        for lev in levels:
            JE = lev.J_eq
            entry = None
            if JE is not None and (N is None or N.shape[1] > 0):
                U, s, Vt = svd(JE if N is None else JE @ N)
                rank = self._rank(s)
                NV = Vt.T if N is None else N @ Vt.T
                z = z + self._ls_increment(U, s, NV, rank, lev.b_eq - JE @ z, z)  # type: ignore[operator]
                N_out = NV[:, rank:] if rank else N
                entry = (N, U, s, Vt, rank, NV, N_out)
                N = N_out
            cache.append(entry)
            if lev.J_ineq is not None:
                ineq.append(lev)
        if minimum_norm:
            if N is None:
                z = np.zeros(self.n)
            elif N.shape[1] > 0:
                z = z - N @ (N.T @ z)
        if not self._certify_all(st, z):
            return None, cache
        tol = self.feasibility_tol
        for lev in ineq:
            v = lev.J_ineq @ z  # type: ignore[operator]
            if (v < lev.lower_ineq - tol).any() or (v > lev.upper_ineq + tol).any():  # type: ignore[operator]
                return None, cache
        out = st.copy()
        out.z = self._clip(z) if minimum_norm else z
        out.N = N
        out.depth += len(levels)
        for lev in levels:
            out.methods.append(CLOSED_FORM if lev.J.shape[0] else EMPTY)
            out.statuses.append(SOLVED)
            out.iters.append(0)
        for lev in ineq:
            self._append_rows(out, lev.J_ineq, lev.lower_ineq - tol, lev.upper_ineq + tol)  # type: ignore[arg-type, operator]
        return out, cache

    def _push(self, st: CascadeState, level: Level, branch: str, entry: Any) -> None:
        """Solve one level over ``S_{k-1}`` (the state) and leave ``S_k`` in the state."""
        key = (branch, st.depth)
        st.depth += 1
        if level.J.shape[0] == 0:
            st.methods.append(EMPTY)
            st.statuses.append(SOLVED)
            st.iters.append(0)
            return
        z = st.z
        N = st.N
        JE = level.J_eq
        JI = level.J_ineq
        free = N is None or N.shape[1] > 0
        rank = 0
        NV = N_out = None
        dec = None
        zc = z
        if JE is not None and free:
            if entry is not None and entry[0] is N:
                _, U, s, Vt, rank, NV, N_out = entry
            else:
                U, s, Vt = svd(JE if N is None else JE @ N)
                rank = self._rank(s)
                NV = Vt.T if N is None else N @ Vt.T
                N_out = NV[:, rank:]
            dec = (U, s, Vt, rank)
            if self.closed_form:
                zc = z + self._ls_increment(U, s, NV, rank, level.b_eq - JE @ z, z)  # type: ignore[operator]
        if not free or (self.closed_form and self._certify(st, zc, level, zc is not z)):
            # certified closed-form step (or nothing left free: the level only reads its residual)
            st.z = zc
            st.methods.append(CLOSED_FORM)
            st.statuses.append(SOLVED)
            st.iters.append(0)
            if JI is not None:
                v = JI @ zc
                w = v - np.clip(v, level.lower_ineq, level.upper_ineq)
                tol = self.feasibility_tol
                self._append_rows(st, JI, level.lower_ineq + w - tol, level.upper_ineq + w + tol)  # type: ignore[operator]
        else:
            zq, status, iters = self._level_qp(st, level, key, dec)
            st.z = zq
            st.methods.append(QP)
            st.statuses.append(status)
            st.iters.append(iters)
            if JI is not None:
                v = JI @ zq
                w = v - np.clip(v, level.lower_ineq, level.upper_ineq)
                tol = self.feasibility_tol
                viol = np.abs(w) > self.violation_tol
                keep = ~viol
                if keep.all():
                    self._append_rows(st, JI, level.lower_ineq + w - tol, level.upper_ineq + w + tol)  # type: ignore[operator]
                elif keep.any():
                    lo = (level.lower_ineq + w - tol)[keep]  # type: ignore[operator]
                    hi = (level.upper_ineq + w + tol)[keep]  # type: ignore[operator]
                    self._append_rows(st, JI[keep], lo, hi)
                if viol.any():
                    # A violated row sits at bound + w* at every optimal point: freeze its direction
                    # (and drop it from the inequality rows, where it would only be a degenerate copy).
                    R = JI[viol] if JE is None else np.vstack((JE, JI[viol]))
                    _, s, Vt = svd(R if N is None else R @ N)
                    rank = self._rank(s)
                    NV = Vt.T if N is None else N @ Vt.T
                    N_out = NV[:, rank:]
        if rank > 0:
            st.N = N_out

    def _finish(self, st: CascadeState, branch: str) -> None:
        """The final minimum-norm level: the least-norm point of ``S_N``, clipped to the bounds."""
        N = st.N
        if N is not None and N.shape[1] == 0:
            z = st.z  # nothing left free
        else:
            zc = np.zeros(self.n) if N is None else st.z - N @ (N.T @ st.z)
            if self.closed_form and self._certify_all(st, zc):
                z = zc
            else:
                z = self._final_qp(st, branch)
        st.z = self._clip(z)

    def _rank(self, s: np.ndarray) -> int:
        return numerical_rank(s, self.rank_tol)

    def _ls_increment(
        self, U: np.ndarray, s: np.ndarray, NV: np.ndarray, rank: int, e: np.ndarray, z: np.ndarray
    ) -> np.ndarray:
        return ls_increment(U, s, NV, rank, e, z, self.damping)

    def _certify(self, st: CascadeState, zc: np.ndarray, level: Level, moved: bool) -> bool:
        """Is ``zc`` feasible for the level's inequality rows (and, if it moved, for all rows above)?"""
        JI = level.J_ineq
        if JI is not None:
            tol = self.feasibility_tol
            v = JI @ zc
            if (v < level.lower_ineq - tol).any() or (v > level.upper_ineq + tol).any():  # type: ignore[operator]
                return False
        return not moved or self._certify_all(st, zc)

    def _certify_all(self, st: CascadeState, zc: np.ndarray) -> bool:
        if st.C is not None:
            v = st.C @ zc
            if (v < st.cl).any() or (v > st.cu).any():  # type: ignore[operator]
                return False
        if self._lbt is not None and ((zc < self._lbt).any() or (zc > self._ubt).any()):  # type: ignore[operator]
            return False
        return True

    @staticmethod
    def _append_rows(st: CascadeState, J: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """Append relaxed inequality rows ``lo <= J zeta <= hi`` (new arrays: branches share the old)."""
        sq = np.einsum("ij,ij->i", J, J)
        if st.C is None:
            st.C, st.cl, st.cu, st.csq = J, lo, hi, sq
        else:
            st.C = np.vstack((st.C, J))
            st.cl = np.concatenate((st.cl, lo))  # type: ignore[arg-type]
            st.cu = np.concatenate((st.cu, hi))  # type: ignore[arg-type]
            st.csq = np.concatenate((st.csq, sq))  # type: ignore[arg-type]

    def _reduced_rows(self, st: CascadeState) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The rows above and the bounds as ``lo <= G y <= hi`` on the free coordinates y.

        Rows with no component left in span(N) are constant from here on and dropped; rows
        parallel in span(N) are merged into one with the intersected interval.
        """
        z, N = st.z, st.N
        Gs, los, his, scales = [], [], [], []
        if st.C is not None:
            C = st.C
            v = C @ z
            Gs.append(C if N is None else C @ N)
            los.append(st.cl - v)  # type: ignore[operator]
            his.append(st.cu - v)  # type: ignore[operator]
            scales.append(st.csq)
        if self.bounds is not None:
            idx = self._bounded
            Gs.append(self._bound_rows if N is None else N[idx])
            los.append(self.bounds[0][idx] - z[idx])
            his.append(self.bounds[1][idx] - z[idx])
            scales.append(np.ones(idx.shape[0]))
        if not Gs:
            return None
        G = Gs[0] if len(Gs) == 1 else np.vstack(Gs)
        lo = los[0] if len(los) == 1 else np.concatenate(los)
        hi = his[0] if len(his) == 1 else np.concatenate(his)
        sq = np.einsum("ij,ij->i", G, G)
        if N is not None:  # rows orthogonal to span(N) are constant from here on
            live = sq > DEAD_ROW * (scales[0] if len(scales) == 1 else np.concatenate(scales))
            if not live.all():
                G, lo, hi, sq = G[live], lo[live], hi[live], sq[live]
        m = G.shape[0]
        if m == 0:
            return None
        return merge_parallel_rows(G, lo, hi, sq)

    def _level_qp(self, st: CascadeState, level: Level, key: tuple[str, int], dec: Any) -> tuple[np.ndarray, str, int]:
        """The level QP in the free coordinates; returns the new zeta (clipped to the bounds).

        The projected rows are cleaned first: ``J_E N`` is rebuilt from its SVD truncated at the
        numerical rank, and an inequality row with no component left in span(N) gets an exact
        zero row. Rounding noise of 1e-16 in a row that the levels above have frozen would
        otherwise be "used" by the QP, at the price of |y| ~ 1e16.
        """
        z, N = st.z, st.N
        d = st.free_dim
        JE, JI = level.J_eq, level.J_ineq
        s = 0 if JI is None else JI.shape[0]
        rows = self._reduced_rows(st)
        m = 0 if rows is None else rows[0].shape[0]
        Hy = gy = None
        if dec is not None and dec[3] > 0:
            U, sv, Vt, r = dec
            Vr = Vt[:r].T * sv[:r]  # V_r S_r: M^T M = Vr Vr^T, M^T e = Vr U_r^T e
            Hy = Vr @ Vr.T
            gy = -(Vr @ (U[:, :r].T @ (level.b_eq - JE @ z)))  # type: ignore[operator]
        JN = None
        if JI is not None:
            JN = JI if N is None else JI @ N
            if N is not None:
                dead = np.einsum("ij,ij->i", JN, JN) <= DEAD_ROW * np.einsum("ij,ij->i", JI, JI)
                if dead.any():
                    JN = JN.copy()
                    JN[dead] = 0.0
        lam = self.damping

        def fill(ws: Workspace) -> None:
            H, g = ws.H, ws.g
            if Hy is not None:
                H[:d, :d] = Hy
                g[:d] = gy
            else:
                H[:d, :d] = 0.0
                g[:d] = 0.0
            if lam:
                H[ws.diag] += lam
                g[:d] += lam * (z if N is None else N.T @ z)
            if rows is not None:
                ws.C[:m, :d] = rows[0]  # type: ignore[index]
                ws.l[:m] = rows[1]  # type: ignore[index]
                ws.u[:m] = rows[2]  # type: ignore[index]
            if s:
                v = JI @ z  # type: ignore[operator]
                ws.C[m:, :d] = JN  # type: ignore[index]
                ws.l[m:] = level.lower_ineq - v  # type: ignore[index, operator]
                ws.u[m:] = level.upper_ineq - v  # type: ignore[index, operator]

        x, status, iters = self._run(key, d, s, m + s, fill, st, level.name, st.depth - 1)
        y = x[:d]
        return self._clip(z + (y if N is None else N @ y)), status, iters

    def _final_qp(self, st: CascadeState, branch: str) -> np.ndarray:
        """``min ||zeta_cur + N y||`` over the rows above and the bounds."""
        z, N = st.z, st.N
        d = st.free_dim
        rows = self._reduced_rows(st)
        m = 0 if rows is None else rows[0].shape[0]

        def fill(ws: Workspace) -> None:
            ws.H[ws.diag] = 1.0
            ws.g[:] = z if N is None else N.T @ z
            if rows is not None:
                ws.C[:m] = rows[0]  # type: ignore[index]
                ws.l[:] = rows[1]  # type: ignore[index]
                ws.u[:] = rows[2]  # type: ignore[index]

        x, _, _ = self._run((branch, "final"), d, 0, m, fill, st, "<minimum norm>", -1)
        return z + (x if N is None else N @ x)

    def _clip(self, z: np.ndarray) -> np.ndarray:
        """Put a QP answer back inside the hard bounds (ProxSuite may leave them by ~eps_abs), so the
        next level's fixed directions ``Q z`` pass through a point of the box."""
        if self.bounds is None:
            return z
        return np.clip(z, self.bounds[0], self.bounds[1])

    def _run(
        self,
        key: tuple[str, int | str],
        d: int,
        s: int,
        nc: int,
        fill: Any,
        st: CascadeState,
        name: str,
        index: int,
    ) -> tuple[np.ndarray, str, int]:
        """Solve a level QP in the pool (its retry policy), counting the solves in ``st``."""
        pool = self.pool
        q0, i0 = pool.qp_count, pool.total_iterations
        try:
            return pool.run(key, d, s, nc, fill, name, index)
        finally:
            st.qp_count += pool.qp_count - q0
            st.total_iterations += pool.total_iterations - i0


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
    n = infer_n(levels, n)
    return HierarchicalSolver(n, bounds, **options).solve(levels).zeta
