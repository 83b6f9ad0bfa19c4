"""CWBC (Algorithms 2 and 3): endpoints, continuity; the TransitionStack scheduler."""

from __future__ import annotations

import numpy as np
import pytest
from _reference_cascade import random_stack
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uvms_wbc.solvers import (
    ContinuousSolver,
    DirectStack,
    IterationLimitError,
    Level,
    StackError,
    TransitionStack,
    UnknownLevelError,
    solve_hierarchy,
    solve_insert,
    solve_remove,
    solve_swap,
)

KINDS = ("eq", "ineq", "upper", "mixed")


@st.composite
def transition_cases(draw, max_n=30, max_levels=6):
    """(n, levels, new_level, insert index, swap index, bounds), at least two levels."""
    n = draw(st.integers(3, max_n))
    k = draw(st.integers(2, max_levels))
    kinds = draw(st.lists(st.sampled_from(KINDS), min_size=k + 1, max_size=k + 1))
    duplicate = draw(st.lists(st.booleans(), min_size=k + 1, max_size=k + 1))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    stack = random_stack(rng, n, kinds, duplicate=duplicate)
    levels, new = stack[:k], stack[k].renamed("P")
    index = draw(st.integers(0, k))
    i = draw(st.integers(0, k - 2))
    bounds = None
    if draw(st.booleans()):
        half = rng.uniform(1.0, 3.0, n)
        bounds = (-half, half)
    return n, levels, new, index, i, bounds


def assert_same_zeta(a: np.ndarray, b: np.ndarray) -> None:
    # 1e-4: on degenerate random stacks the 1e-8 feasibility tolerance of the levels above can move
    # a lower level's answer by ~1e-4 (seen once in ~1000 cases); a wrong endpoint is off by O(1)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-4 * (1.0 + np.linalg.norm(b)))


# ---------------------------------------------------------------------- endpoints
@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(case=transition_cases())
def test_endpoints_equal_the_old_and_new_stacks(case):
    n, levels, new, index, i, bounds = case
    inserted = [*levels[:index], new, *levels[index:]]
    swapped = list(levels)
    swapped[i], swapped[i + 1] = swapped[i + 1], swapped[i]
    z_old = solve_hierarchy(levels, n, bounds)
    z_ins = solve_hierarchy(inserted, n, bounds)
    z_swap = solve_hierarchy(swapped, n, bounds)
    assert_same_zeta(solve_insert(levels, index, new, 0.0, n, bounds), z_old)
    assert_same_zeta(solve_insert(levels, index, new, 1.0, n, bounds), z_ins)
    assert_same_zeta(solve_remove(inserted, index, 0.0, n, bounds), z_ins)
    assert_same_zeta(solve_remove(inserted, index, 1.0, n, bounds), z_old)
    assert_same_zeta(solve_swap(levels, i, 0.0, n, bounds), z_old)
    assert_same_zeta(solve_swap(levels, i, 1.0, n, bounds), z_swap)


# ---------------------------------------------------------------------- continuity
def _path(f) -> tuple[np.ndarray, np.ndarray]:
    zs = np.array([f(a) for a in np.linspace(0.0, 1.0, 101)])
    return zs, np.linalg.norm(np.diff(zs, axis=0), axis=1)


