"""HWBC: the strict-priority cascade of Algorithm 1 (paper (42)) on ProxSuite's dense QP.

Problem. Levels ``L_1 .. L_N`` (highest first), each ``lower_k <= J_k zeta <= upper_k``, and optional
hard variable bounds ``lb <= zeta <= ub`` above every level. Level k minimises its slack
``||w_k||^2`` over the set ``S_{k-1}`` that the levels above leave free:

    S_0 = {lb <= zeta <= ub},
    S_k = argmin_{zeta in S_{k-1}} ||w_k(zeta)||^2,   w_k(zeta) = J_k zeta - clip(J_k zeta, lower_k, upper_k),

and the answer is the minimum-norm point of ``S_N`` (a final level ``min ||zeta||^2``), so it is
unique. No lower level can make a higher level's residual worse, by construction.

Formulation of one level (our choice; exact, see the notes in the docstrings below):

- The rows of level k split into equality rows E (``lower == upper``, target ``b``) and inequality
  rows I. The level QP over ``x = (zeta, w_I)`` is::

      min  ||J_E zeta - b||^2 + ||w_I||^2 + damping ||zeta||^2
      s.t. lower_I <= J_I zeta - w_I <= upper_I          (own inequality rows, slacked as in (42))
           Q zeta = Q zeta_cur                           (fixed directions of the levels above)
           l_j + w_j* - tol <= J_j zeta <= u_j + w_j* + tol   for every inequality row j above
           lb <= zeta <= ub                              (ProxSuite box)

  Equality rows need no slack variable: their least-squares term goes into the objective, which is
  the same optimum as (42) with ``w = J zeta - b`` eliminated.
- What the levels above fix is kept in two forms. The *fixed directions*: at level k the solution
  makes ``J_E zeta`` (and ``J_r zeta = bound + w_r*`` for every violated inequality row) the same at
  every optimal point, so these rows are frozen. We freeze them as an orthonormal basis ``Q`` of the
  row space they add (from an SVD of the rows projected on the free subspace ``N``), with the
  right-hand side ``Q zeta_cur`` taken from the current point. So the equality block is always
  well conditioned and consistent, even when a lower level repeats a higher level's rows
  (rank-deficient stacks): no 1e-9 infeasibility can build up. The *relaxed inequality rows* of
  (42) stay as inequality rows, widened by ``tol`` (``feasibility_tol``).
- Closed-form certificate (``closed_form=True``, the default). Before calling ProxSuite, each
  level solves its equality relaxation (drop every inequality row, minimise over the affine set
  ``zeta_cur + span(N)``) by an SVD. If that point satisfies every inequality row of the level and
  above and the bounds, it is optimal for the level (a relaxation's minimiser that is feasible is a
  minimiser), and the QP is skipped. An inequality-only level whose rows the current point already
  satisfies has ``w* = 0`` and needs no QP either. Otherwise ProxSuite solves the level QP above.
  With ``closed_form=False`` every level (and the final minimum-norm level) goes through ProxSuite.
  Both modes give the same answer (the tests check it).
- Warm start: one ProxSuite ``dense.QP`` per (branch, level position), kept between calls; its
  ``initial_guess`` is set to WARM_START_WITH_PREVIOUS_RESULT before ``init`` (changing it after
  ``init`` segfaults ProxSuite 0.8), and later calls use ``update`` + ``solve``. A workspace is
  rebuilt only when its sizes change (a level's row count, the rank of the fixed directions, or the
  number of inequality rows above it).
- Failure policy: a QP that ends in any status other than PROXQP_SOLVED (or with a non-finite x) is
  retried once on a freshly built workspace (a run stopped by ``max_iter`` whose residuals are below
  ``accept_tol`` is kept instead, reported as ``"inaccurate"``); if that fails too, :class:`IterationLimitError`
  (status MAX_ITER_REACHED) or :class:`SolverError` is raised, naming the level. Nothing is
  returned in that case. (:class:`~uvms_wbc.solvers.transitions.TransitionStack` can hold the
  previous zeta instead, flagged.)
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import proxsuite
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers.diagnostics import (
    CLOSED_FORM,
    EMPTY,
    INACCURATE,
    QP,
    SOLVED,
    Diagnostics,
    SolveResult,
)
from uvms_wbc.solvers.exceptions import BoundsOrderError, IterationLimitError, SolverError, StackError
from uvms_wbc.solvers.level import Level
from uvms_wbc.validation import as_vector

try:  # LAPACK called directly is about twice as fast as numpy.linalg.svd on 3 x 12 matrices
    from scipy.linalg.lapack import dgesdd as _dgesdd
except ImportError:  # pragma: no cover - scipy comes with qpsolvers
    _dgesdd = None

_PQ = proxsuite.proxqp
_DENSE = _PQ.dense
_STATUS_SOLVED = _PQ.QPSolverOutput.PROXQP_SOLVED
_STATUS_MAX_ITER = _PQ.QPSolverOutput.PROXQP_MAX_ITER_REACHED
_WARM = _PQ.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT

Bounds = tuple[ArrayLike, ArrayLike] | None


def _svd(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full SVD ``M = U diag(s) Vt`` (U: r x r, s: min(r, d), Vt: d x d)."""
    if _dgesdd is not None:
        u, s, vt, info = _dgesdd(M, compute_uv=1, full_matrices=1)
        if info == 0:
            return u, s, vt
    u, s, vt = np.linalg.svd(M, full_matrices=True)
    return u, s, vt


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


