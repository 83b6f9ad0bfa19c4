"""The three stack solvers share one protocol: the same requests, the same stepping, the same result type;
chosen by name from the registry."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc.solvers import (
    STACK_SOLVERS,
    DirectStack,
    Level,
    SolveResult,
    TransitionStack,
    WeightedStack,
    make_stack_solver,
)
from uvms_wbc.solvers.exceptions import SolverOptionError, StackError

LEVELS = {name: Level.equality(np.eye(3)[[i]], np.array([float(i + 1)]), name) for i, name in enumerate("ABC")}
WEIGHTS = {"A": 1.0, "B": 1.0, "C": 1.0}


@pytest.mark.parametrize("kind", sorted(STACK_SOLVERS))
def test_every_solver_takes_the_same_requests_and_ends_with_the_same_stack(kind):
    stack = make_stack_solver(kind, ["A", "B"], n=3, weights=WEIGHTS, activation="linear")
    assert isinstance(stack, STACK_SOLVERS[kind])
    stack.add("C", 1, duration=0.2, t=0.1)
    stack.swap("A", "B", duration=0.2, t=0.1)
    assert stack.final_names == ("B", "C", "A") and stack.active_names == ("A", "B")
    results = [stack.step(t, LEVELS) for t in np.arange(0.0, 1.0, 0.05)]
    assert all(isinstance(r, SolveResult) for r in results)
    assert stack.active_names == ("B", "C", "A") and stack.pending == 0 and not stack.in_transition
    # three independent unit rows: every solver meets them all at the end (OWBC up to its 1e-6 regularisation)
    np.testing.assert_allclose(results[-1].zeta, [1.0, 2.0, 3.0], rtol=2e-6, atol=1e-9)
    with pytest.raises(StackError, match="already in the stack"):
        stack.add("C", 0, duration=0.1)


def test_the_kinds_are_the_three_controllers_and_an_unknown_one_is_named():
    assert STACK_SOLVERS == {"owbc": WeightedStack, "hwbc": DirectStack, "cwbc": TransitionStack}
    with pytest.raises(SolverOptionError, match=r"unknown stack solver 'xwbc' .*owbc, hwbc, cwbc"):
        make_stack_solver("xwbc", ["A"], n=3)


def test_only_the_continuous_solver_blends_and_the_direct_one_says_it_switched():
    seen = {}
    for kind in ("hwbc", "cwbc"):
        stack = make_stack_solver(kind, ["A", "B"], n=3, activation="linear")
        stack.add("C", 0, duration=0.5, t=0.0)
        d = stack.step(0.0, LEVELS).diagnostics
        seen[kind] = (d.phase, d.alpha, d.transition)
    assert seen["hwbc"] == ("direct", 1.0, "add C")
    assert seen["cwbc"][:2] == ("insert", 0.0) and "'C'" in seen["cwbc"][2]


def test_the_weighted_solver_needs_a_weight_for_every_level_it_may_hold():
    with pytest.raises(Exception, match="missing \\['B'\\]"):
        WeightedStack(["A", "B"], n=3, weights={"A": 1.0})
    stack = WeightedStack(["A"], n=3, weights={"A": 1.0})
    with pytest.raises(Exception, match="missing \\['C'\\]"):
        stack.add("C", 0, duration=0.0)


def test_diagnostics_are_an_immutable_value_with_the_infeasible_level_set_when_made():
    from uvms_wbc.solvers import HierarchicalSolver

    bounds = (np.full(3, -1.0), np.full(3, 1.0))
    far = Level.equality(np.eye(3)[[0]], np.array([5.0]), "far")       # zeta_0 = 5 against |zeta_0| <= 1
    with pytest.warns(Warning, match="cannot be met within the bounds"):
        d = HierarchicalSolver(3, bounds).solve([far]).diagnostics
    assert d.infeasible == ("far",)
    for name, value in (("phase", "direct"), ("infeasible", ()), ("alpha", 1.0)):
        with pytest.raises(AttributeError, match="immutable"):
            setattr(d, name, value)
    copy = d.replaced(alpha=1.0, phase="direct", transition="add far")
    assert (copy.phase, copy.alpha, copy.infeasible, d.phase) == ("direct", 1.0, ("far",), "steady")


def test_diagnostics_replaced_keep_every_field_but_the_stack_changes_and_default_to_nothing_done():
    from uvms_wbc.solvers import Diagnostics

    levels = [LEVELS["A"], LEVELS["B"]]
    zeta = np.array([1.0, 2.0, 0.0])
    d = Diagnostics(levels, zeta, ["direct", "qp"], ["solved", "inaccurate"], [0, 7], solve_time=2e-5,
                    total_iterations=7, qp_count=1, fallback=True, message="held", infeasible=("A",))
    reports = d.levels                                        # computed once, then shared by the copy
    out = d.replaced(alpha=0.25, phase="insert", transition="insert C at 1")
    assert (out.alpha, out.phase, out.transition) == (0.25, "insert", "insert C at 1")
    assert (out.solve_time, out.total_iterations, out.qp_count, out.fallback, out.message, out.infeasible) == (
        2e-5, 7, 1, True, "held", ("A",))
    assert out.names == ("A", "B") and out.statuses == ("solved", "inaccurate") and out.levels is reports
    np.testing.assert_array_equal(out.residual_norms, [0.0, 0.0])
    assert [r.iterations for r in out.levels] == [0, 7] and [r.method for r in out.levels] == ["direct", "qp"]
    assert d.phase == "steady" and d.alpha is None                       # the original is unchanged
    bare = Diagnostics(levels, zeta, [], [], [])
    assert (bare.solve_time, bare.total_iterations, bare.qp_count, bare.fallback, bare.message) == (
        0.0, 0, 0, False, "")
    assert bare.as_dict()["levels"][1] == {"name": "B", "rows": 1, "residual_norm": 0.0, "method": "",
                                           "status": "", "iterations": 0}
    assert repr(out) == ("Diagnostics(phase='insert', alpha=0.250, qp_count=1, iterations=7, time=20.0 us, "
                         "fallback=True, infeasible=('A',))")
    assert "alpha=None" in repr(bare)
    with pytest.raises(AttributeError, match="immutable"):
        d.alpha = 0.5


def test_solver_options_from_keywords_refuse_an_unknown_name_and_take_the_iteration_limit_itself():
    from uvms_wbc.solvers.options import MAX_ITER_LIMIT, SolverOptions

    with pytest.raises(SolverOptionError, match=r"unknown solver option\(s\) \['dampin'\].*damping"):
        SolverOptions.from_keywords({"dampin": 0.1})
    assert SolverOptions.from_keywords({"max_iter": MAX_ITER_LIMIT}).max_iter == MAX_ITER_LIMIT
    with pytest.raises(SolverOptionError, match="max_iter"):
        SolverOptions(max_iter=MAX_ITER_LIMIT + 1)
    assert SolverOptions.from_keywords({}) == SolverOptions()
