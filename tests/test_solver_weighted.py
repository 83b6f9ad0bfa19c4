"""OWBC: the weighted QP against closed forms and another QP solver; weights vs strict priority."""

from __future__ import annotations

import numpy as np
import pytest
from _reference_cascade import random_stack, reference_qp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uvms_wbc.exceptions import NonFiniteError, ShapeError
from uvms_wbc.solvers import Level, WeightedSolver, solve_hierarchy, solve_weighted

SETTINGS = settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def weighted_cases(draw, kinds=("eq", "ineq", "upper", "mixed")):
    n = draw(st.integers(3, 30))
    k = draw(st.integers(1, 8))
    level_kinds = draw(st.lists(st.sampled_from(kinds), min_size=k, max_size=k))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    levels = random_stack(rng, n, level_kinds)
    weights = [float(w) for w in 10.0 ** rng.uniform(-2, 2, k)]
    return n, levels, weights


@SETTINGS
@given(case=weighted_cases(kinds=("eq",)))
def test_equality_levels_give_the_weighted_least_squares_solution(case):
    n, levels, weights = case
    reg = 1e-6
    H = reg * np.eye(n) + sum(w * lev.J.T @ lev.J for lev, w in zip(levels, weights, strict=True))
    g = sum(w * lev.J.T @ lev.lower for lev, w in zip(levels, weights, strict=True))
    z_ref = np.linalg.solve(H, g)
    z = solve_weighted(levels, weights, regularization=reg)
    r = np.array([lev.residual_norm(z) for lev in levels])
    r_ref = np.array([lev.residual_norm(z_ref) for lev in levels])
    cost = float(np.dot(weights, r**2) + reg * z @ z)
    cost_ref = float(np.dot(weights, r_ref**2) + reg * z_ref @ z_ref)
    # the cost is flat at the optimum: ProxSuite's tolerance shows in zeta, hardly in the cost
    assert cost == pytest.approx(cost_ref, rel=1e-5, abs=1e-6)


@SETTINGS
@given(case=weighted_cases())
def test_inequality_rows_penalise_their_violation_like_an_independent_qp(case):
    n, levels, weights = case
    reg = 1e-6
    # the same problem for clarabel, every row slacked: min sum w ||s||^2 + reg ||z||^2, l <= J z - s <= u
    m = sum(lev.rows for lev in levels)
    P = np.zeros((n + m, n + m))
    P[:n, :n] = 2 * reg * np.eye(n)
    G, h, r0 = [], [], 0
    for lev, w in zip(levels, weights, strict=True):
        P[n + r0 : n + r0 + lev.rows, n + r0 : n + r0 + lev.rows] = 2 * w * np.eye(lev.rows)
        for i in range(lev.rows):
            row = np.zeros(n + m)
            row[:n], row[n + r0 + i] = lev.J[i], -1.0
            if np.isfinite(lev.upper[i]):
                G.append(row)
                h.append(lev.upper[i])
            if np.isfinite(lev.lower[i]):
                G.append(-row)
                h.append(-lev.lower[i])
        r0 += lev.rows
    x = reference_qp(P, np.zeros(n + m), np.array(G), np.array(h))
    assert x is not None
    z_ref = x[:n]
    z = WeightedSolver(n, regularization=reg).solve(levels, weights).zeta

    def cost(v):
        return sum(w * lev.residual_norm(v) ** 2 for lev, w in zip(levels, weights, strict=True)) + reg * v @ v

    assert cost(z) == pytest.approx(cost(z_ref), rel=1e-5, abs=1e-6)


def test_weights_are_not_strict_priorities():
    a = Level.equality([[1.0, 0.0]], [1.0], "A")
    b = Level.equality([[1.0, 0.0]], [-1.0], "B")  # conflicts with A
    weighted = solve_weighted([a, b], [10.0, 1.0])
    assert weighted[0] == pytest.approx(9.0 / 11.0, abs=1e-6)  # a compromise: A is not met
    strict = solve_hierarchy([a, b])
    assert strict[0] == pytest.approx(1.0, abs=1e-9)  # A is met exactly
    near = solve_weighted([a, b], [1e6, 1.0])
    assert near[0] == pytest.approx(1.0, abs=1e-5)  # only huge weight ratios come close


def test_bounds_and_diagnostics():
    a = Level.equality([[1.0, 0.0], [0.0, 1.0]], [5.0, 0.5], "A")
    res = WeightedSolver(2, bounds=(-np.ones(2), np.ones(2))).solve([a], [1.0])
    assert res.zeta[0] == 1.0 and res.zeta[1] == pytest.approx(0.5, abs=1e-6)
    rep = res.diagnostics.levels[0]
    assert rep.method == "qp" and rep.status == "solved" and rep.residual_norm == pytest.approx(4.0, abs=1e-6)


def test_bad_weights_are_refused():
    a = Level.equality(np.eye(2), [1.0, 0.0], "A")
    with pytest.raises(ShapeError):
        solve_weighted([a], [1.0, 2.0])
    with pytest.raises(ShapeError):
        solve_weighted([a], [[1.0, 2.0, 3.0]])
    with pytest.raises(ValueError):
        solve_weighted([a], [0.0])
    with pytest.raises(NonFiniteError):
        solve_weighted([a], [np.nan])
    per_row = solve_weighted([a], [np.array([1.0, 4.0])])
    np.testing.assert_allclose(per_row, [1.0, 0.0], atol=1e-6)


def test_the_least_squares_point_is_taken_without_a_qp_when_no_inequality_binds():
    rng = np.random.default_rng(3)
    n = 8
    eq = [Level.equality(rng.normal(size=(3, n)), rng.normal(size=3), "a"),
          Level.equality(rng.normal(size=(4, n)), rng.normal(size=4), "b")]
    loose = Level(rng.normal(size=(2, n)), -1e3, 1e3, "loose")
    solver = WeightedSolver(n)
    res = solver.solve([*eq, loose], [100.0, 1.0, 10.0])
    assert res.diagnostics.qp_count == 0
    tight = Level(loose.J, -1e-3, 1e-3, "tight")
    res_tight = solver.solve([*eq, tight], [100.0, 1.0, 10.0])
    assert res_tight.diagnostics.qp_count == 1
    # the loose row does not bind, so it cannot change the answer: equal to the equality-only solve
    np.testing.assert_allclose(res.zeta, solver.solve(eq, [100.0, 1.0]).zeta, atol=1e-12)
