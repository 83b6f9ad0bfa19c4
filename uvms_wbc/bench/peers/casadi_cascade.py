"""The textbook strict cascade as one CasADi function (the paper's tool).

The whole chain of ``conic`` calls is built once as an MX graph per stack structure and called each step with
one parameter vector (the levels' J and bounds), so that CasADi's argument conversion is paid once per step.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from uvms_wbc.solvers import Level


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the C-level standard output (qpOASES prints its licence banner when a solver is made)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # captured by pytest or not a real file
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, fd)
        os.close(saved)


class CasadiCascade:
    """The textbook HWBC cascade as one CasADi ``Function`` of the levels' data, per stack structure.

    The structure (row count and equality mask of every level) selects a function built on first use:
    an MX graph chaining one ``casadi.conic`` (``plugin``) per level and the final minimum-norm QP, with
    the same QPs as :class:`.QpsolversCascade` (two-sided rows natively). ``solve(levels) -> zeta`` packs
    the levels' J and bounds into one vector and calls it. ``build_count`` counts functions built;
    ``recoveries`` counts calls that failed hot and were solved again on a freshly built function (its
    build time included in the call's time).
    """

    def __init__(self, n: int, bounds: tuple[np.ndarray, np.ndarray] | None, plugin: str = "qpoases", *,
                 regularization: float = 1e-8, tol: float = 1e-7) -> None:
        import casadi

        if not casadi.has_conic(plugin):
            raise ValueError(f"CasADi has no conic plugin {plugin!r}")
        self._ca = casadi
        self.n, self.plugin = int(n), plugin
        big = np.inf
        self.lb = np.full(self.n, -big) if bounds is None else np.asarray(bounds[0], float)
        self.ub = np.full(self.n, big) if bounds is None else np.asarray(bounds[1], float)
        self.eps, self.tol = float(regularization), float(tol)
        self._fns: dict[tuple, Any] = {}
        self.build_count = 0
        self.recoveries = 0
        self.failures = 0
        self._last = np.zeros(self.n)

    def _options(self) -> dict[str, Any]:
        opts: dict[str, Any] = {"error_on_fail": False}
        if self.plugin == "qpoases":
            opts["printLevel"] = "none"
        return opts

    def _build(self, structure: tuple[tuple[bool, ...], ...]) -> Any:
        ca = self._ca
        n = self.n
        sizes = [len(eq) for eq in structure]
        p = ca.MX.sym("p", sum(m * n + 2 * m for m in sizes))
        frozen_J: list[Any] = []   # rows above as MX blocks, with their bounds
        frozen_lo: list[Any] = []
        frozen_hi: list[Any] = []
        off = 0
        zeta = None
        for eq in structure:
            m = len(eq)
            J = ca.reshape(p[off : off + m * n], n, m).T  # row-major J packed
            off += m * n
            lo = p[off : off + m]
            off += m
            hi = p[off : off + m]
            off += m
            ie = [i for i in range(m) if eq[i]]
            ii = [i for i in range(m) if not eq[i]]
            s = len(ii)
            nx = n + s
            H = ca.MX.zeros(nx, nx)
            g = ca.MX.zeros(nx, 1)
            if ie:
                JE = J[ie, :]
                H[:n, :n] = 2.0 * ca.mtimes(JE.T, JE)
                g[:n] = -2.0 * ca.mtimes(JE.T, lo[ie])
            H[:n, :n] = H[:n, :n] + 2.0 * self.eps * ca.DM.eye(n)
            if s:
                H[n:, n:] = 2.0 * ca.DM.eye(s)
            blocks, lba, uba = [], [], []
            for Jf, lf, hf in zip(frozen_J, frozen_lo, frozen_hi, strict=True):
                blocks.append(ca.horzcat(Jf, ca.MX.zeros(Jf.shape[0], s)) if s else Jf)
                lba.append(lf)
                uba.append(hf)
            if s:
                JI = J[ii, :]
                blocks.append(ca.horzcat(JI, -ca.DM.eye(s)))
                lba.append(lo[ii])
                uba.append(hi[ii])
            x = self._conic(H, g, blocks, lba, uba, nx, s)
            zeta = x[:n]
            if ie:
                JE = J[ie, :]
                v = ca.mtimes(JE, zeta)
                frozen_J.append(JE)
                frozen_lo.append(v)
                frozen_hi.append(v)
            if s:
                JI = J[ii, :]
                v = ca.mtimes(JI, zeta)
                w = v - ca.fmin(ca.fmax(v, lo[ii]), hi[ii])
                frozen_J.append(JI)
                frozen_lo.append(lo[ii] + w - self.tol)
                frozen_hi.append(hi[ii] + w + self.tol)
        H = 2.0 * ca.DM.eye(n)
        g = ca.MX.zeros(n, 1)
        x = self._conic(H, g, list(frozen_J), frozen_lo, frozen_hi, n, 0)
        self.build_count += 1
        return ca.Function("cascade", [p], [x[:n]])

    def _conic(self, H: Any, g: Any, blocks: list[Any], lba: list[Any], uba: list[Any], nx: int, s: int) -> Any:
        ca = self._ca
        lbx = np.concatenate((self.lb, np.full(s, -np.inf)))
        ubx = np.concatenate((self.ub, np.full(s, np.inf)))
        if blocks:
            A = ca.vertcat(*blocks)
            la, ua = ca.vertcat(*lba), ca.vertcat(*uba)
        else:
            A = ca.MX.zeros(0, nx)
            la = ua = ca.MX.zeros(0, 1)
        sp = {"h": ca.Sparsity.dense(nx, nx), "a": ca.Sparsity.dense(A.shape[0], nx)}
        solver = ca.conic(f"level{len(self._fns)}_{nx}_{A.shape[0]}", self.plugin, sp, self._options())
        r = solver(h=H, g=g, a=A, lba=la, uba=ua, lbx=ca.DM(lbx), ubx=ca.DM(ubx))
        return r["x"]

    def solve(self, levels: Sequence[Level]) -> np.ndarray:
        """The cascade's zeta (n,); a non-finite answer counts in ``failures`` and returns the previous one."""
        structure = tuple(tuple(bool(e) for e in lev.equality_rows) for lev in levels)
        fn = self._fns.get(structure)
        parts = []
        for lev in levels:
            parts += [lev.J.ravel(), lev.lower, lev.upper]
        p = np.concatenate(parts)
        if fn is None:
            with _quiet_stdout():
                fn = self._fns[structure] = self._build(structure)
        try:
            z = np.asarray(fn(p)).ravel()
        except RuntimeError:
            # qpOASES's hot start (homotopy from the previous QP) can stop on "QP is infeasible" when the
            # data moved: recover on a freshly built (cold) function, which becomes the one hot-started next.
            self.recoveries += 1
            try:
                with _quiet_stdout():
                    fn = self._fns[structure] = self._build(structure)
                    z = np.asarray(fn(p)).ravel()
            except RuntimeError:
                self.failures += 1
                return self._last
        if not np.all(np.isfinite(z)):
            self.failures += 1
            return self._last
        self._last = z
        return z

