"""OWBC (one weighted QP) on problems solved by hand: hard bounds, slacked inequality rows, the regularization,
the closed-form shortcut (taken exactly when the least-squares point is feasible, bounds included) and the
diagnostics it reports."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers import Level, solve_weighted
from uvms_wbc.solvers.exceptions import SolverOptionError
from uvms_wbc.solvers.weighted import WeightedSolver


def test_hard_bounds_clip_a_separable_least_squares_answer():
    eq = Level.equality(np.eye(2), [3.0, -3.0], "E")
    z = solve_weighted([eq], [1.0], bounds=([-1.0, -1.0], [1.0, 1.0]))
    np.testing.assert_allclose(z, [1.0, -1.0], atol=1e-6)


def test_a_lower_bound_alone_is_respected():
    eq = Level.equality([[1.0]], [-3.0], "E")
    res = WeightedSolver(1, ([-1.0], [1.0])).solve([eq], [1.0])
    np.testing.assert_allclose(res.zeta, [-1.0], atol=1e-6)


def test_a_lower_bound_in_a_coupled_task_is_not_a_clip():
    # min (z1 + 3)^2 + (z1 + z2)^2 with z1 >= -1: z = (-1, 1); clipping the free optimum (-3, 3) would give (-1, 3)
    eq = Level.equality([[1.0, 0.0], [1.0, 1.0]], [-3.0, 0.0], "E")
    z = solve_weighted([eq], [1.0], bounds=([-1.0, -10.0], [10.0, 10.0]))
    np.testing.assert_allclose(z, [-1.0, 1.0], atol=1e-5)


def test_a_one_sided_bound_with_a_rank_deficient_task():
    # min (z1 + z2 - 2)^2 + r |z|^2 with z1 <= 0.5: z1 = 0.5, z2 = 1.5 / (1 + r)
    eq = Level.equality([[1.0, 1.0]], [2.0], "E")
    z = solve_weighted([eq], [1.0], bounds=([-math.inf, -math.inf], [0.5, math.inf]), regularization=1e-6)
    np.testing.assert_allclose(z, [0.5, 1.5], atol=1e-5)


def test_bounds_on_some_variables_only_hold_those_and_leave_the_others_free():
    # min |z - (3, -3, 1)|^2 with z0 <= 1 and z1 >= -1 (two bound rows for three variables), z2 free: (1, -1, 1)
    eq = Level.equality(np.eye(3), [3.0, -3.0, 1.0], "E")
    res = WeightedSolver(3, ([-math.inf, -1.0, -math.inf], [1.0, math.inf, math.inf]), regularization=0.0).solve(
        [eq], [1.0])
    np.testing.assert_allclose(res.zeta, [1.0, -1.0, 1.0], atol=1e-6)
    assert res.diagnostics.qp_count >= 1                     # the least-squares point is outside: the QP decided


@pytest.mark.parametrize("w1, w2", [(1.0, 1.0), (1.0, 4.0), (3.0, 0.5)])
def test_a_slacked_inequality_trades_against_the_equality_by_its_weight(w1, w2):
    # min w1 |z - 1|^2 + w2 s^2 with z1 + z2 + z3 - s <= 1: by symmetry z_i = c = (w1 + w2) / (w1 + 3 w2)
    eq = Level.equality(np.eye(3), [1.0, 1.0, 1.0], "E")
    ineq = Level([[1.0, 1.0, 1.0]], [-math.inf], [1.0], "I")
    res = WeightedSolver(3).solve([eq, ineq], [w1, w2])
    c = (w1 + w2) / (w1 + 3 * w2)
    np.testing.assert_allclose(res.zeta, [c, c, c], atol=1e-5)
    assert res.diagnostics.qp_count >= 1 and res.diagnostics.total_iterations >= 1


def test_the_regularization_pulls_towards_zero_by_its_closed_form():
    # min (z1 - 1)^2 + r |z|^2: z = (1 / (1 + r), 0)
    eq = Level.equality([[1.0, 0.0]], [1.0], "E")
    for r in (1.0, 3.0):
        np.testing.assert_allclose(solve_weighted([eq], [1.0], regularization=r), [1.0 / (1.0 + r), 0.0], atol=1e-12)
    # zero is allowed: a full-rank task is then met exactly
    full = Level.equality(np.eye(2), [1.0, 0.0], "F")
    np.testing.assert_array_equal(solve_weighted([full], [1.0], regularization=0.0), [1.0, 0.0])


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_a_bad_regularization_is_refused(bad):
    with pytest.raises(SolverOptionError, match="regularization"):
        WeightedSolver(2, regularization=bad)


def test_solver_options_reach_the_engine():
    with pytest.raises(SolverOptionError, match="eps_abs"):
        WeightedSolver(2, eps_abs=-1.0)
    with pytest.raises(SolverOptionError, match="eps_abs"):
        solve_weighted([Level.equality(np.eye(2), [1.0, 0.0])], [1.0], eps_abs=-1.0)


def test_a_given_n_must_match_the_levels():
    with pytest.raises(ShapeError, match="columns"):
        solve_weighted([Level.equality(np.eye(2), [1.0, 0.0])], [1.0], n=3)


@pytest.mark.parametrize("lower, upper, bounds", [
    (1.0, 2.0, None),            # least-squares point exactly on the inequality's lower bound
    (0.0, 1.0, None),            # ... on its upper bound
    (-5.0, 5.0, ([1.0], [2.0])),  # on a hard lower bound
    (-5.0, 5.0, ([0.0], [1.0])),  # on a hard upper bound
    (-5.0, 5.0, ([-5.0], [5.0])),  # well inside
])
def test_a_feasible_least_squares_point_needs_no_qp(lower, upper, bounds):
    eq = Level.equality([[1.0]], [1.0], "E")
    ineq = Level([[1.0]], [lower], [upper], "I")
    t0 = time.perf_counter()
    res = WeightedSolver(1, bounds, regularization=0.0).solve([eq, ineq], [1.0, 1.0])
    elapsed = time.perf_counter() - t0
    assert res.zeta.tolist() == [1.0]
    d = res.diagnostics
    assert d.qp_count == 0 and d.total_iterations == 0
    assert [lv.iterations for lv in d.levels] == [0, 0]
    assert [lv.residual_norm for lv in d.levels] == [0.0, 0.0]
    assert 0.0 < d.solve_time <= elapsed


def test_the_qp_path_reports_its_residuals_and_time():
    eq = Level.equality([[1.0]], [3.0], "E")
    t0 = time.perf_counter()
    res = WeightedSolver(1, ([-1.0], [1.0])).solve([eq], [1.0])
    elapsed = time.perf_counter() - t0
    d = res.diagnostics
    assert d.qp_count >= 1 and d.total_iterations >= 1
    assert 0.0 < d.solve_time <= elapsed
    assert d.levels[0].residual_norm == pytest.approx(2.0, abs=1e-5)


@pytest.mark.parametrize("w1, w2", [(1.0, 1.0), (1.0, 3.0)])
def test_a_violated_lower_inequality_bound_sends_the_step_to_the_qp(w1, w2):
    # min w1 (z - 1)^2 + w2 s^2 with z + s >= 2: z = (w1 + 2 w2) / (w1 + w2); the least-squares point z = 1
    # breaks the row's lower side, so the closed form must not be taken
    eq = Level.equality([[1.0]], [1.0], "E")
    ineq = Level([[1.0]], [2.0], [math.inf], "I")
    res = WeightedSolver(1, regularization=0.0).solve([eq, ineq], [w1, w2])
    np.testing.assert_allclose(res.zeta, [(w1 + 2.0 * w2) / (w1 + w2)], atol=1e-6)
    assert res.diagnostics.qp_count == 1


def test_the_counters_are_per_call():
    # the same QP three times on one solver: each call reports its own QP and iterations, not the running sums
    eq = Level.equality([[1.0]], [3.0], "E")
    s = WeightedSolver(1, ([-1.0], [1.0]))
    first, *later = (s.solve([eq], [1.0]).diagnostics for _ in range(3))
    assert first.qp_count == 1 and first.total_iterations >= 1
    for d in later:
        assert d.qp_count == 1
        assert 1 <= d.total_iterations <= first.total_iterations     # warm-started from the answer
