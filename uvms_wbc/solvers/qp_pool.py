"""The weighted solver's QP on the compiled pool of warm-started ProxSuite workspaces (``uvms_wbc._core.QPPool``,
``cpp/qp_pool.hpp``): the pool and retry policy of the strict-priority cascade, written once, in C++.

A QP is over ``x = (y, w)``: d free coordinates and s slacks, with nc inequality rows ``l <= C x <= u`` whose
last s carry ``-I`` on w; no equality block, no box. The pool keeps one workspace per key and warm-starts it
from its previous result; it is rebuilt only when the sizes change.

Failure policy: a QP that ends in any status other than PROXQP_SOLVED (or with a non-finite x, or solved at
once on stale multipliers that are not complementary) is retried on a fresh workspace, then on one with
ProxSuite's other penalty-update rule; a run stopped by ``max_iter`` with residuals below ``accept_tol`` (and a
duality gap below ``sqrt(accept_tol)`` relative) is used if nothing better comes, reported as ``"inaccurate"``.
If all fail, :class:`IterationLimitError` (status MAX_ITER_REACHED) or :class:`SolverError` is raised, naming
the level.
"""

from __future__ import annotations

import numpy as np

from uvms_wbc import _core
from uvms_wbc._core import STATUS_MAX_ITER as _STATUS_MAX_ITER
from uvms_wbc._core import status_name
from uvms_wbc.solvers.diagnostics import INACCURATE, SOLVED
from uvms_wbc.solvers.exceptions import IterationLimitError, SolverError
from uvms_wbc.solvers.options import MAX_ITER_LIMIT
from uvms_wbc.validation import as_count, as_scalar

Key = tuple[str, int]

_VERDICTS = {0: SOLVED, 1: INACCURATE}


class QPPool:
    """Warm-started workspaces by key under the retry policy of the module docstring.

    Args:
        eps_abs: ProxSuite absolute tolerance.
        max_iter: ProxSuite iteration limit per QP.
        accept_tol: a QP stopped by ``max_iter`` is still accepted (``"inaccurate"``) when its primal and
            dual residuals are below this and its duality gap below ``sqrt(accept_tol) * (1 + |objective|)``.

    ``qp_count`` and ``total_iterations`` count every solve since construction (retries included).
    """

    def __init__(self, eps_abs: float, max_iter: int, accept_tol: float) -> None:
        self.eps_abs = as_scalar(eps_abs, "QPPool: eps_abs", low=0.0)
        self.max_iter = as_count(max_iter, "QPPool: max_iter", low=1, high=MAX_ITER_LIMIT)
        self.accept_tol = as_scalar(accept_tol, "QPPool: accept_tol", low=0.0)
        self._pool = _core.QPPool(self.eps_abs, self.max_iter, self.accept_tol)

    def __len__(self) -> int:
        return len(self._pool)

    def clear(self) -> None:
        """Drop every workspace (the next solves start cold)."""
        self._pool.clear()

    @property
    def workspaces_built(self) -> int:
        """ProxSuite QP objects built so far (``init`` calls): constant while the problem's sizes are."""
        return self._pool.workspaces_built

    @property
    def qp_count(self) -> int:
        """QPs solved since construction, retries included."""
        return self._pool.qp_count

    @property
    def total_iterations(self) -> int:
        """ProxSuite iterations since construction."""
        return self._pool.total_iterations

    def solve(self, key: Key, H: np.ndarray, g: np.ndarray, C: np.ndarray, l: np.ndarray, u: np.ndarray,  # noqa: E741
              s: int, name: str, index: int) -> tuple[np.ndarray, str, int]:
        """Solve ``min 1/2 x'Hx + g'x`` s.t. ``l <= C x <= u`` (``x`` of size ``k = H.shape[0]``, its last ``s``
        the slacks) on the workspace of ``key``. Returns x, the status (``"solved"`` or ``"inaccurate"``) and the
        iterations over the attempts; raises naming level ``index`` (``name``) when every attempt fails."""
        x, verdict, iters, status, attempts, primal, dual = self._pool.solve(key[0], key[1], H, g, C, l, u, s)
        if verdict in _VERDICTS:
            return x, _VERDICTS[verdict], iters
        cls = IterationLimitError if status == _STATUS_MAX_ITER else SolverError
        raise cls(
            f"ProxSuite failed on level {index} ({name!r}, branch {key[0]!r}): "
            f"{status_name(status)} after {iters} iterations in {attempts} attempts "
            f"(max_iter={self.max_iter}, primal residual {primal:.2e}, dual residual {dual:.2e})",
            level_name=name,
            level_index=index,
            branch=key[0],
            status=status_name(status),
            iterations=iters,
        )
