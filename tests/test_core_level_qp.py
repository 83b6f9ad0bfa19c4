"""The compiled level QP (uvms_wbc._core.LevelQP) against its optimality conditions and against the
Python-bindings workspace it replaced (tests/_python_workspace.py), alone and inside the Python cascade
(tests/_python_cascade.py, whose QPs go through the pool that WeightedSolver uses)."""

from __future__ import annotations

import _python_qp_pool as qp_pool
import numpy as np
import pytest
from _python_cascade import PythonContinuousSolver, PythonHierarchicalSolver
from _python_workspace import PythonWorkspace
from hypothesis import given
from test_solver_hierarchical import SETTINGS, stacks

from uvms_wbc import _core


def _random_qp(rng: np.random.Generator, d: int, s: int, nc: int, ws) -> None:  # type: ignore[no-untyped-def]
    """A strictly convex QP with a feasible point at 0 written into ws's buffers (slack structure kept)."""
    A = rng.normal(size=(d, d))
    ws.H[:d, :d] = A @ A.T + 0.1 * np.eye(d)
    ws.g[:] = rng.normal(size=d + s)
    if nc:
        ws.C[: nc - s, :d] = rng.normal(size=(nc - s, d))
        ws.C[nc - s :, :d] = rng.normal(size=(s, d))
        ws.l[:] = -rng.uniform(0.05, 0.5, nc)
        ws.u[:] = rng.uniform(0.05, 0.5, nc)


@pytest.mark.parametrize("seed", range(6))
def test_level_qp_meets_its_kkt_conditions_and_matches_the_python_workspace(seed):
    rng = np.random.default_rng(seed)
    d, s = 4 + seed, seed % 3
    nc = s + 3 + seed
    qp = _core.LevelQP(d, s, nc, 1e-10, 500, True)
    ref = PythonWorkspace(d, s, nc, 1e-10, 500)
    for _ in range(3):  # the warm-started updates too
        state = rng.bit_generator.state
        _random_qp(rng, d, s, nc, qp)
        rng.bit_generator.state = state
        _random_qp(rng, d, s, nc, ref)
        x, status, _ = qp.run()
        assert status == _core.STATUS_SOLVED and _core.status_name(status) == "PROXQP_SOLVED"
        H, g, C, lo, hi, z = np.array(qp.H), np.array(qp.g), np.array(qp.C), np.array(qp.l), np.array(qp.u), qp.z
        v = C @ x
        # KKT: stationarity, primal feasibility, sign and complementarity of the multipliers
        np.testing.assert_allclose(H @ x + g + C.T @ z, 0.0, atol=1e-8)
        assert np.all(v >= lo - 1e-8) and np.all(v <= hi + 1e-8)
        assert np.all(np.abs(z[z > 1e-8] * (hi - v)[z > 1e-8]) < 1e-7)
        assert np.all(np.abs(z[z < -1e-8] * (v - lo)[z < -1e-8]) < 1e-7)
        assert qp.complementary()
        x_ref, status_ref, _ = ref.run()
        assert status_ref == status
        np.testing.assert_allclose(x, x_ref, atol=1e-8)


def test_the_buffers_are_the_solver_data_and_the_slack_structure_is_set():
    qp = _core.LevelQP(2, 1, 2, 1e-10, 100, True)
    H, C = qp.H, qp.C
    assert H.shape == (3, 3) and C.shape == (2, 3) and qp.l.shape == (2,)
    assert H[2, 2] == 1.0 and C[1, 2] == -1.0 and np.count_nonzero(H) == 1 and np.count_nonzero(C) == 1
    # min ||y - a||^2 with one row y_0 - w in [-10, 10] left inactive: y = a, written through the views only
    H[:2, :2] = np.eye(2)
    qp.g[:2] = [-1.0, 2.0]
    C[0, :2] = [0.0, 1.0]
    C[1, 0] = 1.0
    qp.l[:] = -10.0
    qp.u[:] = 10.0
    x, status, _ = qp.run()
    assert status == _core.STATUS_SOLVED
    np.testing.assert_allclose(x, [1.0, -2.0, 0.0], atol=1e-8)
    qp.u[0] = -3.0  # the row y_1 <= -3 now binds: the view's write reaches the next (warm) solve
    x, status, _ = qp.run()
    assert status == _core.STATUS_SOLVED
    np.testing.assert_allclose(x[:2], [1.0, -3.0], atol=1e-7)
    del qp
    H[0, 0] = 2.0  # a view keeps its solver alive
    assert H[0, 0] == 2.0


def test_max_iter_is_reported():
    qp = _core.LevelQP(3, 0, 3, 1e-12, 1, True)
    _random_qp(np.random.default_rng(0), 3, 0, 3, qp)
    qp.u[:] = -0.01  # 0 infeasible: the one iteration cannot finish
    _, status, iters = qp.run()
    assert status == _core.STATUS_MAX_ITER and _core.status_name(status) == "PROXQP_MAX_ITER_REACHED" and iters == 1


def _both(monkeypatch, make, solve):  # type: ignore[no-untyped-def]
    """The cascade's answer with the compiled workspace, then with the Python-bindings oracle."""
    compiled = solve(make())
    with monkeypatch.context() as m:
        m.setattr(qp_pool.QPPool, "workspace_class", PythonWorkspace)
        oracle = solve(make())
    return compiled, oracle


@SETTINGS
@given(case=stacks())
@pytest.mark.parametrize("closed_form", [True, False])
def test_cascade_on_the_compiled_qps_equals_the_python_oracle_on_every_level(closed_form, case):
    n, levels, bounds = case
    with pytest.MonkeyPatch.context() as mp:
        a, b = _both(mp, lambda: PythonHierarchicalSolver(n, bounds, closed_form=closed_form),
                     lambda s: s.solve(levels))
    # relative to the residual's size too: a relaxed level can be left tens of units off (seen: 64.02 off by 8.5e-8)
    np.testing.assert_allclose(a.diagnostics.residual_norms, b.diagnostics.residual_norms, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(a.zeta, b.zeta, rtol=0, atol=1e-8 * (1.0 + np.linalg.norm(b.zeta)))
    if not closed_form:  # (with certificates a decision at its tolerance can go either way on 1e-16 changes)
        assert [r.method for r in a.diagnostics.levels] == [r.method for r in b.diagnostics.levels]


@SETTINGS
@given(case=stacks(max_levels=5))
def test_transition_insert_on_the_compiled_qps_equals_the_python_oracle(case):
    n, levels, bounds = case
    old, new = levels[:-1], levels[-1]
    with pytest.MonkeyPatch.context() as mp:
        a, b = _both(mp, lambda: PythonContinuousSolver(n, bounds), lambda s: s.insert(old, 0, new, 0.4))
    np.testing.assert_allclose(a.zeta, b.zeta, rtol=0, atol=1e-8 * (1.0 + np.linalg.norm(b.zeta)))