class CascadeState:
    """What the levels solved so far leave: the current point and the fixed rows.

    ``z`` is a point of ``S_k``; ``N`` an orthonormal basis (n x d) of the directions still free
    (``None`` = all of R^n); ``Q[:nq]`` orthonormal rows spanning the fixed directions (the
    complement of N); ``C, cl, cu`` the stacked inequality rows of the levels so far with their
    relaxed bounds.
    """

    __slots__ = (
        "C",
        "N",
        "Q",
        "cl",
        "cu",
        "depth",
        "iters",
        "methods",
        "nq",
        "qp_count",
        "statuses",
        "total_iterations",
        "z",
    )

    def __init__(self, z: np.ndarray) -> None:
        self.z = z
        self.N: np.ndarray | None = None
        self.Q = np.empty((z.shape[0], z.shape[0]))
        self.nq = 0
        self.C: np.ndarray | None = None
        self.cl: np.ndarray | None = None
        self.cu: np.ndarray | None = None
        self.depth = 0
        self.methods: list[str] = []
        self.statuses: list[str] = []
        self.iters: list[int] = []
        self.total_iterations = 0
        self.qp_count = 0

    def copy(self) -> CascadeState:
        """A branch: later pushes on the copy leave this state unchanged."""
        c = CascadeState.__new__(CascadeState)
        c.z, c.N, c.C, c.cl, c.cu = self.z, self.N, self.C, self.cl, self.cu
        c.Q = self.Q.copy()
        c.nq = self.nq
        c.depth = self.depth
        c.methods, c.statuses, c.iters = list(self.methods), list(self.statuses), list(self.iters)
        c.total_iterations, c.qp_count = self.total_iterations, self.qp_count
        return c

    def fixed_rank(self) -> int:
        """Number of fixed directions (rows of Q)."""
        return self.nq

    def fix(self, q: np.ndarray) -> None:
        """Append fixed directions (orthonormal rows, orthogonal to those already fixed)."""
        r = q.shape[0]
        self.Q[self.nq : self.nq + r] = q
        self.nq += r


