"""Oracle of the compiled QP pool (cpp/qp_pool.hpp, uvms_wbc._core.QPPool): its retry policy and verdict
written again in Python over the same compiled workspaces (or, through ``workspace_class``, another implementation
of the workspace's interface), for the Python cascade oracle (tests/_python_cascade.py) and the policy's scripted
tests (tests/test_solver_qp_pool.py). It mirrors the C++ policy line by line; tests/test_compiled_qp_pool.py checks
the two give the same answers, verdicts and counts, the failures included.

A workspace (:class:`Workspace`) is one ProxSuite dense QP of fixed sizes over ``x = (y, w)``: d free
coordinates and s slacks, nc inequality rows (the last s carry ``-I`` on w), no equality block, no box. The
pool keeps one per key and rebuilds it only when its sizes change. Policy (:meth:`QPPool.run`): the kept
workspace, then a fresh one, then one with ProxSuite's other penalty-update rule; a max_iter stop with small
residuals is kept as ``"inaccurate"`` if nothing better comes; else :class:`IterationLimitError` or
:class:`SolverError`, naming the level.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from uvms_wbc._core import STATUS_MAX_ITER as _STATUS_MAX_ITER
from uvms_wbc._core import STATUS_SOLVED as _STATUS_SOLVED
from uvms_wbc._core import LevelQP, status_name

from uvms_wbc.solvers.diagnostics import INACCURATE, SOLVED
from uvms_wbc.solvers.exceptions import IterationLimitError, SolverError
from uvms_wbc.solvers.options import MAX_ITER_LIMIT
from uvms_wbc.validation import as_count, as_scalar

Key = tuple[str, int | str]


class Workspace:
    """One compiled ProxSuite dense QP of fixed sizes (no equality block, no box), see :class:`LevelQP`.

    Variables ``x = (y, w)`` (d + s); the last s inequality rows carry ``-I`` on w (the slacks of
    (42)) and H has ``I`` on the slack block. ``H, g, C, l, u`` are numpy views on the buffers the
    compiled QP owns: the fill functions write the level's data straight into them.
    """

    __slots__ = ("C", "H", "diag", "g", "l", "qp", "sig", "u")

    def __init__(self, d: int, s: int, nc: int, eps_abs: float, max_iter: int, bcl: bool = True) -> None:
        self.sig = (d, s, nc)
        qp = self.qp = LevelQP(d, s, nc, eps_abs, max_iter, bcl)
        self.H, self.g = qp.H, qp.g
        self.C, self.l, self.u = (qp.C, qp.l, qp.u) if nc else (None, None, None)
        self.diag = (np.arange(d), np.arange(d))

    def run(self) -> tuple[np.ndarray, int, int]:
        """init (first call) or update, then solve; return a copy of x, the status and iterations."""
        return self.qp.run()


class QPPool:
    """Warm-started workspaces by key, and the retry policy of the module docstring.

    Args:
        eps_abs: ProxSuite absolute tolerance.
        max_iter: ProxSuite iteration limit per QP.
        accept_tol: a QP stopped by ``max_iter`` is still accepted (``"inaccurate"``) when its primal and
            dual residuals are below this and its duality gap below ``sqrt(accept_tol) * (1 + |objective|)``.

    ``qp_count`` and ``total_iterations`` count every solve since construction (retries included).
    """

    workspace_class: type = Workspace
    """The class of new workspaces (tests may put another implementation of the same interface here)."""

    def __init__(self, eps_abs: float, max_iter: int, accept_tol: float) -> None:
        self.eps_abs = as_scalar(eps_abs, "QPPool: eps_abs", low=0.0)
        self.max_iter = as_count(max_iter, "QPPool: max_iter", low=1, high=MAX_ITER_LIMIT)
        self.accept_tol = as_scalar(accept_tol, "QPPool: accept_tol", low=0.0)
        self._ws: dict[Key, Workspace] = {}
        self.workspaces_built = 0
        """ProxSuite QP objects built so far (``init`` calls): constant while the stack's sizes are."""
        self.qp_count = 0
        self.total_iterations = 0

    def __len__(self) -> int:
        return len(self._ws)

    def clear(self) -> None:
        """Drop every workspace (the next solves start cold)."""
        self._ws.clear()

    def run(
        self, key: Key, d: int, s: int, nc: int, fill: Callable[[Workspace], None], name: str, index: int
    ) -> tuple[np.ndarray, str, int]:
        """Fill and solve the workspace of ``key`` (sizes ``d, s, nc``); on failure retry fresh, then with
        the other penalty-update rule; fall back to an ``"inaccurate"`` run; else raise naming level
        ``index`` (``name``). Returns x, the status (``"solved"`` or ``"inaccurate"``) and the iterations."""
        ws = self._ws.get(key)
        attempts: list[bool | None] = [None, True, False]  # None: the kept (warm) workspace
        if ws is None or ws.sig != (d, s, nc):
            attempts = [True, False]
        iters = 0
        spare: tuple[np.ndarray, Workspace] | None = None
        status: int | None = None
        for bcl in attempts:
            if bcl is not None:
                ws = self.workspace_class(d, s, nc, self.eps_abs, self.max_iter, bcl)
                self.workspaces_built += 1
            fill(ws)  # type: ignore[arg-type]
            x, status, it = ws.run()  # type: ignore[union-attr]
            self.qp_count += 1
            self.total_iterations += it
            iters += it
            verdict = self._verdict(ws, x, status)  # type: ignore[arg-type]
            if verdict == SOLVED:
                self._ws[key] = ws  # type: ignore[assignment]
                return x, SOLVED, iters
            if verdict == INACCURATE and spare is None:
                spare = (x, ws)  # type: ignore[assignment]
        if spare is not None:
            self._ws[key] = spare[1]
            return spare[0], INACCURATE, iters
        self._ws.pop(key, None)
        cls = IterationLimitError if status == _STATUS_MAX_ITER else SolverError
        qp = ws.qp  # type: ignore[union-attr]
        raise cls(
            f"ProxSuite failed on level {index} ({name!r}, branch {key[0]!r}): "
            f"{status_name(status)} after {iters} iterations in {len(attempts)} attempts "
            f"(max_iter={self.max_iter}, primal residual {qp.primal_residual:.2e}, "
            f"dual residual {qp.dual_residual:.2e})",
            level_name=name,
            level_index=index,
            branch=key[0],
            status=status_name(status),
            iterations=iters,
        )

    def _verdict(self, ws: Workspace, x: np.ndarray, status: int) -> str | None:
        """``"solved"``, ``"inaccurate"`` (max_iter, but residuals below accept_tol) or None (failed)."""
        if not math.isfinite(float(x @ x)):  # any NaN/Inf (or absurd magnitude) in x
            return None
        if status == _STATUS_SOLVED:
            # the stale-multiplier exit happens without an iteration; an iterating run updates them
            # (ProxSuite's residuals do not test complementarity, and a warm start can end at once,
            # 0 iterations, SOLVED, with the previous multiplier on a row no longer active: the old
            # x is then returned for new data; seen in transitions, caught by ``complementary``.)
            return SOLVED if ws.qp.iterations > 0 or ws.qp.complementary() else None
        if status == _STATUS_MAX_ITER and self.accept_tol > 0.0:
            # On degenerate QPs (more active rows than free directions, seen after a few levels
            # with active bounds) the multipliers grow like 1/tol and ProxSuite's duality gap stops
            # closing although x has converged; accept small residuals with a loose relative gap.
            qp = ws.qp
            tol = self.accept_tol
            gap_ok = abs(qp.duality_gap) <= math.sqrt(tol) * (1.0 + abs(qp.objective))
            if qp.primal_residual <= tol and qp.dual_residual <= tol and gap_ok:
                return INACCURATE
        return None
