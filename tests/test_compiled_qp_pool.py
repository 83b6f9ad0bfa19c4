"""The compiled QP pool (uvms_wbc._core.QPPool, cpp/qp_pool.hpp, behind uvms_wbc.solvers.qp_pool.QPPool) against
its Python oracle (tests/_python_qp_pool.py, whose policy tests/test_solver_qp_pool.py pins down on scripted
workspaces): on sequences of slowly varying random QPs under one key (warm starts), on QPs that stop at
max_iter (the inaccurate and failed verdicts, the retries) and with keys and sizes that change, both give the
same answers (to 1e-12: Eigen's vectorised sums depend on where a buffer starts), verdicts, iterations and
counts; the KKT conditions of the answers are checked on their own."""

from __future__ import annotations

import numpy as np
import pytest
from _python_qp_pool import QPPool as OraclePool

from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError
from uvms_wbc.solvers.exceptions import IterationLimitError
from uvms_wbc.solvers.qp_pool import QPPool


def _qp(rng: np.random.Generator, d: int, s: int, m: int) -> tuple[np.ndarray, ...]:
    """A level-shaped QP over x = (y, w): a semidefinite H on y (rank <= d), the slacks weighted by 1, m rows
    on y then s rows with -1 on their slacks."""
    k = d + s
    A = rng.standard_normal((max(d - 1, 1), d))
    H = np.zeros((k, k))
    H[:d, :d] = A.T @ A + 1e-3 * np.eye(d)
    H[d:, d:] = np.eye(s)
    g = np.r_[rng.standard_normal(d), np.zeros(s)]
    C = np.zeros((m + s, k))
    C[:, :d] = rng.standard_normal((m + s, d))
    C[m + np.arange(s), d + np.arange(s)] = -1.0
    lo = -rng.uniform(0.05, 0.5, m + s)
    hi = rng.uniform(0.05, 0.5, m + s)
    return H, g, C, lo, hi


def _oracle_solve(pool: OraclePool, key, H, g, C, lo, hi, s):
    d = H.shape[0] - s

    def fill(ws) -> None:
        ws.H[:] = H
        ws.g[:] = g
        if C.shape[0]:
            ws.C[:] = C
            ws.l[:] = lo
            ws.u[:] = hi

    return pool.run(key, d, s, C.shape[0], fill, "L", 0)


def _kkt_ok(H, g, C, lo, hi, x, tol=1e-6) -> bool:
    """x is feasible and no feasible direction along the active set lowers the objective (checked by the
    projected gradient onto the rows that are not active)."""
    r = C @ x
    if np.any(r < lo - tol) or np.any(r > hi + tol):
        return False
    grad = H @ x + g
    active = (r <= lo + 1e-6) | (r >= hi - 1e-6)
    A = C[active]
    if A.shape[0] == 0:
        return float(np.linalg.norm(grad)) < 1e-5
    lam, *_ = np.linalg.lstsq(A.T, -grad, rcond=None)
    return float(np.linalg.norm(grad + A.T @ lam)) < 1e-5


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_pool_answers_as_the_oracle_on_warm_sequences(seed):
    rng = np.random.default_rng(seed)
    d, s, m = int(rng.integers(2, 7)), int(rng.integers(0, 4)), int(rng.integers(0, 5))
    compiled, oracle = QPPool(1e-9, 200, 1e-6), OraclePool(1e-9, 200, 1e-6)
    H, g, C, lo, hi = _qp(rng, d, s, m)
    for _ in range(25):                                   # slowly varying: the warm path is taken
        g = g + 0.05 * rng.standard_normal(g.size) * np.r_[np.ones(d), np.zeros(s)]
        x1, st1, it1 = compiled.solve(("main", 0), H, g, C, lo, hi, s, "L", 0)
        x2, st2, it2 = _oracle_solve(oracle, ("main", 0), H, g, C, lo, hi, s)
        np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-12)   # the same QPs; buffers aligned differently
        assert (st1, it1) == (st2, it2)
        assert _kkt_ok(H, g, C, lo, hi, x1)
    assert (compiled.qp_count, compiled.total_iterations, compiled.workspaces_built, len(compiled)) == (
        oracle.qp_count, oracle.total_iterations, oracle.workspaces_built, len(oracle))
    assert compiled.workspaces_built == 1                # every later solve warm-started the first workspace


def test_stops_at_max_iter_give_the_same_verdicts_retries_and_failure():
    rng = np.random.default_rng(11)
    verdicts = set()
    for max_iter in (1, 2, 5, 200):
        for accept_tol in (0.0, 1e-1, 10.0):
            compiled, oracle = QPPool(1e-12, max_iter, accept_tol), OraclePool(1e-12, max_iter, accept_tol)
            H, g, C, lo, hi = _qp(rng, 5, 2, 3)
            try:
                x2, st2, it2 = _oracle_solve(oracle, ("b", 1), H, g, C, lo, hi, 2)
            except IterationLimitError as e:
                with pytest.raises(IterationLimitError) as got:
                    compiled.solve(("b", 1), H, g, C, lo, hi, 2, "L", 0)
                assert str(got.value) == str(e)
                assert (got.value.iterations, got.value.status) == (e.iterations, e.status)
                verdicts.add("failed")
            else:
                x1, st1, it1 = compiled.solve(("b", 1), H, g, C, lo, hi, 2, "L", 0)
                np.testing.assert_allclose(x1, x2, rtol=0, atol=1e-12)
                assert (st1, it1) == (st2, it2)
                verdicts.add(st1)
            assert (compiled.qp_count, compiled.workspaces_built, len(compiled)) == (
                oracle.qp_count, oracle.workspaces_built, len(oracle))
    assert verdicts == {"solved", "inaccurate", "failed"}        # every branch of the policy was taken


def test_keys_and_sizes_keep_their_own_workspaces():
    rng = np.random.default_rng(3)
    pool = QPPool(1e-9, 200, 1e-6)
    a, b = _qp(rng, 3, 1, 2), _qp(rng, 4, 0, 1)
    pool.solve(("x", 0), *a, 1, "L", 0)
    pool.solve(("x", 1), *b, 0, "L", 1)
    pool.solve(("x", 0), *a, 1, "L", 0)
    assert (len(pool), pool.workspaces_built) == (2, 2)
    pool.solve(("x", 0), *b, 0, "L", 0)                  # other sizes under a kept key: rebuilt
    assert (len(pool), pool.workspaces_built) == (2, 3)
    pool.clear()
    assert len(pool) == 0


def test_bad_problems_and_options_are_named():
    pool = QPPool(1e-9, 100, 1e-6)
    H, g, C, lo, hi = _qp(np.random.default_rng(0), 3, 1, 1)
    with pytest.raises(ShapeError, match=r"QPPool\.solve"):
        pool.solve(("k", 0), H[:2], g, C, lo, hi, 1, "L", 0)
    with pytest.raises(ShapeError, match="s must be"):
        pool.solve(("k", 0), H, g, C, lo, hi, 5, "L", 0)
    bad = H.copy()
    bad[0, 0] = np.nan
    with pytest.raises(NonFiniteError, match="finite"):
        pool.solve(("k", 0), bad, g, C, lo, hi, 1, "L", 0)
    with pytest.raises(ParameterError, match="max_iter"):
        QPPool(1e-9, 0, 1e-6)
