"""The solvers' argument contract: bad weights, n, alpha, indices, names and level mappings raise a named error
of the package (never a bare ValueError / TypeError / AttributeError / OverflowError, never a wrong answer);
valid inputs keep their answers."""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Mapping

import numpy as np
import pytest

from uvms_wbc.exceptions import DTypeError, NonFiniteError, ParameterError, ShapeError
from uvms_wbc.solvers import (
    DirectStack,
    Level,
    TransitionStack,
    WeightedSolver,
    WeightedStack,
    solve_hierarchy,
    solve_weighted,
)
from uvms_wbc.solvers.exceptions import SolverOptionError, StackError
from uvms_wbc.solvers.transitions import ContinuousSolver, solve_insert, solve_remove, solve_swap


def _stack() -> list[Level]:
    return [Level.equality(np.eye(1, 2), 1.0, "a"), Level.equality(np.eye(1, 2, 1), 2.0, "b")]


# ---------------------------------------------------------------------- solve_weighted / WeightedSolver.solve
def test_a_generator_of_levels_or_of_weights_gives_the_answer_of_the_lists():
    levels, weights = _stack(), [1.0, 3.0]
    ref = solve_weighted(levels, weights)
    np.testing.assert_array_equal(solve_weighted((lev for lev in levels), weights), ref)
    np.testing.assert_array_equal(solve_weighted(levels, (w for w in weights)), ref)
    np.testing.assert_array_equal(WeightedSolver(2).solve((lev for lev in levels), iter(weights)).zeta, ref)
    np.testing.assert_array_equal(solve_weighted(levels, np.array(weights)), ref)


