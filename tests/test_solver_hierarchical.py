"""HWBC: strict priority against independent references, bounds, damping, warm starts, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _reference_cascade import nullspace_cascade, qp_cascade, random_stack
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from uvms_wbc.exceptions import NonFiniteError, ShapeError
from uvms_wbc.solvers import (
    BoundsOrderError,
    HierarchicalSolver,
    IterationLimitError,
    Level,
    SolverError,
    StackError,
    solve_hierarchy,
)

SETTINGS = settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def stacks(draw, kinds=("eq", "ineq", "upper", "mixed"), max_n=30, max_levels=8, with_bounds=True):
    """(n, levels, bounds): 3 <= n <= 30 variables, 1 to 8 levels, some rows repeated across levels."""
    n = draw(st.integers(3, max_n))
    k = draw(st.integers(1, max_levels))
    level_kinds = draw(st.lists(st.sampled_from(kinds), min_size=k, max_size=k))
    duplicate = draw(st.lists(st.booleans(), min_size=k, max_size=k))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    levels = random_stack(rng, n, level_kinds, duplicate=duplicate)
    bounds = None
    if with_bounds and draw(st.booleans()):
        half = rng.uniform(1.0, 3.0, n)
        bounds = (-half, half)
    return n, levels, bounds


# ---------------------------------------------------------------------- strict priority
@SETTINGS
@given(case=stacks(kinds=("eq",), with_bounds=False))
def test_equality_stacks_match_the_nullspace_projection(case):
    n, levels, _ = case
    z_ref = nullspace_cascade(levels, n)
    r_ref = np.array([lev.residual_norm(z_ref) for lev in levels])
    exact = HierarchicalSolver(n).solve(levels)  # closed form: exact to rounding
    np.testing.assert_allclose(exact.diagnostics.residual_norms, r_ref, rtol=1e-6, atol=1e-7)
    # the minimum-norm lexicographic solution is unique, so the point itself must agree
    np.testing.assert_allclose(exact.zeta, z_ref, rtol=0, atol=1e-6 * (1.0 + np.linalg.norm(z_ref)))
    # every level through ProxSuite: exact up to its tolerance (eps_abs bounds J^T r, not r)
    qp = HierarchicalSolver(n, closed_form=False).solve(levels)
    np.testing.assert_allclose(qp.diagnostics.residual_norms, r_ref, rtol=1e-4, atol=1e-5)


@SETTINGS
@given(case=stacks())
def test_inequality_stacks_match_a_cascade_solved_by_another_qp_solver(case):
    n, levels, bounds = case
    try:
        z_ref, r_ref = qp_cascade(levels, n, bounds)  # clarabel through qpsolvers
    except AssertionError:  # the reference itself failed (degenerate case): nothing to compare
        assume(False)
    for closed_form in (True, False):
        res = HierarchicalSolver(n, bounds, closed_form=closed_form).solve(levels)
        r = res.diagnostics.residual_norms
        np.testing.assert_allclose(r, r_ref, rtol=1e-3, atol=2e-5)
        assert np.linalg.norm(res.zeta) == pytest.approx(np.linalg.norm(z_ref), rel=1e-3, abs=1e-5)
        if bounds is not None:
            assert np.all(res.zeta >= bounds[0]) and np.all(res.zeta <= bounds[1])


@SETTINGS
@given(case=stacks())
def test_no_lower_level_changes_a_higher_levels_residual(case):
    n, levels, bounds = case
    solver = HierarchicalSolver(n, bounds)
    full = solver.solve(levels).diagnostics.residual_norms
    for k in range(len(levels) - 1):
        alone = HierarchicalSolver(n, bounds).solve(levels[: k + 1]).diagnostics.residual_norms[k]
        assert full[k] == pytest.approx(alone, rel=1e-4, abs=1e-6)


@SETTINGS
@given(case=stacks())
def test_closed_form_and_pure_proxsuite_modes_agree(case):
    n, levels, bounds = case
    a = HierarchicalSolver(n, bounds, closed_form=True).solve(levels)
    b = HierarchicalSolver(n, bounds, closed_form=False).solve(levels)
    np.testing.assert_allclose(a.diagnostics.residual_norms, b.diagnostics.residual_norms, rtol=1e-4, atol=1e-6)
    assert b.diagnostics.qp_count >= 1


def test_a_conflict_is_resolved_for_the_higher_level():
    high = Level.equality([[1.0, 0.0, 0.0]], [1.0], "high")
    low = Level.equality([[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]], [0.0, -1.0], "low")
    z = solve_hierarchy([high, low])
    assert z[0] == pytest.approx(1.0, abs=1e-9)  # high exactly met
    assert z[1] == pytest.approx(-1.0, abs=1e-9)  # low's first row met in the space left
    assert z[2] == pytest.approx(0.0, abs=1e-9)  # minimum norm in the last free direction


def test_an_infeasible_top_level_is_absorbed_by_its_slack_and_lower_levels_are_solved():
    e0, e1 = np.eye(3)[0], np.eye(3)[1]
    top = Level(np.vstack((e0, e0)), [1.0, -np.inf], [np.inf, -1.0], "contradiction")  # x0 >= 1 and x0 <= -1
    mid = Level.equality(e1[None], [2.0], "mid")
    low = Level.equality(e0[None], [0.5], "low")  # cannot move x0 any more
    for closed_form in (True, False):
        res = HierarchicalSolver(3, closed_form=closed_form).solve([top, mid, low])
        r = res.diagnostics.residual_norms
        assert res.zeta[0] == pytest.approx(0.0, abs=1e-6)  # least violation of both rows
        assert r[0] == pytest.approx(np.sqrt(2.0), abs=1e-6)
        assert res.zeta[1] == pytest.approx(2.0, abs=1e-6) and r[1] == pytest.approx(0.0, abs=1e-6)
        assert r[2] == pytest.approx(0.5, abs=1e-6)


def test_bounds_are_hard_and_above_every_level():
    bounds = (-np.ones(3), np.ones(3))
    levels = [Level.equality([[1.0, 0.0, 0.0]], [5.0], "far"), Level.equality([[1.0, 1.0, 0.0]], [1.5], "sum")]
    for closed_form in (True, False):
        z = solve_hierarchy(levels, bounds=bounds, closed_form=closed_form)
        assert z[0] == 1.0  # exactly at the bound
        assert z[1] == pytest.approx(0.5, abs=1e-7)
        assert np.all(np.abs(z) <= 1.0)


def test_an_empty_stack_gives_the_minimum_norm_point_of_the_bounds():
    assert np.array_equal(solve_hierarchy([], n=3), np.zeros(3))
    z = solve_hierarchy([], n=2, bounds=([1.0, -2.0], [2.0, -1.0]))
    assert z.tolist() == [1.0, -1.0]


# ---------------------------------------------------------------------- damping
def test_damping_bounds_zeta_near_a_singular_jacobian():
    J = np.array([[1.0, 0.0], [1.0, 1e-7]])
    b = np.array([1.0, 1.1])
    level = Level.equality(J, b, "near-singular")
    exact = solve_hierarchy([level])
    assert np.linalg.norm(exact) > 1e5  # the exact answer blows up
    lam = 1e-4
    damped = solve_hierarchy([level], damping=lam)
    dls = np.linalg.solve(J.T @ J + lam * np.eye(2), J.T @ b)
    np.testing.assert_allclose(damped, dls, rtol=1e-8, atol=1e-10)
    assert np.linalg.norm(damped) < 10.0
    qp = solve_hierarchy([level], damping=lam, closed_form=False)
    np.testing.assert_allclose(qp, dls, rtol=1e-5, atol=1e-6)


# ---------------------------------------------------------------------- warm starts
def test_a_persistent_solver_warm_starts_and_keeps_its_workspaces():
    rng = np.random.default_rng(3)
    n = 12
    base = random_stack(rng, n, ["ineq", "eq", "mixed", "eq", "upper", "eq"])
    solver = HierarchicalSolver(n, closed_form=False)
    built = []
    for step in range(30):
        levels = [Level(lev.J + 0.01 * np.sin(0.1 * step), lev.lower, lev.upper, lev.name) for lev in base]
        warm = solver.solve(levels)
        cold = HierarchicalSolver(n, closed_form=False).solve(levels)
        np.testing.assert_allclose(warm.zeta, cold.zeta, rtol=1e-5, atol=1e-6)
        built.append(solver.workspaces_built)
    assert built[-1] == built[5]  # no re-init while the sizes stay fixed
    # a level whose row count changes forces a new workspace
    grown = [*levels[:-1], Level.equality(np.vstack((levels[-1].J, np.ones(n))), [0.0, 0.0], "grown")]
    solver.solve(grown)
    assert solver.workspaces_built > built[-1]


# ---------------------------------------------------------------------- diagnostics
def test_diagnostics_report_every_level():
    rng = np.random.default_rng(0)
    levels = random_stack(rng, 10, ["eq", "eq", "eq"])  # <= 9 rows: the minimum-norm level has work
    res = HierarchicalSolver(10).solve(levels)
    d = res.diagnostics
    assert [r.method for r in d.levels] == ["closed-form"] * 3 and d.qp_count == 0
    assert d.names == ("L0", "L1", "L2")
    np.testing.assert_allclose(d.residual_norms, [lev.residual_norm(res.zeta) for lev in levels])
    assert d.solve_time > 0.0 and d.alpha is None and d.phase == "steady" and not d.fallback
    qp = HierarchicalSolver(10, closed_form=False).solve(levels).diagnostics
    assert qp.qp_count == 4 and all(r.method == "qp" and r.status == "solved" for r in qp.levels)
    assert qp.total_iterations >= 1
    json.dumps(qp.as_dict())


def test_functional_form_solves_the_stack_with_its_bounds():
    """solve_hierarchy against the textbook cascade solved by another QP solver, with and without bounds
    (so the functional form passes its arguments on)."""
    rng = np.random.default_rng(1)
    levels = random_stack(rng, 5, ["ineq", "eq", "mixed"])
    for bounds in (None, (-0.3 * np.ones(5), 0.3 * np.ones(5))):
        z_ref, r_ref = qp_cascade(levels, 5, bounds)
        z = solve_hierarchy(levels, bounds=bounds)
        np.testing.assert_allclose([lv.residual_norm(z) for lv in levels], r_ref, rtol=1e-3, atol=2e-5)
        np.testing.assert_allclose(z, z_ref, atol=1e-4)
    assert np.abs(solve_hierarchy(levels, bounds=bounds)).max() <= 0.3 + 1e-9


# ---------------------------------------------------------------------- errors
def test_an_iteration_limit_is_reported_with_the_level():
    rng = np.random.default_rng(2)
    levels = random_stack(rng, 6, ["ineq", "eq", "eq"], width=0.05)
    solver = HierarchicalSolver(6, closed_form=False, max_iter=1, accept_tol=0.0)
    with pytest.raises(IterationLimitError) as info:
        solver.solve(levels)
    err = info.value
    assert isinstance(err, SolverError)
    assert err.status == "PROXQP_MAX_ITER_REACHED" and err.iterations >= 1
    assert err.level_name in {"L0", "L1", "L2", "<minimum norm>"}
    assert err.level_name in str(err)


def test_bad_stacks_and_bounds_give_clear_errors():
    lev3 = Level.equality(np.eye(3), np.zeros(3), "three")
    lev4 = Level.equality(np.eye(4), np.zeros(4), "four")
    with pytest.raises(ShapeError, match="four"):
        solve_hierarchy([lev3, lev4])
    with pytest.raises(StackError):
        solve_hierarchy([lev3, "not a level"])  # type: ignore[list-item]
    with pytest.raises(StackError):
        solve_hierarchy([])
    with pytest.raises(ShapeError):
        HierarchicalSolver(0)
    with pytest.raises(ShapeError):
        HierarchicalSolver(3, bounds=(np.zeros(2), np.ones(2)))
    with pytest.raises(BoundsOrderError):
        HierarchicalSolver(3, bounds=(np.ones(3), np.zeros(3)))
    with pytest.raises(NonFiniteError):
        HierarchicalSolver(3, bounds=(np.array([0.0, np.nan, 0.0]), np.ones(3)))
    with pytest.raises(ValueError):
        HierarchicalSolver(3, damping=-1.0)
