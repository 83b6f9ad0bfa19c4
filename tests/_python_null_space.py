"""Test oracle (not part of the package): the null-space and rank helpers of the Python cascade
(tests/_python_cascade.py): SVDs, numerical rank, least-squares steps in a free subspace, row clean-up.

The cascade keeps what the levels above leave free as an orthonormal basis N (n x d) of directions; a level
moves the point only along N, ``zeta + N y``.
"""

from __future__ import annotations

import numpy as np

try:  # LAPACK called directly is about twice as fast as numpy.linalg.svd on 3 x 12 matrices
    from scipy.linalg.lapack import dgesdd as _dgesdd
except ImportError:  # pragma: no cover - scipy comes with qpsolvers
    _dgesdd = None

PARALLEL_COS = 1.0 - 1e-13
"""Rows whose directions in the free subspace have ``|cos| >`` this are merged (one constraint, two copies)."""
DEAD_ROW = 1e-18
"""A row whose squared norm in the free subspace is below this times its full squared norm is constant."""


def svd(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full SVD ``M = U diag(s) Vt`` (U: r x r, s: min(r, d), Vt: d x d)."""
    if _dgesdd is not None:
        u, s, vt, info = _dgesdd(M, compute_uv=1, full_matrices=1)
        if info == 0:
            return u, s, vt
    u, s, vt = np.linalg.svd(M, full_matrices=True)
    return u, s, vt


def numerical_rank(s: np.ndarray, rank_tol: float) -> int:
    """Numerical rank: singular values (sorted, descending) above ``rank_tol * max(1, s_max)``."""
    sl = s.tolist()
    if not sl:
        return 0
    thr = rank_tol * max(1.0, sl[0])
    r = 0
    for v in sl:
        if v <= thr:
            break
        r += 1
    return r


def ls_increment(
    U: np.ndarray, s: np.ndarray, NV: np.ndarray, rank: int, e: np.ndarray, z: np.ndarray, damping: float
) -> np.ndarray:
    """Increment ``N y`` minimising ``||M y - e||^2 + damping ||z + N y||^2`` over the free subspace.

    With ``M = U diag(s) V^T`` and ``NV = N V``: undamped, the minimum-norm least-squares step
    ``N V_r S_r^-1 U_r^T e``; damped, the normal equations ``(M^T M + lambda I) y = M^T e -
    lambda N^T z`` solved in the singular basis (free directions that M does not see are pulled
    to zero, as the damped QP does).
    """
    if damping == 0.0:
        if rank == 0:
            return np.zeros(NV.shape[0])
        return NV[:, :rank] @ ((U.T[:rank] @ e) / s[:rank])
    p = U.T @ e
    c = NV.T @ z
    k = s.shape[0]
    coef = -c
    coef[:k] = (s * p[:k] - damping * c[:k]) / (s * s + damping)
    return NV @ coef


def merge_parallel_rows(
    G: np.ndarray, lo: np.ndarray, hi: np.ndarray, sq: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows ``lo <= G y <= hi`` with parallel copies merged into one row with the intersected interval.

    ``sq`` holds the squared row norms of G. Degenerate copies of one constraint made ProxSuite stall at
    max_iter on a feasible problem.
    """
    m = G.shape[0]
    if m <= 1:
        return G, lo, hi
    nrm = np.sqrt(sq)
    U = G / nrm[:, None]
    cos = U @ U.T
    par = np.abs(cos) > PARALLEL_COS
    if np.count_nonzero(par) <= m:  # the diagonal is always there
        return G, lo, hi
    lo, hi = lo.copy(), hi.copy()
    keep = np.ones(m, dtype=bool)
    for i in range(m):
        if not keep[i]:
            continue
        for j in np.flatnonzero(par[i, i + 1 :]) + i + 1:
            if not keep[j]:
                continue
            r = nrm[j] / nrm[i] * (1.0 if cos[i, j] > 0.0 else -1.0)  # G_j = r G_i
            a, b = lo[j] / r, hi[j] / r
            if r < 0.0:
                a, b = b, a
            lo[i], hi[i] = max(lo[i], a), min(hi[i], b)
            keep[j] = False
        if lo[i] > hi[i]:  # only by rounding: both intervals hold the current point
            lo[i] = hi[i] = 0.5 * (lo[i] + hi[i])
    return G[keep], lo[keep], hi[keep]