@settings(max_examples=12, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(case=transition_cases(max_n=12, max_levels=4))
def test_no_step_of_a_transition_hides_a_jump(case):
    n, levels, new, index, i, bounds = case
    s = ContinuousSolver(n, bounds)
    inserted = [*levels[:index], new, *levels[index:]]
    for f in (
        lambda a: s.insert(levels, index, new, a).zeta,
        lambda a: s.remove(inserted, index, a).zeta,
        lambda a: s.swap(levels, i, a).zeta,
    ):
        zs, steps = _path(f)
        # refine the largest step 16-fold: on a continuous (Lipschitz) path its sub-steps shrink with the
        # step, a jump stays whole in one of them (1e-4 of slack: ProxSuite's accuracy on active rows is
        # about 1e-6 to 1e-5)
        k = int(np.argmax(steps))
        fine = np.array([f(a) for a in np.linspace(k / 100.0, (k + 1) / 100.0, 17)])
        sub = np.linalg.norm(np.diff(fine, axis=0), axis=1)
        assert sub.max() <= 0.5 * steps[k] + 1e-4 * (1.0 + np.abs(zs).max())


def _conflict() -> tuple[Level, Level, Level]:
    a = Level.equality([[1.0, 0.0, 0.0]], [1.0], "A")  # x0 = 1
    b = Level.equality([[1.0, 1.0, 0.0]], [0.0], "B")  # x0 + x1 = 0, i.e. x1 = -1 under A
    p = Level.equality([[0.0, 1.0, 0.0]], [1.0], "P")  # x1 = 1: conflicts with B
    return a, b, p


def test_an_insertion_moves_smoothly_where_a_direct_switch_jumps():
    a, b, p = _conflict()
    old, new = solve_hierarchy([a, b]), solve_hierarchy([a, p, b])
    jump = np.linalg.norm(new - old)
    assert jump == pytest.approx(2.0, abs=1e-9)  # the direct switch
    s = ContinuousSolver(3)
    zs, steps = _path(lambda al: s.insert([a, b], 1, p, al).zeta)
    np.testing.assert_allclose(zs[:, 1], np.linspace(-1.0, 1.0, 101), atol=1e-9)  # Algorithm 2: x1 = 2 alpha - 1
    assert steps.max() <= 1.01 * jump * 0.01


def test_a_swap_of_conflicting_levels_moves_smoothly():
    a = Level.equality([[1.0, 0.0]], [1.0], "A")
    b = Level.equality([[1.0, 0.0]], [-1.0], "B")
    s = ContinuousSolver(2)
    zs, steps = _path(lambda al: s.swap([a, b], 0, al).zeta)
    alpha = np.linspace(0.0, 1.0, 101)
    # Algorithm 3 by hand: J_A zeta_ji = -alpha, so L_ci asks x0 = (1 - alpha) - alpha^2
    np.testing.assert_allclose(zs[:, 0], 1.0 - alpha - alpha**2, atol=1e-9)
    assert zs[0, 0] == pytest.approx(1.0) and zs[-1, 0] == pytest.approx(-1.0)
    assert steps.max() <= 3.0 * 0.01 + 1e-9  # |d x0 / d alpha| <= 3, against a jump of 2


def test_an_infinite_bound_opens_gradually():
    free = Level.equality([[1.0, 0.0]], [2.0], "low")  # pulls x0 to 2
    cap = Level([[1.0, 0.0]], [-np.inf], [0.5], "cap")  # x0 <= 0.5, inserted on top
    s = ContinuousSolver(2)
    zs, steps = _path(lambda al: s.insert([free], 0, cap, al).zeta)
    assert zs[0, 0] == pytest.approx(2.0) and zs[-1, 0] == pytest.approx(0.5)
    assert steps.max() < 0.05  # a half-space appearing at once would jump by 1.5


def test_transition_arguments_are_checked():
    a, b, p = _conflict()
    s = ContinuousSolver(3)
    with pytest.raises(ValueError):
        s.insert([a, b], 1, p, 1.5)
    with pytest.raises(StackError):
        s.insert([a, b], 3, p, 0.5)
    with pytest.raises(StackError):
        s.swap([a, b], 1, 0.5)
    with pytest.raises(StackError):
        s.remove([a, b], 2, 0.5)
    d = s.swap([a, b, p], 0, 0.3).diagnostics
    assert d.phase == "swap" and d.alpha == pytest.approx(0.3) and d.names == ("A", "B", "P")


# ---------------------------------------------------------------------- the scheduler
def _levels() -> dict[str, Level]:
    a, b, p = _conflict()
    c = Level.equality([[0.0, 0.0, 1.0]], [0.5], "C")
    return {"A": a, "B": b, "P": p, "C": c}


def test_requests_run_one_at_a_time_in_order():
    lv = _levels()
    stack = TransitionStack(["A", "B"], n=3, activation="linear")
    stack.add("P", index=1, duration=1.0, t=0.0)
    stack.remove("B", duration=0.5, t=0.0)
    assert stack.pending == 2 and stack.final_names == ("A", "P")
    r = stack.step(0.0, lv)
    assert stack.in_transition and stack.alpha == 0.0 and r.diagnostics.phase == "insert"
    np.testing.assert_allclose(r.zeta, solve_hierarchy([lv["A"], lv["B"]]), atol=1e-9)  # alpha = 0: old stack
    stack.step(0.5, lv)
    assert stack.alpha == pytest.approx(0.5) and stack.active_names == ("A", "B")
    r = stack.step(1.0, lv)
    assert stack.alpha == 1.0 and not stack.in_transition and stack.active_names == ("A", "P", "B")
    np.testing.assert_allclose(r.zeta, solve_hierarchy([lv["A"], lv["P"], lv["B"]]), atol=1e-9)
    assert stack.pending == 1  # the removal waits for the insertion
    r = stack.step(1.1, lv)  # starts now: t0 = 1.1
    assert r.diagnostics.phase == "remove" and stack.alpha == 0.0
    stack.step(1.35, lv)
    assert stack.alpha == pytest.approx(0.5)
    r = stack.step(1.6, lv)
    assert stack.active_names == ("A", "P") and not stack.in_transition and stack.pending == 0
    np.testing.assert_allclose(r.zeta, solve_hierarchy([lv["A"], lv["P"]]), atol=1e-9)
    assert stack.step(1.7, lv).diagnostics.phase == "steady" and stack.alpha is None


def test_a_request_waits_for_its_time():
    lv = _levels()
    stack = TransitionStack(["A", "B"], n=3)
    stack.add("P", index=1, duration=1.0, t=2.0)
    for t in (0.0, 1.0, 1.99):
        assert stack.step(t, lv).diagnostics.phase == "steady" and not stack.in_transition
    stack.step(2.0, lv)
    assert stack.in_transition and stack.alpha == 0.0


def test_direct_mode_switches_in_one_step():
    lv = _levels()
    stack = DirectStack(["A", "B"], n=3)
    before = stack.step(0.0, lv).zeta
    stack.add("P", index=1, duration=1.0)
    r = stack.step(0.01, lv)
    assert r.diagnostics.phase == "direct" and stack.active_names == ("A", "P", "B")
    np.testing.assert_allclose(r.zeta, solve_hierarchy([lv["A"], lv["P"], lv["B"]]), atol=1e-9)
    assert np.linalg.norm(r.zeta - before) == pytest.approx(2.0, abs=1e-9)  # the jump
    assert stack.step(0.02, lv).diagnostics.phase == "steady"


def test_a_smooth_insertion_in_time_has_no_jump_while_direct_switching_has_one():
    lv = _levels()
    times = np.arange(0.0, 1.5, 0.01)
    runs = {}
    for direct in (False, True):
        stack = DirectStack(["A", "B"], n=3) if direct else TransitionStack(["A", "B"], n=3, activation="cosine")
        stack.add("P", index=1, duration=1.0, t=0.2)
        runs[direct] = np.array([stack.step(t, lv).zeta for t in times])
    smooth = np.linalg.norm(np.diff(runs[False], axis=0), axis=1).max()
    jump = np.linalg.norm(np.diff(runs[True], axis=0), axis=1).max()
    assert jump == pytest.approx(2.0, abs=1e-9)
    assert smooth < 0.05 * jump  # cosine ramp over 100 steps: at most pi/2 * 2 / 100
    np.testing.assert_allclose(runs[False][-1], runs[True][-1], atol=1e-9)  # same end point


def test_a_non_adjacent_swap_ends_at_the_final_orders_solution():
    lv = _levels()
    stack = TransitionStack(["A", "B", "C", "P"], n=3, activation="smoothstep")
    stack.swap("A", "P", duration=1.0, t=0.0)
    assert stack.final_names == ("P", "B", "C", "A")
    t, phases = 0.0, set()
    result = stack.step(t, lv)
    while stack.in_transition or stack.pending:
        t += 0.01
        result = stack.step(t, lv)
        phases.add(result.diagnostics.phase)
        assert t < 2.0
    assert phases <= {"swap", "steady"}
    assert stack.active_names == ("P", "B", "C", "A")
    assert t == pytest.approx(1.0 + 4 * 0.01, abs=1e-9)  # five adjacent swaps of 0.2 s, one step apart
    np.testing.assert_allclose(result.zeta, solve_hierarchy([lv[k] for k in ("P", "B", "C", "A")]), atol=1e-9)


def test_unknown_names_and_bad_requests_are_refused():
    lv = _levels()
    stack = TransitionStack(["A", "B"], n=3)
    with pytest.raises(UnknownLevelError, match="Z"):
        stack.remove("Z", 1.0)
    with pytest.raises(UnknownLevelError):
        stack.swap("A", "Z", 1.0)
    with pytest.raises(StackError):
        stack.add("A", 0, 1.0)  # already there
    with pytest.raises(StackError):
        stack.add("P", 5, 1.0)
    with pytest.raises(ValueError):
        stack.add("P", 0, -1.0)
    with pytest.raises(StackError):
        TransitionStack(["A", "A"], n=3)
    with pytest.raises(UnknownLevelError, match="B"):
        stack.step(0.0, {"A": lv["A"]})
    stack.add("P", 1, 1.0)
    with pytest.raises(UnknownLevelError, match="P"):  # the entering level is needed too
        stack.step(0.0, {"A": lv["A"], "B": lv["B"]})


def test_levels_are_named_by_their_keys():
    lv = _levels()
    stack = TransitionStack(["first", "second"], n=3)
    r = stack.step(0.0, {"first": lv["A"], "second": lv["B"]})
    assert r.diagnostics.names == ("first", "second")


def test_a_failed_solve_holds_the_previous_zeta_when_asked():
    eq = Level.equality([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [1.0, 2.0], "E")
    tight = Level([[1.0, 1.0, 1.0]], [-0.1], [0.1], "T")  # active: needs a QP (with the active set off)
    opts = {"max_iter": 1, "accept_tol": 0.0, "active_set": False}
    hold = TransitionStack(["T", "E"], n=3, on_failure="hold", **opts)
    loose = Level([[1.0, 1.0, 1.0]], [-10.0], [10.0], "T")  # inactive: closed form, no QP
    first = hold.step(0.0, {"T": loose, "E": eq})
    assert not first.diagnostics.fallback
    held = hold.step(0.01, {"T": tight, "E": eq})
    assert held.diagnostics.fallback and "ProxSuite" in held.diagnostics.message
    np.testing.assert_array_equal(held.zeta, first.zeta)
    strict = TransitionStack(["T", "E"], n=3, **opts)
    with pytest.raises(IterationLimitError):
        strict.step(0.0, {"T": tight, "E": eq})
