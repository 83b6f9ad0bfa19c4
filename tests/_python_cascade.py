"""Test oracle: the strict cascade in Python (not part of the package).

This is the Python implementation of :class:`uvms_wbc.solvers.HierarchicalSolver` that the compiled cascade
(``uvms_wbc._core.Cascade``) replaced, with the same formulation (the package module's docstring), the same
level QPs (the pool oracle :class:`_python_qp_pool.QPPool`, so a test can put the Python-bindings workspace in) and
the same per-level log. :class:`PythonHierarchicalSolver` has the package class's interface (``solve``,
``begin``, ``advance``), :class:`PythonContinuousSolver` runs the CWBC steps on it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from _python_null_space import DEAD_ROW, ls_increment, merge_parallel_rows, numerical_rank, svd
from _python_qp_pool import QPPool, Workspace

from uvms_wbc.solvers.diagnostics import CLOSED_FORM, EMPTY, QP, SOLVED
from uvms_wbc.solvers.hierarchical import HierarchicalSolver
from uvms_wbc.solvers.level import Level
from uvms_wbc.solvers.transitions import ContinuousSolver

ROUND = 1e-12
"""Rounding allowance on the relaxed rows above (as the compiled cascade's)."""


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

    top_residual = None  # the package's solve then computes the top level's residual itself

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

    @property
    def log(self) -> tuple:
        """(z, methods, statuses, iters, total_iterations, qp_count, top_residual) as the compiled state's
        (no top residual here: None)."""
        return self.z, self.methods, self.statuses, self.iters, self.total_iterations, self.qp_count, None


class PythonHierarchicalSolver(HierarchicalSolver):
    """The package's HWBC cascade with ``begin`` / ``advance`` in Python (same arguments)."""

    def __init__(self, n: int, bounds: Any = None, **options: Any) -> None:
        super().__init__(n, bounds, **options)
        if self.bounds is None:
            self._z0 = np.zeros(self.n)
            self._lbt = self._ubt = None
        else:
            lb, ub = self.bounds
            self._z0 = np.clip(np.zeros(self.n), lb, ub)
            self._lbt = lb - self.feasibility_tol
            self._ubt = ub + self.feasibility_tol
            self._bounded = np.flatnonzero(np.isfinite(lb) | np.isfinite(ub))
            self._box_rows = np.eye(self.n)[self._bounded]
        self.pool = QPPool(self.eps_abs, self.max_iter, self.accept_tol)
        self._chain_failed: dict[tuple[str, int], bool] = {}

    def reset(self) -> None:
        """Drop every workspace."""
        self.pool.clear()
        self._chain_failed.clear()

    @property
    def workspace_count(self) -> int:
        """Number of QP objects kept."""
        return len(self.pool)

    @property
    def workspaces_built(self) -> int:
        """QP objects built so far."""
        return self.pool.workspaces_built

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
        """The package's ``advance`` (see its docstring), in Python."""
        cache: list[Any] | None = None
        skip = self._chain_failed.get((branch, st.depth), False)
        if self.closed_form and not skip:
            out, cache = self._chain(st, levels, minimum_norm)
            if out is not None:
                return out
        new = st.copy()
        qps = new.qp_count
        self._held = 0
        for k, lev in enumerate(levels):
            self._push(new, lev, branch, None if cache is None else cache[k])
        if minimum_norm:
            self._finish(new, branch)
        # While inequality rows bind, the whole-chain attempt fails every step: skip it until a
        # level-by-level pass gets through without a QP again (each level is still certified); a pass
        # that needed held rows only does not skip the next attempt.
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
            zh = self._held_rows_level(st, level) if self.closed_form and dec is not None else None
            if zh is not None:  # closed form with the binding rows above held
                st.z = zh
                st.methods.append(CLOSED_FORM)
                st.statuses.append(SOLVED)
                st.iters.append(0)
                self._held += 1
                if rank > 0:
                    st.N = N_out
                return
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

    def _held_set_point(self, M: np.ndarray, e: np.ndarray, rows: tuple, held: np.ndarray) -> np.ndarray | None:
        """The minimum-norm point of a held set (as the compiled cascade's), None unless its KKT conditions hold."""
        G, lo, hi = rows
        d = G.shape[1]
        idx = np.flatnonzero(held)
        k = idx.shape[0]
        if k == 0 or k > d:
            return None
        A = G[idx]
        b = np.where(held[idx] > 0, hi[idx], lo[idx])
        UA, sA, VAt = svd(A)
        rA = self._rank(sA)
        if rA == 0:
            return None
        yp = VAt[:rA].T @ ((UA[:, :rA].T @ b) / sA[:rA])
        if np.any(np.abs(A @ yp - b) > self.feasibility_tol):
            return None
        y = yp
        if rA < d:
            Z = VAt[rA:].T
            U2, s2, V2t = svd(M @ Z)
            r2 = self._rank(s2)
            if r2 > 0:
                y = y + Z @ (V2t[:r2].T @ ((U2[:, :r2].T @ (e - M @ yp)) / s2[:r2]))
        g = M.T @ (M @ y - e)
        lam = -(UA[:, :rA] @ ((VAt[:rA] @ g) / sA[:rA]))
        gscale = 1.0 + np.abs(g).max() + np.abs(e).max()
        if np.abs(g + A.T @ lam).max() > 1e-9 * gscale:
            return None
        signed = np.where(held[idx] > 0, lam, -lam)
        if signed.min() < -1e-10 * (1.0 + np.abs(lam).max()):
            return None
        v = G @ y
        if np.any(v - hi - ROUND > 0.0) or np.any(lo - ROUND - v > 0.0):
            return None
        return y

    def _held_rows_step(self, M: np.ndarray, e: np.ndarray, rows: tuple) -> np.ndarray | None:
        """min ||M y - e||^2 over lo <= G y <= hi by the compiled cascade's primal active set from y = 0 (steps to
        the minimiser on the held rows, shortened at the first row crossed, which is then held; a held row whose
        multiplier has the wrong sign released), accepted only when its KKT conditions hold; None if not."""
        G, lo, hi = rows
        m, d = G.shape
        y = np.zeros(d)
        held = np.zeros(m, dtype=int)
        order: list[int] = []
        at_min = False
        for _ in range(4 + 2 * m):
            k = len(order)
            A = G[order]
            if k:
                Q, sA, VAt = np.linalg.svd(A.T, full_matrices=False)
                if self._rank(sA) < k:
                    return None
            if not at_min:
                if k:
                    P = np.eye(d) - Q @ Q.T
                    X = M @ P
                else:
                    X = M
                U2, s2, V2t = np.linalg.svd(X, full_matrices=False)
                r2 = self._rank(s2)
                p = V2t[:r2].T @ ((U2[:, :r2].T @ (e - M @ y)) / s2[:r2])
                v, dv = G @ y, G @ p
                alpha, block, side = 1.0, -1, 0
                for i in range(m):
                    if held[i]:
                        continue
                    if dv[i] > 0.0 and v[i] + dv[i] > hi[i]:
                        a = (hi[i] - v[i]) / dv[i]
                    elif dv[i] < 0.0 and v[i] + dv[i] < lo[i]:
                        a = (lo[i] - v[i]) / dv[i]
                    else:
                        continue
                    a = max(a, 0.0)
                    if a < alpha:
                        alpha, block, side = a, i, (1 if dv[i] > 0.0 else -1)
                y = y + alpha * p
                if block >= 0:
                    held[block] = side
                    order.append(block)
                    continue
                at_min = True
            g = M.T @ (M @ y - e)
            if k:
                lam = -(VAt.T @ ((Q.T @ g) / sA))
                gscale = 1.0 + np.abs(g).max() + np.abs(e).max()
                if np.abs(g + A.T @ lam).max() > 1e-9 * gscale:
                    return None
                signed = np.where(held[order] > 0, lam, -lam)
                lam_tol = 1e-10 * (1.0 + np.abs(lam).max())
                worst = int(np.argmin(signed)) if signed.min() < -lam_tol else -1
            else:
                worst = -1
            if worst < 0:
                yh = self._held_set_point(M, e, rows, held) if k else None
                if yh is not None:
                    return yh
                v = G @ y
                return None if np.any(v > hi + ROUND) or np.any(v < lo - ROUND) else y
            held[order[worst]] = 0
            del order[worst]
            at_min = False
        return None

    def _held_rows_level(self, st: CascadeState, level: Level) -> np.ndarray | None:
        """An equality level in closed form with the binding rows above held, certified; None if not."""
        if level.J_ineq is not None:
            return None
        rows = self._reduced_rows(st)
        if rows is None:
            return None
        N, z = st.N, st.z
        JE = level.J_eq
        M = JE if N is None else JE @ N
        e = level.b_eq - JE @ z
        if self.damping:
            d = M.shape[1]
            sl = np.sqrt(self.damping)
            M = np.vstack((M, sl * np.eye(d)))
            e = np.concatenate((e, -sl * (z if N is None else N.T @ z)))
        y = self._held_rows_step(M, e, rows)
        if y is None:
            return None
        zc = self._clip(z + (y if N is None else N @ y))
        return zc if self._certify_all(st, zc) else None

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
            if (v < st.cl - ROUND).any() or (v > st.cu + ROUND).any():  # type: ignore[operator]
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
            Gs.append(self._box_rows if N is None else N[idx])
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


class PythonContinuousSolver(PythonHierarchicalSolver, ContinuousSolver):
    """The package's CWBC steps (insert, remove, swap) on the Python cascade."""
