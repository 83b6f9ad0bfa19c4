"""The wrapper of the compiled cascade: what ``advance`` does with entries that are not levels of n columns
(a named error, not a crash of the interpreter), the variable bounds' checks, and what ``solve`` reports
(the infeasible top level, the solve time, the level a failed QP names), on stacks solved by hand."""

import time
import warnings

import numpy as np
import pytest

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers import HierarchicalSolver, Level
from uvms_wbc.solvers.exceptions import BoundsOrderError, InfeasibleStackWarning, IterationLimitError, StackError
from uvms_wbc.solvers.hierarchical import check_bounds

GOOD = Level.equality([[1.0, 0.0]], [1.0], "x")


@pytest.mark.parametrize("levels, error, named", [
    ("main", StackError, "entry 0 is a str"),
    ([GOOD, 3], StackError, "entry 1 is a int"),
    ([Level.equality([[1.0, 0.0, 0.0]], [1.0], "wide")], ShapeError, "'wide'"),
])
def test_advance_names_an_entry_that_is_not_a_level_of_n_columns(levels, error, named):
    s = HierarchicalSolver(2)
    with pytest.raises(error, match=named):
        s.advance(s.begin(), levels, "main", minimum_norm=True)
    # and the solver still works afterwards
    np.testing.assert_allclose(s.advance(s.begin(), [GOOD], "main", minimum_norm=True).z, [1.0, 0.0], atol=1e-9)


class _LevelLookalike:
    """J, lower, upper of the right shapes and dtype, but not a Level (none of its checks ran)."""

    def __init__(self) -> None:
        self.J = np.array([[1.0, 0.0]])
        self.lower = self.upper = np.array([1.0])
        self.name = "lookalike"


@pytest.mark.parametrize("levels, named", [([_LevelLookalike()], "entry 0 is a _LevelLookalike"),
                                           ([GOOD, _LevelLookalike()], "entry 1 is a _LevelLookalike"),
                                           ("main", "entry 0 is a str")])
def test_solve_refuses_an_entry_that_only_looks_like_a_level(levels, named):
    # the compiled core checks the entries' class (solve has no Python loop over them): a duck-typed entry with
    # readable arrays must not be solved
    s = HierarchicalSolver(2)
    with pytest.raises(StackError, match=named):
        s.solve(levels)
    np.testing.assert_allclose(s.solve([GOOD]).zeta, [1.0, 0.0], atol=1e-9)


class _LevelSubclass(Level):
    pass


def test_a_subclass_of_level_is_a_level():
    lev = _LevelSubclass(GOOD.J, GOOD.lower, GOOD.upper, "sub")
    np.testing.assert_allclose(HierarchicalSolver(2).solve([lev]).zeta, [1.0, 0.0], atol=1e-9)


# --------------------------------------------------------------------------- the variable bounds


@pytest.mark.parametrize("bounds, named", [(([0.0, 0.0, 0.0], [1.0, 1.0]), "bounds lower"),
                                           (([0.0, 0.0], [1.0, 1.0, 1.0]), "bounds upper")])
def test_bounds_of_the_wrong_size_are_named(bounds, named):
    with pytest.raises(ShapeError, match=named):
        HierarchicalSolver(2, bounds)


@pytest.mark.parametrize("lower, upper, bad", [([0.0, 0.0, np.inf], [1.0, 1.0, np.inf], 2),
                                               ([0.0, -np.inf, 0.0], [1.0, -np.inf, 1.0], 1),
                                               ([0.0, 0.0, 2.0], [1.0, 1.0, 1.0], 2)])
def test_an_empty_or_unsatisfiable_bound_is_refused_naming_its_variable(lower, upper, bad):
    with pytest.raises(BoundsOrderError, match=f"variable {bad} "):
        check_bounds((lower, upper), 3)