def test_the_weighted_solve_of_a_small_stack_is_its_closed_form():
    rng = np.random.default_rng(3)
    levels = [Level.equality(rng.normal(size=(2, 4)), rng.normal(size=2), f"l{k}") for k in range(3)]
    weights = [2.0, np.array([0.5, 4.0]), 7]  # a float, a vector per row, an int
    w_rows = [np.full(2, 2.0), np.array([0.5, 4.0]), np.full(2, 7.0)]
    reg = 1e-6
    H = reg * np.eye(4) + sum(lev.J.T @ (w[:, None] * lev.J) for lev, w in zip(levels, w_rows, strict=True))
    g = sum(lev.J.T @ (w * lev.lower) for lev, w in zip(levels, w_rows, strict=True))
    np.testing.assert_allclose(solve_weighted(levels, weights, regularization=reg), np.linalg.solve(H, g),
                               rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(
    ("weight", "error"),
    [
        ("a", DTypeError),
        (None, DTypeError),
        (1 + 1j, DTypeError),
        ([1 + 1j], DTypeError),
        (10**400, NonFiniteError),
        ([10**400], NonFiniteError),
        (float("nan"), NonFiniteError),
        (float("inf"), NonFiniteError),
        (True, ParameterError),
        ([1.0, 2.0], ShapeError),
        (0.0, SolverOptionError),
        (-1, SolverOptionError),
        ([-1.0], SolverOptionError),
    ],
)
def test_a_bad_weight_raises_a_named_error_naming_its_level(weight, error):
    with pytest.raises(error, match=r"weights\[1\] \(level 'b'\)"):
        solve_weighted(_stack(), [1.0, weight])
    with pytest.raises(error, match=r"WeightedSolver.solve: weights\[1\]"):
        WeightedSolver(2).solve(_stack(), [1.0, weight])


def test_weights_that_are_not_one_per_level_raise_a_named_error():
    with pytest.raises(ShapeError, match=r"weights for 2 levels"):
        solve_weighted(_stack(), [1.0])
    with pytest.raises(ParameterError, match=r"weights must be a sequence"):
        solve_weighted(_stack(), 5.0)
    with pytest.raises(DTypeError, match=r"weights is a string"):
        solve_weighted(_stack(), "ab")
    with pytest.raises(ParameterError, match=r"levels must be a sequence"):
        solve_weighted(5, [1.0])


def test_weighted_rows_that_overflow_raise_a_non_finite_error_naming_the_level():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way either
        with pytest.raises(NonFiniteError, match=r"weighted rows of level 0 \('big'\) overflow"):
            solve_weighted([Level([[1e100, 0.0]], 1.0, 1.0, "big")], [1e200])
        with pytest.raises(NonFiniteError, match=r"level 1 \('big'\) overflow"):  # on the QP's path too
            WeightedSolver(2, (np.full(2, -1.0), np.full(2, 1.0))).solve(
                [Level.equality(np.eye(1, 2), 5.0, "a"), Level([[1e100, 0.0]], 1.0, 1.0, "big")], [1.0, 1e200])
        # each level finite on its own, their sum not: the weights' scale is named
        with pytest.raises(NonFiniteError, match=r"weighted rows overflow .*scale the weights"):
            solve_weighted([Level([[1e150, 0.0]], 0.0, 0.0, "x"), Level([[1e150, 0.0]], 0.0, 0.0, "y")],
                           [1.7e8, 1.7e8])


def test_weighted_qp_path_without_overflow_still_solves():
    bounds = (np.full(2, -1.0), np.full(2, 1.0))
    z = WeightedSolver(2, bounds).solve(_stack(), [1.0, 1.0]).zeta  # b = 2 is outside the bound: the QP
    np.testing.assert_allclose(z, [1.0, 1.0], atol=1e-5)


# ---------------------------------------------------------------------- infer_n
@pytest.mark.parametrize("n", [True, False, 1.0, np.float64(1.0), "1", 0, 10**7])
def test_n_must_be_an_integer_in_range(n):
    with pytest.raises(ShapeError, match=r"solve_hierarchy: n must be an integer"):
        solve_hierarchy([Level(np.eye(1), 1, 1)], n=n)
    with pytest.raises(ShapeError, match=r"solve_weighted: n must be an integer"):
        solve_weighted([Level(np.eye(1), 1, 1)], [1.0], n=n)
    with pytest.raises(ShapeError, match=r"solve_insert: n must be an integer"):
        solve_insert([], 0, Level(np.eye(1), 1, 1), 0.5, n=n)


def test_an_integer_n_and_a_stack_entry_that_is_no_level():
    np.testing.assert_allclose(solve_hierarchy([Level(np.eye(1), 1, 1)], n=np.int64(1)), [1.0])
    with pytest.raises(ShapeError, match=r"expected n = 2"):
        solve_hierarchy([Level(np.eye(1), 1, 1)], n=2)
    with pytest.raises(StackError, match=r"solve_hierarchy: stack entry 0 is a int"):
        solve_hierarchy([5])


# ---------------------------------------------------------------------- transitions
@pytest.mark.parametrize(("alpha", "match"), [("x", "a real number"), (10**400, "too large"), (None, "a real number"),
                                              (True, "a real number"), (2, r"in \[0, 1\]"), (-0.1, r"in \[0, 1\]"),
                                              (float("nan"), "finite")])
def test_alpha_must_be_a_number_in_0_1(alpha, match):
    levels = _stack()
    with pytest.raises(SolverOptionError, match=rf"solve_insert: alpha .*{match}"):
        solve_insert(levels[:1], 1, levels[1], alpha)
    with pytest.raises(SolverOptionError, match=rf"solve_remove: alpha .*{match}"):
        solve_remove(levels, 1, alpha)
    with pytest.raises(SolverOptionError, match=rf"solve_swap: alpha .*{match}"):
        solve_swap(levels, 0, alpha)
    with pytest.raises(SolverOptionError, match=r"ContinuousSolver.swap: alpha"):
        ContinuousSolver(2).swap(levels, 0, alpha)


@pytest.mark.parametrize("index", [1.7, 0.5, 1.0, True, "x", None])
def test_transition_indices_must_be_integers(index):
    levels = _stack()
    with pytest.raises(StackError, match=r"solve_insert: insert index must be an integer"):
        solve_insert(levels[:1], index, levels[1], 0.5)
    with pytest.raises(StackError, match=r"solve_remove: remove index must be an integer"):
        solve_remove(levels, index, 0.5)
    with pytest.raises(StackError, match=r"solve_swap: swap index i must be an integer"):
        solve_swap(levels, index, 0.5)
    with pytest.raises(StackError, match=r"ContinuousSolver.remove: remove index must be an integer"):
        ContinuousSolver(2).remove(levels, index, 0.5)


def test_transition_indices_out_of_range_say_what_is_expected():
    levels = _stack()
    with pytest.raises(StackError, match=r"insert index 2 out of range .*integer in \[0, 1\]"):
        solve_insert(levels[:1], 2, levels[1], 0.5)
    with pytest.raises(StackError, match=r"remove index -1 out of range .*integer in \[0, 1\]"):
        solve_remove(levels, -1, 0.5)
    with pytest.raises(StackError, match=r"swap index i 1 out of range .*integer in \[0, 0\]"):
        solve_swap(levels, 1, 0.5)
    with pytest.raises(SolverOptionError, match=r"open_scale"):
        ContinuousSolver(2, open_scale="x")


def test_valid_transitions_keep_their_answers():
    levels = _stack()
    gen = (lev for lev in levels[:1])
    np.testing.assert_allclose(solve_insert(gen, np.int64(1), levels[1], np.float64(1.0)), [1.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(solve_insert(levels[:1], 1, levels[1], 0), [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(solve_remove(iter(levels), 1, 1), [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(solve_swap(levels, 0, 0.5), [1.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(solve_hierarchy(lev for lev in levels), [1.0, 2.0], atol=1e-12)


# ---------------------------------------------------------------------- stacks: names and level mappings
class _Levels(Mapping):
    """A mapping that is not a dict (as the controller's StepLevels)."""

    def __init__(self, levels: dict[str, Level]) -> None:
        self._d = levels

    def __getitem__(self, key: str) -> Level:
        return self._d[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)


@pytest.mark.parametrize("cls", [TransitionStack, DirectStack, WeightedStack])
@pytest.mark.parametrize("bad", [None, [], _stack(), "a", 5])
def test_step_wants_a_mapping_of_name_to_level(cls, bad):
    stack = cls(["a"], n=2, weights={"a": 1.0, "b": 1.0}) if cls is WeightedStack else cls(["a"], n=2)
    with pytest.raises(StackError, match=rf"{cls.__name__}.step: levels_by_name must be a mapping"):
        stack.step(0.0, bad)


def test_a_bad_mapping_does_not_start_a_transition():
    stack = TransitionStack(["a"], n=2)
    stack.add("b", 1, duration=1.0, t=0.0)
    with pytest.raises(StackError, match=r"levels_by_name"):
        stack.step(0.0, None)
    assert stack.pending == 1 and not stack.in_transition
    by_name = {lev.name: lev for lev in _stack()}
    out = stack.step(0.0, _Levels(by_name))
    np.testing.assert_allclose(out.zeta, [1.0, 0.0], atol=1e-9)  # alpha = 0: the old stack's answer
    np.testing.assert_allclose(stack.step(1.0, by_name).zeta, [1.0, 2.0], atol=1e-9)
    assert stack.active_names == ("a", "b")


@pytest.mark.parametrize("names", ["abc", b"ab", 5, None, [""], ["a", 5], ["a", None]])
def test_the_initial_stack_is_a_sequence_of_non_empty_names(names):
    with pytest.raises(StackError, match=r"TransitionStack: names"):
        TransitionStack(names, n=2)
    with pytest.raises(StackError, match=r"DirectStack: names"):
        DirectStack(names, n=2)


@pytest.mark.parametrize("name", [5, "", None, 1.5, ("a",)])
def test_request_names_are_non_empty_strings(name):
    stack = TransitionStack(["a", "b"], n=2)
    with pytest.raises(StackError, match=r"TransitionStack.add: name"):
        stack.add(name, 0, duration=1.0)
    with pytest.raises(StackError, match=r"TransitionStack.remove: name"):
        stack.remove(name, duration=1.0)
    with pytest.raises(StackError, match=r"TransitionStack.swap: name_b"):
        stack.swap("a", name, duration=1.0)
    assert stack.pending == 0 and stack.final_names == ("a", "b")


def test_valid_names_are_still_accepted():
    stack = TransitionStack((np.str_("a"), "b"), n=2)  # a tuple, numpy strings
    assert stack.active_names == ("a", "b") and all(type(x) is str for x in stack.active_names)
    stack = TransitionStack((x for x in ["a"]), n=2)  # a generator of names
    stack.add(np.str_("b"), np.int64(1), duration=0.0, t=0.0)
    by_name = {lev.name: lev for lev in _stack()}
    np.testing.assert_allclose(stack.step(0.0, by_name).zeta, [1.0, 2.0], atol=1e-9)
    assert stack.final_names == ("a", "b")


@pytest.mark.parametrize("mode", ["hwbc", "cwbc", "owbc"])
def test_the_whole_body_controller_still_drives_its_stack_with_names_and_tasks(mode):
    from uvms_wbc.control.whole_body import WholeBodyController

    class Fixed:
        def __init__(self, name: str, i: int, target: float) -> None:
            self.name = name
            self._level = Level.equality(np.eye(1, 3, i), target, name)

        def level(self, obs, t):
            return self._level

    tasks = {"a": Fixed("a", 0, 1.0), "b": Fixed("b", 1, 2.0)}
    weights = {"a": 1.0, "b": 1.0} if mode == "owbc" else None
    wbc = WholeBodyController(tasks, ["a"], mode, n=3, weights=weights)
    wbc.add("b", duration=0.5, t=0.0)
    for t in (0.0, 0.25, 0.5, 0.6):
        out = wbc.step(t, None)
    assert out.active == ("a", "b")
    np.testing.assert_allclose(out.zeta, [1.0, 2.0, 0.0], atol=1e-5)
    wbc.swap("a", "b", duration=0.0, t=0.7)
    wbc.remove("a", duration=0.0, t=0.8)
    for t in (0.7, 0.8, 0.9):
        out = wbc.step(t, None)
    assert out.active == ("b",)


@pytest.mark.parametrize("n", [True, False, 0, 2001, 3.0])
def test_a_weighted_solver_of_a_bad_size_is_refused(n):
    with pytest.raises(ShapeError, match="WeightedSolver: n must be an integer"):
        WeightedSolver(n)


def test_the_largest_weighted_solver_is_allowed_and_a_0d_weight_is_one_number():
    assert WeightedSolver(2000).n == 2000                    # MAX_VARIABLES itself
    lev = Level.equality(np.eye(2), [1.0, -2.0], "E")
    np.testing.assert_allclose(solve_weighted([lev], [np.array(2.0)], regularization=0.0), [1.0, -2.0], atol=1e-9)