class _Workspace:
    """One ProxSuite dense QP of fixed sizes and its preallocated data, reused across steps."""

    __slots__ = ("A", "C", "H", "b", "box", "diag", "fresh", "g", "l", "lb", "qp", "sig", "u", "ub")

    def __init__(
        self,
        n: int,
        s: int,
        nq: int,
        nc: int,
        bounds: tuple[np.ndarray, np.ndarray] | None,
        eps_abs: float,
        max_iter: int,
    ) -> None:
        nv = n + s
        self.sig = (s, nq, nc)
        self.box = bounds is not None
        self.qp = _DENSE.QP(nv, nq, nc, self.box)
        st = self.qp.settings
        st.initial_guess = _WARM  # must precede init (ProxSuite 0.8 segfaults otherwise)
        st.eps_abs = eps_abs
        st.eps_rel = 0.0
        st.max_iter = max_iter
        st.verbose = False
        # Our QPs are feasible and bounded by construction (the current point is feasible, the
        # objective is >= 0); ProxSuite's infeasibility tests give false alarms on these degenerate
        # problems (seen: PRIMAL_INFEASIBLE from a cold start on a feasible box-limited QP).
        st.eps_primal_inf = 0.0  # 1e-14 still gave false alarms; 0 switches the tests off
        st.eps_dual_inf = 0.0
        # With a semidefinite H (slack-only objectives) ProxSuite can stop on small residuals at a
        # point that is not optimal (seen: duality gap 0.45 reported as SOLVED); test the gap too.
        st.check_duality_gap = True
        st.eps_duality_gap_abs = 10.0 * eps_abs
        st.eps_duality_gap_rel = 1e-7
        self.H = np.zeros((nv, nv))
        if s:
            self.H[n:, n:] = np.eye(s)
        self.diag = (np.arange(n), np.arange(n))
        self.g = np.zeros(nv)
        self.A = np.zeros((nq, nv)) if nq else None
        self.b = np.zeros(nq) if nq else None
        self.C = np.zeros((nc, nv)) if nc else None
        if s:
            self.C[nc - s :, n:] = -np.eye(s)  # type: ignore[index]
        self.l = np.zeros(nc) if nc else None
        self.u = np.zeros(nc) if nc else None
        if bounds is not None:
            self.lb = np.full(nv, -np.inf)
            self.ub = np.full(nv, np.inf)
            self.lb[:n], self.ub[:n] = bounds
        else:
            self.lb = self.ub = None
        self.fresh = True

    def run(self) -> tuple[np.ndarray, Any, int]:
        """init (first call) or update, then solve; return a copy of x, the status and iterations."""
        qp = self.qp
        if self.fresh:
            if self.box:
                qp.init(self.H, self.g, self.A, self.b, self.C, self.l, self.u, self.lb, self.ub)
            else:
                qp.init(self.H, self.g, self.A, self.b, self.C, self.l, self.u)
            self.fresh = False
        elif self.box:
            qp.update(self.H, self.g, self.A, self.b, self.C, self.l, self.u, l_box=self.lb, u_box=self.ub)
        else:
            qp.update(self.H, self.g, self.A, self.b, self.C, self.l, self.u)
        qp.solve()
        res = qp.results
        return res.x.copy(), res.info.status, int(res.info.iter)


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
            primal and dual residuals and duality gap are below this; 0 makes every stop an error.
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
                raise ValueError(f"{label} must be a finite number >= 0, got {val!r}")
        if int(max_iter) < 1:
            raise ValueError(f"max_iter must be >= 1, got {max_iter!r}")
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
        self._ws: dict[tuple[str, int | str], _Workspace] = {}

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
        return SolveResult(st.z, diag)

    def check(self, levels: Sequence[Level]) -> None:
        """Cheap per-step check: every entry is a Level with n columns."""
        n = self.n
        for k, lev in enumerate(levels):
            if not isinstance(lev, Level):
                raise StackError(f"stack entry {k} is a {type(lev).__name__}, not a Level")
            if lev.J.shape[1] != n:
                raise ShapeError(f"level {k} ({lev.name!r}) has {lev.J.shape[1]} columns, expected n = {n}")

    def reset(self) -> None:
        """Drop every ProxSuite workspace (the next solve starts cold)."""
        self._ws.clear()

    @property
    def workspace_count(self) -> int:
        """Number of ProxSuite QP objects kept for warm starts."""
        return len(self._ws)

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
        if self.closed_form:
            out, cache = self._chain(st, levels, minimum_norm)
            if out is not None:
                return out
        new = st.copy()
        for k, lev in enumerate(levels):
            self._push(new, lev, branch, None if cache is None else cache[k])
        if minimum_norm:
            self._finish(new, branch)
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
        fixed: list[np.ndarray] = []
        cache: list[Any] = []
        ineq: list[Level] = []
        for lev in levels:
            JE = lev._JE
            entry = None
            if JE is not None and (N is None or N.shape[1] > 0):
                U, s, Vt = _svd(JE if N is None else JE @ N)
                rank = self._rank(s)
                NV = Vt.T if N is None else N @ Vt.T
                z = z + self._ls_increment(U, s, NV, rank, lev._bE - JE @ z, z)  # type: ignore[operator]
                N_out = NV[:, rank:] if rank else N
                q_new = NV[:, :rank].T if rank else None
                entry = (N, U, s, rank, NV, N_out, q_new)
                if rank:
                    fixed.append(q_new)  # type: ignore[arg-type]
                    N = N_out
            cache.append(entry)
            if lev._JI is not None:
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
            v = lev._JI @ z  # type: ignore[operator]
            if (v < lev._lI - tol).any() or (v > lev._uI + tol).any():  # type: ignore[operator]
                return None, cache
        out = st.copy()
        out.z = self._clip(z) if minimum_norm else z
        out.N = N
        for q in fixed:
            out.fix(q)
        out.depth += len(levels)
        for lev in levels:
            out.methods.append(CLOSED_FORM if lev.J.shape[0] else EMPTY)
            out.statuses.append(SOLVED)
            out.iters.append(0)
        for lev in ineq:
            self._append_rows(out, lev._JI, lev._lI - tol, lev._uI + tol)  # type: ignore[arg-type, operator]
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
        JE = level._JE
        JI = level._JI
        NV = None
        rank = 0
        N_out = q_new = None
        zc = z
        if JE is not None and (N is None or N.shape[1] > 0):
            if entry is not None and entry[0] is N:
                _, U, s, rank, NV, N_out, q_new = entry
            else:
                U, s, Vt = _svd(JE if N is None else JE @ N)
                rank = self._rank(s)
                NV = Vt.T if N is None else N @ Vt.T
                N_out = NV[:, rank:]
                q_new = NV[:, :rank].T
            if self.closed_form:
                zc = z + self._ls_increment(U, s, NV, rank, level._bE - JE @ z, z)  # type: ignore[operator]
        if self.closed_form and self._certify(st, zc, level, zc is not z):
            st.z = zc
            st.methods.append(CLOSED_FORM)
            st.statuses.append(SOLVED)
            st.iters.append(0)
            if JI is not None:
                tol = self.feasibility_tol
                self._append_rows(st, JI, level._lI - tol, level._uI + tol)  # type: ignore[operator]
        else:
            zq, status, iters = self._level_qp(st, level, key)
            st.z = zq
            st.methods.append(QP)
            st.statuses.append(status)
            st.iters.append(iters)
            if JI is not None:
                v = JI @ zq
                w = v - np.clip(v, level._lI, level._uI)
                tol = self.feasibility_tol
                viol = np.abs(w) > self.violation_tol
                keep = ~viol
                if keep.all():
                    self._append_rows(st, JI, level._lI + w - tol, level._uI + w + tol)  # type: ignore[operator]
                elif keep.any():
                    lo = (level._lI + w - tol)[keep]  # type: ignore[operator]
                    hi = (level._uI + w + tol)[keep]  # type: ignore[operator]
                    self._append_rows(st, JI[keep], lo, hi)
                if viol.any() and (N is None or N.shape[1] > 0):
                    # A violated row sits at bound + w* at every optimal point: freeze it as a fixed
                    # direction (and not also as a relaxed inequality row: that duplicate made the
                    # next QPs degenerate enough for ProxSuite to stall at max_iter).
                    R = JI[viol] if JE is None else np.vstack((JE, JI[viol]))
                    _, s, Vt = _svd(R if N is None else R @ N)
                    rank = self._rank(s)
                    NV = Vt.T if N is None else N @ Vt.T
                    N_out = NV[:, rank:]
                    q_new = NV[:, :rank].T
        if rank > 0:
            st.fix(q_new)  # type: ignore[arg-type]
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
        """Numerical rank: singular values (sorted, descending) above ``rank_tol * max(1, s_max)``."""
        sl = s.tolist()
        if not sl:
            return 0
        thr = self.rank_tol * max(1.0, sl[0])
        r = 0
        for v in sl:
            if v <= thr:
                break
            r += 1
        return r

    def _ls_increment(
        self, U: np.ndarray, s: np.ndarray, NV: np.ndarray, rank: int, e: np.ndarray, z: np.ndarray
    ) -> np.ndarray:
        """Increment ``N y`` minimising ``||M y - e||^2 + damping ||z + N y||^2`` over the free subspace.

        With ``M = U diag(s) V^T`` and ``NV = N V``: undamped, the minimum-norm least-squares step
        ``N V_r S_r^-1 U_r^T e``; damped, the normal equations ``(M^T M + lambda I) y = M^T e -
        lambda N^T z`` solved in the singular basis (free directions that M does not see are pulled
        to zero, as the damped QP does).
        """
        lam = self.damping
        if lam == 0.0:
            if rank == 0:
                return np.zeros(self.n)
            return NV[:, :rank] @ ((U.T[:rank] @ e) / s[:rank])
        p = U.T @ e
        c = NV.T @ z
        k = s.shape[0]
        coef = -c
        coef[:k] = (s * p[:k] - lam * c[:k]) / (s * s + lam)
        return NV @ coef

    def _certify(self, st: CascadeState, zc: np.ndarray, level: Level, moved: bool) -> bool:
        """Is ``zc`` feasible for the level's inequality rows (and, if it moved, for all rows above)?"""
        JI = level._JI
        if JI is not None:
            tol = self.feasibility_tol
            v = JI @ zc
            if (v < level._lI - tol).any() or (v > level._uI + tol).any():  # type: ignore[operator]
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
        if st.C is None:
            st.C, st.cl, st.cu = J, lo, hi
        else:
            st.C = np.vstack((st.C, J))
            st.cl = np.concatenate((st.cl, lo))  # type: ignore[arg-type]
            st.cu = np.concatenate((st.cu, hi))  # type: ignore[arg-type]

    def _workspace(self, key: tuple[str, int | str], s: int, nq: int, nc: int) -> _Workspace:
        ws = self._ws.get(key)
        if ws is None or ws.sig != (s, nq, nc):
            ws = _Workspace(self.n, s, nq, nc, self.bounds, self.eps_abs, self.max_iter)
            self._ws[key] = ws
        return ws

    def _fill_common(self, ws: _Workspace, st: CascadeState) -> None:
        """Fixed directions (equality block) and relaxed rows of the levels above (inequality block)."""
        n = self.n
        if ws.A is not None:
            Qm = st.Q[: st.nq]
            ws.A[:, :n] = Qm
            ws.b[:] = Qm @ st.z  # type: ignore[index]
        if st.C is not None:
            m = st.C.shape[0]
            ws.C[:m, :n] = st.C  # type: ignore[index]
            ws.l[:m] = st.cl  # type: ignore[index]
            ws.u[:m] = st.cu  # type: ignore[index]

    def _level_qp(self, st: CascadeState, level: Level, key: tuple[str, int]) -> tuple[np.ndarray, str, int]:
        n = self.n
        JE, JI = level._JE, level._JI
        s = 0 if JI is None else JI.shape[0]
        nc0 = 0 if st.C is None else st.C.shape[0]

        def fill(ws: _Workspace) -> None:
            H = ws.H
            if JE is not None:
                H[:n, :n] = JE.T @ JE
                ws.g[:n] = -(JE.T @ level._bE)
            else:
                H[:n, :n] = 0.0
            if self.damping:
                H[ws.diag] += self.damping
            self._fill_common(ws, st)
            if s:
                ws.C[nc0:, :n] = JI  # type: ignore[index]
                ws.l[nc0:] = level._lI  # type: ignore[index]
                ws.u[nc0:] = level._uI  # type: ignore[index]

        x, status, iters = self._run(key, s, st.fixed_rank(), nc0 + s, fill, st, level.name, st.depth - 1)
        return self._clip(x[:n]), status, iters

    def _final_qp(self, st: CascadeState, branch: str) -> np.ndarray:
        n = self.n
        nc = 0 if st.C is None else st.C.shape[0]

        def fill(ws: _Workspace) -> None:
            if ws.H[0, 0] == 0.0:
                ws.H[:n, :n] = np.eye(n)
            self._fill_common(ws, st)

        x, _, _ = self._run((branch, "final"), 0, st.fixed_rank(), nc, fill, st, "<minimum norm>", -1)
        return x[:n]

    def _clip(self, z: np.ndarray) -> np.ndarray:
        """Put a QP answer back inside the hard bounds (ProxSuite may leave them by ~eps_abs), so the
        next level's fixed directions ``Q z`` pass through a point of the box."""
        if self.bounds is None:
            return z
        return np.clip(z, self.bounds[0], self.bounds[1])

    def _run(
        self,
        key: tuple[str, int | str],
        s: int,
        nq: int,
        nc: int,
        fill: Any,
        st: CascadeState,
        name: str,
        index: int,
    ) -> tuple[np.ndarray, str, int]:
        """Fill and solve a workspace; on failure retry once on a fresh one, then raise.

        A run that stops at ``max_iter`` with primal and dual residuals and duality gap all below
        ``accept_tol`` is accepted with status ``"inaccurate"`` (ProxSuite can stall a little above
        ``eps_abs`` on degenerate levels, where many rows are active at one point).
        """
        ws = self._workspace(key, s, nq, nc)
        fill(ws)
        x, status, iters = ws.run()
        st.qp_count += 1
        st.total_iterations += iters
        verdict = self._verdict(ws, x, status)
        if verdict is None:
            ws = _Workspace(self.n, s, nq, nc, self.bounds, self.eps_abs, self.max_iter)
            self._ws[key] = ws
            fill(ws)
            x, status, iters2 = ws.run()
            st.qp_count += 1
            st.total_iterations += iters2
            iters += iters2
            verdict = self._verdict(ws, x, status)
            if verdict is None:
                del self._ws[key]
                cls = IterationLimitError if status == _STATUS_MAX_ITER else SolverError
                info = ws.qp.results.info
                raise cls(
                    f"ProxSuite failed on level {index} ({name!r}, branch {key[0]!r}): "
                    f"{status.name} after {iters} iterations (max_iter={self.max_iter}, "
                    f"primal residual {info.pri_res:.2e}, dual residual {info.dua_res:.2e})",
                    level_name=name,
                    level_index=index,
                    branch=key[0],
                    status=status.name,
                    iterations=iters,
                )
        return x, verdict, iters

    def _verdict(self, ws: _Workspace, x: np.ndarray, status: Any) -> str | None:
        """``"solved"``, ``"inaccurate"`` (max_iter, but residuals below accept_tol) or None (failed)."""
        if not math.isfinite(float(x @ x)):  # any NaN/Inf (or absurd magnitude) in x
            return None
        if status == _STATUS_SOLVED:
            return SOLVED
        if status == _STATUS_MAX_ITER and self.accept_tol > 0.0:
            info = ws.qp.results.info
            tol = self.accept_tol
            if info.pri_res <= tol and info.dua_res <= tol and abs(info.duality_gap) <= tol:
                return INACCURATE
        return None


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