def test_equal_bounds_fix_a_variable_and_infinite_bounds_are_none():
    assert check_bounds(([-np.inf, -np.inf], [np.inf, np.inf]), 2) is None
    assert HierarchicalSolver(2, ([-np.inf, -np.inf], [np.inf, np.inf])).bound_rows is None
    # z_0 fixed at 0.5 by its bounds; the level asks z_0 + z_1 = 2: z_1 takes the rest (hand-solved)
    s = HierarchicalSolver(2, ([0.5, -np.inf], [0.5, np.inf]))
    z = s.solve([Level.equality([[1.0, 1.0]], [2.0], "sum")]).zeta
    np.testing.assert_allclose(z, [0.5, 1.5], atol=1e-8)


# --------------------------------------------------------------------------- what solve reports


def _infeasible_top(residual: float) -> tuple[HierarchicalSolver, list[Level]]:
    """z = 1 + residual against |z| <= 1: the answer is 1, the top level's residual ``residual``."""
    return HierarchicalSolver(1, ([-1.0], [1.0])), [Level.equality([[1.0]], [1.0 + residual], "top")]


@pytest.mark.parametrize("residual", [0.5, 1e-3])
def test_a_top_level_the_bounds_forbid_is_flagged_and_warned_once(residual):
    s, levels = _infeasible_top(residual)
    with pytest.warns(InfeasibleStackWarning, match="'top'") as record:
        d = s.solve(levels).diagnostics
        s.solve(levels)                                   # warned once per solver
    assert len(record) == 1
    assert d.infeasible == ("top",)
    np.testing.assert_allclose(d._zeta, [1.0], atol=1e-8)


@pytest.mark.parametrize("damping", [1e-3, 0.5, 2.0])
def test_a_damped_solve_is_not_flagged(damping):
    s = HierarchicalSolver(1, ([-1.0], [1.0]), damping=damping)
    with warnings.catch_warnings():
        warnings.simplefilter("error", InfeasibleStackWarning)
        d = s.solve([Level.equality([[1.0]], [3.0], "top")]).diagnostics
    assert not d.infeasible


def test_a_feasible_top_level_is_not_flagged():
    s = HierarchicalSolver(1, ([-1.0], [1.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", InfeasibleStackWarning)
        d = s.solve([Level.equality([[1.0]], [1.0], "top")]).diagnostics
    assert not d.infeasible


def test_the_solve_time_is_within_the_call():
    s = HierarchicalSolver(2)
    t0 = time.perf_counter()
    d = s.solve([GOOD]).diagnostics
    elapsed = time.perf_counter() - t0
    assert 0.0 <= d.solve_time <= elapsed


# --------------------------------------------------------------------------- a failed level QP


def _hard_level(name: str, shift: float = 0.0) -> Level:
    """Four inequality rows on three variables, which zeta = 0 violates when shifted."""
    rng = np.random.default_rng(0)
    return Level(rng.normal(size=(4, 3)), rng.normal(size=4) - 0.1 + shift, rng.normal(size=4) + 0.6 + shift, name)


def test_a_failed_qp_names_its_level_below_a_solved_prefix():
    """One ProxSuite iteration cannot solve the inequality level; the error names it by its place in the
    whole stack (below the equality level solved in closed form before it)."""
    qp_only = HierarchicalSolver(3, max_iter=1, accept_tol=0.0, closed_form=False)
    with pytest.raises(IterationLimitError) as first:
        qp_only.advance(qp_only.begin(), [_hard_level("alone", 2.0)], "main", minimum_norm=True)
    assert (first.value.level_index, first.value.level_name) == (0, "alone")
    s = HierarchicalSolver(3, max_iter=1, accept_tol=0.0, active_set=False)  # B to ProxSuite, not the active set
    st = s.advance(s.begin(), [Level.equality([[1.0, 0.0, 0.0]], [1.0], "A")])
    with pytest.raises(IterationLimitError) as below:
        s.advance(st, [_hard_level("B"), Level.equality(np.eye(3), [1.0, 2.0, 3.0], "C")], "side")
    err = below.value
    assert (err.level_index, err.level_name, err.branch) == (1, "B", "side")
    assert err.iterations >= 1 and "'B'" in str(err)
