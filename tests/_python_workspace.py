"""Test oracle: the level QP workspace on ProxSuite's Python bindings (not part of the package).

This is the workspace the compiled ``uvms_wbc._core.LevelQP`` replaced, with the same settings, warm-start
rule and complementarity check, written against ``proxsuite.proxqp.dense.QP`` and numpy. It offers the
interface ``HierarchicalSolver`` uses (``H, g, C, l, u, diag, sig, run()`` and ``qp`` with the run's
figures), so a test can put it in place of the compiled one and compare the two cascades.
"""

from __future__ import annotations

import numpy as np
import proxsuite

_PQ = proxsuite.proxqp


class _PythonQP:
    """The figures of the last solve, under the compiled LevelQP's names."""

    def __init__(self, qp: object, ws: PythonWorkspace) -> None:
        self._qp, self._ws = qp, ws

    @property
    def iterations(self) -> int:
        return int(self._qp.results.info.iter)

    @property
    def primal_residual(self) -> float:
        return float(self._qp.results.info.pri_res)

    @property
    def dual_residual(self) -> float:
        return float(self._qp.results.info.dua_res)

    @property
    def duality_gap(self) -> float:
        return float(self._qp.results.info.duality_gap)

    @property
    def objective(self) -> float:
        return float(self._qp.results.info.objValue)

    def complementary(self) -> bool:
        ws = self._ws
        if ws.C is None:
            return True
        zm = self._qp.results.z
        x = self._qp.results.x
        zt = 1e-6 * (1.0 + max(float(zm.max()), -float(zm.min())))
        up = (zm > zt).nonzero()[0]
        lo = (zm < -zt).nonzero()[0]
        if up.size == 0 and lo.size == 0:
            return True
        v = ws.C @ x
        su = ws.u[up] - v[up]
        sl = v[lo] - ws.l[lo]
        bad_up = (su > 1e-4 * (1.0 + np.abs(v[up]))) & (zm[up] * su > 1e-6)
        bad_lo = (sl > 1e-4 * (1.0 + np.abs(v[lo]))) & (-zm[lo] * sl > 1e-6)
        return not bool(bad_up.any() or bad_lo.any())


class PythonWorkspace:
    """One ProxSuite dense QP (Python bindings) over ``x = (y, w)``, numpy-owned data."""

    def __init__(self, d: int, s: int, nc: int, eps_abs: float, max_iter: int, bcl: bool = True) -> None:
        nv = d + s
        self.sig = (d, s, nc)
        qp = _PQ.dense.QP(nv, 0, nc, False)
        st = qp.settings
        st.initial_guess = _PQ.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        st.eps_abs = eps_abs
        st.eps_rel = 0.0
        st.max_iter = max_iter
        st.verbose = False
        st.eps_primal_inf = 0.0
        st.eps_dual_inf = 0.0
        st.check_duality_gap = True
        st.eps_duality_gap_abs = 10.0 * eps_abs
        st.eps_duality_gap_rel = 1e-7
        st.bcl_update = bcl
        self._qp = qp
        self.qp = _PythonQP(qp, self)
        self.H = np.zeros((nv, nv))
        if s:
            self.H[d:, d:] = np.eye(s)
        self.diag = (np.arange(d), np.arange(d))
        self.g = np.zeros(nv)
        self.C = np.zeros((nc, nv)) if nc else None
        if s:
            self.C[nc - s :, d:] = -np.eye(s)
        self.l = np.zeros(nc) if nc else None
        self.u = np.zeros(nc) if nc else None
        self.fresh = True

    def run(self) -> tuple[np.ndarray, int, int]:
        qp = self._qp
        if self.fresh:
            qp.init(self.H, self.g, None, None, self.C, self.l, self.u)
            self.fresh = False
        else:
            qp.update(self.H, self.g, None, None, self.C, self.l, self.u)
        qp.solve()
        res = qp.results
        return res.x.copy(), int(res.info.status.value), int(res.info.iter)
