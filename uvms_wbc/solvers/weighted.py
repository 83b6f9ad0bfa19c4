"""OWBC: one weighted QP, priorities only through weights (paper (35)-(37))::

    min_{zeta, s}  sum_k w_k ( ||J_E,k zeta - b_k||^2 + ||s_k||^2 ) + regularization ||zeta||^2
    s.t.           lower_I,k <= J_I,k zeta - s_k <= upper_I,k      (every inequality row, slacked)
                   lb <= zeta <= ub                                (optional hard bounds)

Equality rows enter as weighted least squares, the paper's ``(J zeta - xdot)^T Q (J zeta - xdot)``
with ``Q = diag(w)``. Inequality rows are the natural generalisation: their violation ``s`` (zero
inside the bounds) is penalised with the same weight, which is ``w ||w_slack||^2`` of (42). The small
``regularization`` (default 1e-6) makes the answer unique when the stacked Jacobian is rank
deficient; ProxSuite resolves a direction of curvature ``regularization`` only to about
``eps_abs / regularization``, so do not make it much smaller. A weight is a positive number per
level or a positive vector with one entry per row.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.exceptions import DTypeError, NonFiniteError, ShapeError, UvmsWbcError
from uvms_wbc.solvers.diagnostics import CLOSED_FORM, QP, SOLVED, Diagnostics, SolveResult
from uvms_wbc.solvers.exceptions import SolverOptionError
from uvms_wbc.solvers.hierarchical import Bounds, bound_rows, check_bounds, check_levels, infer_n
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.options import MAX_VARIABLES, SolverOptions
from uvms_wbc.solvers.qp_pool import QPPool
from uvms_wbc.validation import as_scalar, as_sequence, as_vector, short_repr


def _row_weights(levels: Sequence[Level], weights: Sequence[float | ArrayLike], where: str) -> list[np.ndarray]:
    """One positive weight per row of every level: a real number > 0 per level, or a vector of such with one
    entry per row; ``where`` names the function in the errors."""
    weights = as_sequence(weights, f"{where}: weights")
    if isinstance(weights, str | bytes):
        raise DTypeError(f"{where}: weights is a string ({short_repr(weights)}): one number or vector per level "
                         "is needed")
    if len(weights) != len(levels):
        raise ShapeError(f"{where}: got {len(weights)} weights for {len(levels)} levels")
    out = []
    for k, (lev, w) in enumerate(zip(levels, weights, strict=True)):
        name = f"{where}: weights[{k}] (level {lev.name!r})"
        if isinstance(w, int | float | np.integer | np.floating | np.bool_) or (
            isinstance(w, np.ndarray) and w.ndim == 0 and w.dtype.kind in "biuf"
        ):  # one weight for the level's rows (True is not a weight: as_scalar refuses it)
            arr = np.full(lev.rows, as_scalar(w, name))
        else:  # a vector (None, strings and complex numbers raise DTypeError here)
            arr = as_vector(w, lev.rows, name)
        if np.any(arr <= 0.0):
            raise SolverOptionError(f"{name} must be > 0, got {short_repr(w)}")
        out.append(arr)
    return out


def _overflow_error(JE: list, levels: Sequence[Level]) -> NonFiniteError:
    """The error of a weighted objective that overflowed float64, naming the first level whose rows overflow
    on their own (else the weights' scale)."""
    with np.errstate(over="ignore", invalid="ignore"):
        for k, (J, b, w) in enumerate(JE):
            if J is not None:
                WJ = J * w[:, None]
                if not (np.isfinite(J.T @ WJ).all() and np.isfinite(WJ.T @ b).all()):
                    return NonFiniteError(f"WeightedSolver.solve: the weighted rows of level {k} "
                                          f"({levels[k].name!r}) overflow float64 in the normal equations "
                                          "(weight * J^2 or weight * J * b is not finite): scale the weights or "
                                          "the rows down")
    return NonFiniteError("WeightedSolver.solve: the weighted rows overflow float64 in the normal equations (their "
                          "sum is not finite): scale the weights down")


def _normal_equations(JE: list, levels: Sequence[Level], n: int) -> tuple[np.ndarray, np.ndarray]:
    """``S = sum_k J_k^T W_k J_k`` (n, n) and ``c = sum_k J_k^T W_k b_k`` (n,) of the levels' weighted equality
    rows, formed once per solve for the closed form and the QP alike. Sums that overflow float64 raise
    :class:`NonFiniteError` naming the level (an answer from them would be silently wrong)."""
    S = np.zeros((n, n))
    c = np.zeros(n)
    with np.errstate(over="ignore", invalid="ignore"):
        for J, b, w in JE:
            if J is not None:
                WJ = J * w[:, None]
                S += J.T @ WJ
                c += WJ.T @ b
    if not (np.isfinite(S).all() and np.isfinite(c).all()):
        raise _overflow_error(JE, levels)
    return S, c


class WeightedSolver:
    """Stateful OWBC solver: one ProxSuite QP per call, warm-started across calls of the same sizes.

    ``solve(levels, weights)`` returns a :class:`SolveResult`; the diagnostics hold one report per
    level (residual norm ``||w_k||`` at the answer) and the QP's status and iterations.
    Options ``eps_abs``, ``max_iter``, ``accept_tol`` as for :class:`HierarchicalSolver`.
    """

    def __init__(self, n: int, bounds: Bounds = None, *, regularization: float = 1e-6, **options: Any) -> None:
        try:
            regularization = as_scalar(regularization, "WeightedSolver: regularization", low=0.0)
        except UvmsWbcError as e:
            raise SolverOptionError(f"regularization must be a finite number >= 0: {e}") from None
        if not isinstance(n, int | np.integer) or isinstance(n, bool) or not 1 <= n <= MAX_VARIABLES:
            raise ShapeError(f"WeightedSolver: n must be an integer in [1, {MAX_VARIABLES}], got {short_repr(n)}")
        checked = SolverOptions.from_keywords(options)           # the cascade's settings, checked as it checks them
        self.n = int(n)
        self.bounds = check_bounds(bounds, self.n)
        self.feasibility_tol = checked.feasibility_tol
        self._bound_rows = bound_rows(self.bounds, self.n)
        self.regularization = float(regularization)
        self.pool = QPPool(checked.eps_abs, checked.max_iter, checked.accept_tol)
        """The warm-started QP and its retry policy."""

    def solve(self, levels: Sequence[Level], weights: Sequence[float | ArrayLike]) -> SolveResult:
        """Minimise the weighted sum of the levels' squared residuals."""
        t0 = time.perf_counter()
        levels = as_sequence(levels, "WeightedSolver.solve: levels")   # a generator is read once
        check_levels(levels, self.n)
        w_rows = _row_weights(levels, weights, "WeightedSolver.solve")
        n = self.n
        JE = [(lev.J_eq, lev.b_eq, w[lev.equality_rows]) for lev, w in zip(levels, w_rows, strict=True)]
        JI = [
            (lev.J_ineq, lev.lower_ineq, lev.upper_ineq, w[~lev.equality_rows])
            for lev, w in zip(levels, w_rows, strict=True)
            if lev.J_ineq is not None
        ]
        s = sum(j[0].shape[0] for j in JI)  # type: ignore[union-attr]
        mb = 0 if self._bound_rows is None else self._bound_rows[0].shape[0]

        S, c = _normal_equations(JE, levels, n)
        z = self._closed_form(S, c, JI)
        if z is not None:
            diag = Diagnostics(levels, z, [CLOSED_FORM] * len(levels), [SOLVED] * len(levels), [0] * len(levels),
                               solve_time=time.perf_counter() - t0, total_iterations=0, qp_count=0)
            return SolveResult(z, diag)
        pool = self.pool
        q0, i0 = pool.qp_count, pool.total_iterations
        H, g, C, lo, hi = self._qp(S, c, JI, s, mb)
        x, status, iters = pool.solve(("weighted", 0), H, g, C, lo, hi, s, "<weighted>", 0)
        z = x[:n] if self.bounds is None else np.clip(x[:n], self.bounds[0], self.bounds[1])
        diag = Diagnostics(
            levels,
            z,
            [QP] * len(levels),
            [status] * len(levels),
            [iters] * len(levels),
            solve_time=time.perf_counter() - t0,
            total_iterations=pool.total_iterations - i0,
            qp_count=pool.qp_count - q0,
        )
        return SolveResult(z, diag)

    def _qp(self, S: np.ndarray, c: np.ndarray, JI: list, s: int, mb: int) -> tuple[np.ndarray, ...]:
        """The QP over ``x = (zeta, w)``: ``H, g`` of the weighted objective (the normal equations ``S, c``
        + regularisation), one slack per inequality row weighted as its row, and ``l <= C x <= u``: the bound
        rows, then each inequality row with ``-1`` on its slack."""
        n = self.n
        k = n + s
        H = np.zeros((k, k))
        g = np.zeros(k)
        H[:n, :n] = S
        g[:n] = -c
        H[np.arange(n), np.arange(n)] += self.regularization
        C = np.zeros((mb + s, k))
        lo = np.empty(mb + s)
        hi = np.empty(mb + s)
        if mb:
            B, blo, bhi = self._bound_rows  # type: ignore[misc]
            C[:mb, :n] = B
            lo[:mb] = blo
            hi[:mb] = bhi
        r = 0
        for J, lo_k, hi_k, w in JI:
            m = J.shape[0]
            rows, slack = slice(mb + r, mb + r + m), np.arange(n + r, n + r + m)
            H[slack, slack] = w
            C[rows, :n] = J
            C[mb + r + np.arange(m), slack] = -1.0
            lo[rows] = lo_k
            hi[rows] = hi_k
            r += m
        return H, g, C, lo, hi

    def _closed_form(self, S: np.ndarray, c: np.ndarray, JI: list) -> np.ndarray | None:
        """The unconstrained weighted least-squares point (the normal equations ``S, c`` + regularisation), if it
        satisfies every inequality row and bound.

        There the slacks are zero and the bounds inactive, so it is the QP's optimum too (the QP's objective
        is the least-squares one plus terms that vanish there): no QP needed. ``None`` when it does not.
        """
        H = S + self.regularization * np.eye(self.n)
        g = c
        try:
            z = np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            return None
        tol = self.feasibility_tol
        for J, lo, hi, _ in JI:
            r = J @ z
            if np.any(r < lo - tol) or np.any(r > hi + tol):
                return None
        if self.bounds is not None and (np.any(z < self.bounds[0] - tol) or np.any(z > self.bounds[1] + tol)):
            return None
        return z


def solve_weighted(
    levels: Sequence[Level],
    weights: Sequence[float | ArrayLike],
    n: int | None = None,
    bounds: Bounds = None,
    **options: Any,
) -> np.ndarray:
    """OWBC: zeta (n,) minimising ``sum_k w_k ||w_k(zeta)||^2`` (+ regularisation) in one QP.

    ``options`` go to :class:`WeightedSolver` (``regularization``, ``eps_abs``, ``max_iter``, ...).
    """
    levels = as_sequence(levels, "solve_weighted: levels")   # a generator is read once
    n = infer_n(levels, n, "solve_weighted")
    return WeightedSolver(n, bounds, **options).solve(levels, weights).zeta
