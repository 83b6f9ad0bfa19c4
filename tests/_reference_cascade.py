"""Independent reference computations for the solver tests (not part of the package).

- :func:`nullspace_cascade`: the closed-form null-space projection solution of an equality-only
  stack (recursive pseudo-inverses with numpy), which is the minimum-norm lexicographic solution.
- :func:`qp_cascade`: the textbook slack form of the cascade (42), every row slacked, solved level
  by level through ``qpsolvers`` with another back-end (clarabel by default;
  quadprog was inaccurate on these semidefinite problems), then a minimum-norm
  level. Returns the solution and the optimal slack norm of every level.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import qpsolvers

from uvms_wbc.solvers import Level


def _pinv(A: np.ndarray, tol: float) -> np.ndarray:
    """Pseudo-inverse dropping singular values <= tol (absolute: a projected Jacobian that the
    levels above have emptied must count as zero, not be inverted at its rounding-noise scale)."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    inv = np.where(s > tol, 1.0 / np.where(s > tol, s, 1.0), 0.0)
    return (Vt.T * inv) @ U.T


def nullspace_cascade(levels: Sequence[Level], n: int, rcond: float = 1e-9) -> np.ndarray:
    """``z_k = z_{k-1} + pinv(J_k P_{k-1}) (b_k - J_k z_{k-1})``, ``P_k = P_{k-1} - pinv(J_k P_{k-1}) J_k P_{k-1}``."""
    z = np.zeros(n)
    P = np.eye(n)
    for lev in levels:
        assert lev.is_equality
        JP = lev.J @ P
        pinv = _pinv(JP, rcond * max(1.0, float(np.linalg.norm(lev.J, 2))))
        z = z + pinv @ (lev.lower - lev.J @ z)
        P = P - pinv @ JP
        P = 0.5 * (P + P.T)
    return z


def slack(lev: Level, z: np.ndarray) -> np.ndarray:
    v = lev.J @ z
    return v - np.clip(v, lev.lower, lev.upper)


def _two_sided(C: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``lo <= C x <= hi`` as ``G x <= h``, dropping infinite sides."""
    up = np.isfinite(hi)
    dn = np.isfinite(lo)
    G = np.vstack((C[up], -C[dn]))
    h = np.concatenate((hi[up], -lo[dn]))
    return G, h


def reference_qp(P, q, G, h, lb=None, ub=None, solver="clarabel"):  # type: ignore[no-untyped-def]
    """``qpsolvers.solve_qp`` with ``solver`` (dense matrices, its conversion warning muted);
    on failure retry with daqp. ``None`` if both fail."""
    for name in (solver, "daqp"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            x = qpsolvers.solve_qp(P, q, G, h, lb=lb, ub=ub, solver=name)
        if x is not None:
            return x
    return None


def qp_cascade(
    levels: Sequence[Level],
    n: int,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    solver: str = "clarabel",
    tol: float = 1e-7,
) -> tuple[np.ndarray, np.ndarray]:
    """Solve (42) level by level with ``qpsolvers``; return (zeta, per-level optimal slack norms)."""
    fixed_C: list[np.ndarray] = []
    fixed_lo: list[np.ndarray] = []
    fixed_hi: list[np.ndarray] = []
    norms = []
    lb = ub = None
    if bounds is not None:
        lb, ub = (np.asarray(b, dtype=float) for b in bounds)
    z = np.zeros(n)
    for lev in levels:
        m = lev.rows
        nv = n + m
        P = np.zeros((nv, nv))
        P[n:, n:] = np.eye(m)
        P[:n, :n] = 1e-12 * np.eye(n)
        q = np.zeros(nv)
        rows = [np.hstack((lev.J, -np.eye(m)))]
        los = [lev.lower]
        his = [lev.upper]
        for C, lo, hi in zip(fixed_C, fixed_lo, fixed_hi, strict=True):
            rows.append(np.hstack((C, np.zeros((C.shape[0], m)))))
            los.append(lo)
            his.append(hi)
        G, h = _two_sided(np.vstack(rows), np.concatenate(los), np.concatenate(his))
        vlb = vub = None
        if lb is not None:
            vlb = np.concatenate((lb, np.full(m, -np.inf)))
            vub = np.concatenate((ub, np.full(m, np.inf)))
        x = reference_qp(P, q, G, h, vlb, vub, solver)
        assert x is not None, f"reference {solver} failed on level {lev.name!r}"
        z = x[:n] if lb is None else np.clip(x[:n], lb, ub)
        w = slack(lev, z)
        norms.append(float(np.linalg.norm(w)))
        fixed_C.append(lev.J)
        fixed_lo.append(lev.lower + w - tol)
        fixed_hi.append(lev.upper + w + tol)
    # minimum-norm level
    if fixed_C:
        G, h = _two_sided(np.vstack(fixed_C), np.concatenate(fixed_lo), np.concatenate(fixed_hi))
    else:
        G, h = None, None
    x = reference_qp(np.eye(n), np.zeros(n), G, h, lb, ub, solver)
    assert x is not None, f"reference {solver} failed on the minimum-norm level"
    return x, np.array(norms)


def random_stack(
    rng: np.random.Generator,
    n: int,
    kinds: Sequence[str],
    *,
    max_rows: int = 3,
    duplicate: Sequence[bool] = (),
    width: float = 0.5,
) -> list[Level]:
    """A random stack for the tests: one level per entry of ``kinds``.

    ``kinds``: ``"eq"`` (equality rows), ``"ineq"`` (two-sided), ``"upper"`` (``-inf`` below),
    ``"mixed"`` (equality and inequality rows). ``duplicate[k]`` copies the first row of a random
    higher level into level k (an exactly rank-deficient stack, the case that breaks naive fixing).
    """
    levels: list[Level] = []
    for k, kind in enumerate(kinds):
        m = int(rng.integers(1, max_rows + 1))
        J = rng.standard_normal((m, n))
        if k < len(duplicate) and duplicate[k] and levels:
            src = levels[int(rng.integers(len(levels)))]
            J[0] = src.J[0]
        c = rng.standard_normal(m)
        half = width * (0.2 + rng.random(m))
        if kind == "eq":
            lo, hi = c, c.copy()
        elif kind == "ineq":
            lo, hi = c - half, c + half
        elif kind == "upper":
            lo, hi = np.full(m, -np.inf), c
        elif kind == "mixed":
            eq = rng.random(m) < 0.5
            lo, hi = np.where(eq, c, c - half), np.where(eq, c, c + half)
        else:
            raise ValueError(kind)
        levels.append(Level(J, lo, hi, f"L{k}"))
    return levels
