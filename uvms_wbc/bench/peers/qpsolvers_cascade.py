"""The textbook strict cascade in numpy, one QP per level plus the final one, through ``qpsolvers.solve_qp``.

Level k's QP is over ``x = (zeta, w)`` (``w``: slacks of its inequality rows):
``min ||J_E zeta - b||^2 + ||w||^2 + eps ||zeta||^2`` subject to ``l_I <= J_I zeta - w <= u_I``, every row
above at its optimum (equality rows ``J zeta = J zeta*``, inequality rows within their bounds relaxed by their
optimal slack ``w*``) and the bounds. ``eps`` (1e-8) makes the Hessian definite, as quadprog and DAQP require.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from uvms_wbc.solvers import Level


class _Frozen:
    """The rows of the levels solved so far: equalities ``A zeta = b`` and inequalities ``lo <= G zeta <= hi``."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.A: list[np.ndarray] = []
        self.b: list[np.ndarray] = []
        self.G: list[np.ndarray] = []
        self.lo: list[np.ndarray] = []
        self.hi: list[np.ndarray] = []

    def freeze(self, level: Level, zeta: np.ndarray, tol: float) -> None:
        """Fix the level at its optimum ``zeta``."""
        eq = level.equality_rows
        if eq.any():
            JE = level.J[eq]
            self.A.append(JE)
            self.b.append(JE @ zeta)
        if not eq.all():
            JI, lI, uI = level.J[~eq], level.lower[~eq], level.upper[~eq]
            v = JI @ zeta
            w = v - np.clip(v, lI, uI)
            self.G.append(JI)
            self.lo.append(lI + w - tol)
            self.hi.append(uI + w + tol)

    def stacked(self) -> tuple[np.ndarray | None, ...]:
        n = self.n
        A = np.vstack(self.A) if self.A else None
        b = np.concatenate(self.b) if self.b else None
        G = np.vstack(self.G) if self.G else np.zeros((0, n))
        lo = np.concatenate(self.lo) if self.lo else np.zeros(0)
        hi = np.concatenate(self.hi) if self.hi else np.zeros(0)
        return A, b, G, lo, hi


class QpsolversCascade:
    """The textbook HWBC cascade through ``qpsolvers.solve_qp`` with back-end ``solver``.

    ``solve(levels) -> zeta`` (n,). Each level's QP is posed in numpy as in the module docstring and
    sent in qpsolvers' form (``G x <= h``, ``A x = b``, ``lb <= x <= ub``; two-sided rows become two).
    """

    def __init__(self, n: int, bounds: tuple[np.ndarray, np.ndarray] | None, solver: str, *,
                 regularization: float = 1e-8, tol: float = 1e-7) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise ValueError(f"qpsolvers has no back-end {solver!r} here ({qpsolvers.available_solvers})")
        self._solve_qp = qpsolvers.solve_qp
        self.n, self.solver = int(n), solver
        self.lb = None if bounds is None else np.asarray(bounds[0], float)
        self.ub = None if bounds is None else np.asarray(bounds[1], float)
        self.eps, self.tol = float(regularization), float(tol)
        self.failures = 0
        self._last = np.zeros(self.n)

    def _qp(self, P: np.ndarray, q: np.ndarray, frozen: _Frozen, JI: np.ndarray | None,
            lI: np.ndarray | None, uI: np.ndarray | None) -> np.ndarray | None:
        n = self.n
        s = 0 if JI is None else JI.shape[0]
        nx = n + s
        A, b, G, lo, hi = frozen.stacked()
        if s:
            Gz = np.zeros((G.shape[0] + s, nx))
            Gz[: G.shape[0], :n] = G
            Gz[G.shape[0] :, :n] = JI
            Gz[G.shape[0] :, n:] = -np.eye(s)
            lo = np.concatenate((lo, lI))
            hi = np.concatenate((hi, uI))
            G = Gz
            if A is not None:
                A = np.hstack((A, np.zeros((A.shape[0], s))))
        up, dn = np.isfinite(hi), np.isfinite(lo)
        Gq = np.vstack((G[up], -G[dn])) if G.shape[0] else None
        hq = np.concatenate((hi[up], -lo[dn])) if G.shape[0] else None
        if Gq is not None and Gq.shape[0] == 0:
            Gq = hq = None
        lb = ub = None
        if self.lb is not None:
            lb = np.concatenate((self.lb, np.full(s, -np.inf)))
            ub = np.concatenate((self.ub, np.full(s, np.inf)))
        with warnings.catch_warnings():  # clarabel: "converted matrix to csc" on every call
            warnings.simplefilter("ignore")
            return self._solve_qp(P, q, Gq, hq, A, b, lb, ub, solver=self.solver)

    def solve(self, levels: Sequence[Level]) -> np.ndarray:
        """The cascade's zeta (n,); on a failed QP the previous answer, counted in ``failures``."""
        n = self.n
        frozen = _Frozen(n)
        zeta = np.zeros(n)
        for lev in levels:
            eq = lev.equality_rows
            JE, bE = lev.J[eq], lev.lower[eq]
            JI = lU = lL = None
            s = 0
            if not eq.all():
                JI, lL, lU = lev.J[~eq], lev.lower[~eq], lev.upper[~eq]
                s = JI.shape[0]
            P = np.zeros((n + s, n + s))
            P[:n, :n] = 2.0 * (JE.T @ JE)
            P[np.arange(n), np.arange(n)] += 2.0 * self.eps
            P[np.arange(n, n + s), np.arange(n, n + s)] = 2.0
            q = np.zeros(n + s)
            q[:n] = -2.0 * (JE.T @ bE)
            x = self._qp(P, q, frozen, JI, lL, lU)
            if x is None or not np.all(np.isfinite(x)):
                self.failures += 1
                return self._last
            zeta = x[:n]
            frozen.freeze(lev, zeta, self.tol)
        x = self._qp(2.0 * np.eye(n), np.zeros(n), frozen, None, None, None)
        if x is None or not np.all(np.isfinite(x)):
            self.failures += 1
            return self._last
        self._last = x[:n]
        return self._last

