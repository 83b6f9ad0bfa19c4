"""The strict cascade in DAQP's own hierarchical (lexicographic) mode: the whole cascade in one C call.

The bounds are a first, hard level. DAQP has no final minimum-norm level: among the points that solve every
level it returns its own choice, so its zeta can differ where the stack leaves freedom.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from uvms_wbc.solvers import Level


class DaqpHierarchy:
    """The strict cascade in DAQP's hierarchical mode: one ``daqp.solve`` with break points.

    The variable bounds are the first level, of hard rows (``sense`` 0); every task row is soft (8), so
    DAQP minimises each level's violation in priority order. Infinite bounds are passed as +-1e30.

    ``primal_tol`` defaults to 1e-10, as accurate as our cascade: DAQP's own default (1e-6) left level
    residuals up to ~5e-6 on stacks whose levels can all be met exactly, at about the same speed.
    """

    BIG = 1e30

    def __init__(self, n: int, bounds: tuple[np.ndarray, np.ndarray] | None, primal_tol: float = 1e-10) -> None:
        import daqp

        self._solve = daqp.solve
        self.primal_tol = float(primal_tol)
        self.n = int(n)
        self.bounds = bounds
        self.failures = 0
        self._last = np.zeros(self.n)
        self._cache: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    def solve(self, levels: Sequence[Level]) -> np.ndarray:
        """DAQP's zeta (n,); on exitflag < 0 the previous answer, counted in ``failures``."""
        n = self.n
        Js = [lev.J for lev in levels]
        los = [lev.lower for lev in levels]
        his = [lev.upper for lev in levels]
        sizes = tuple(lev.rows for lev in levels)
        if self.bounds is not None:
            Js.insert(0, np.eye(n))
            los.insert(0, np.asarray(self.bounds[0], float))
            his.insert(0, np.asarray(self.bounds[1], float))
            sizes = (n, *sizes)
        cached = self._cache.get(sizes)
        if cached is None:
            bp = np.cumsum(sizes).astype(np.int32)
            sense = np.full(int(bp[-1]), 8, dtype=np.int32)
            if self.bounds is not None:
                sense[:n] = 0
            cached = self._cache[sizes] = (bp, sense)
        bp, sense = cached
        A = np.vstack(Js)
        lo = np.clip(np.concatenate(los), -self.BIG, self.BIG)
        hi = np.clip(np.concatenate(his), -self.BIG, self.BIG)
        x, _, flag, _ = self._solve(None, None, A, hi, lo, sense.copy(), bp, primal_tol=self.primal_tol)
        if flag < 0 or not np.all(np.isfinite(x)):
            self.failures += 1
            return self._last
        self._last = np.asarray(x, float)
        return self._last

