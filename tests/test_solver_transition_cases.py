"""CWBC transitions and their scheduler on cases solved by hand: the gradual opening of an infinite bound in a
swap, options and bounds reaching the solver, the infeasibility flag of the steady top level, the fallback's
diagnostics, middle removals, swaps below the top and the direct (HWBC) switches."""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import pytest

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers import (
    ContinuousSolver,
    DirectStack,
    IterationLimitError,
    Level,
    TransitionStack,
    UnknownLevelError,
    solve_hierarchy,
    solve_insert,
    solve_remove,
    solve_swap,
)
from uvms_wbc.solvers.exceptions import InfeasibleStackWarning, SolverOptionError

# one variable: L_i is z >= 3 (no upper bound), L_j is z = 10
LI = Level([[1.0]], [3.0], [math.inf], "i")
LJ = Level.equality([[1.0]], [10.0], "j")


def _swap_by_hand(alpha: float, open_scale: float) -> float:
    """Algorithm 3 for {L_i, L_j} by hand. zeta_ji = 10 alpha (L_j scaled, then L_i cannot move it);
    L_ci: lower 3 (1 - alpha) + 10 alpha^2, upper opened from the anchor 10 alpha by
    open_scale (1 - alpha) / alpha; zeta_ij = 10, so L_cj is z = 10, met as far as L_ci allows."""
    beta = 1.0 - alpha
    lo = beta * 3.0 + (1.0 - beta) * 10.0 * alpha
    hi = max(10.0 * alpha, lo) + open_scale * beta / (1.0 - beta)
    return min(10.0, hi)


@pytest.mark.parametrize("alpha", [0.25, 0.5, 0.8])
@pytest.mark.parametrize("open_scale", [1.0, 2.0, 0.3])
def test_a_swap_opens_the_infinite_side_by_its_formula(alpha, open_scale):
    res = ContinuousSolver(1, open_scale=open_scale).swap([LI, LJ], 0, alpha)
    z = res.zeta
    assert z[0] == pytest.approx(_swap_by_hand(alpha, open_scale), abs=1e-7)
    # L_cj asks for more than L_ci allows: the active set decides, without a QP; with it off a QP, the same answer
    assert res.diagnostics.qp_count == 0
    off = ContinuousSolver(1, open_scale=open_scale, active_set=False).swap([LI, LJ], 0, alpha)
    assert off.diagnostics.qp_count >= 1 and off.diagnostics.total_iterations >= 1
    assert off.zeta[0] == pytest.approx(z[0], abs=1e-7)
    assert solve_swap([LI, LJ], 0, alpha, open_scale=open_scale)[0] == pytest.approx(z[0], abs=1e-9)


def test_the_scheduler_opens_by_open_scale_one_by_default_and_passes_its_own():
    levels = {"i": LI, "j": LJ}
    for kwargs, scale in (({}, 1.0), ({"open_scale": 2.0}, 2.0)):
        stack = TransitionStack(["i", "j"], n=1, activation="linear", **kwargs)
        stack.swap("i", "j", duration=1.0, t=0.0)
        stack.step(0.0, levels)
        assert stack.step(0.5, levels).zeta[0] == pytest.approx(_swap_by_hand(0.5, scale), abs=1e-7)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_open_scale_must_be_positive_and_finite(bad):
    with pytest.raises(SolverOptionError, match="open_scale"):
        ContinuousSolver(1, open_scale=bad)


@pytest.mark.parametrize("alpha", [-0.5, 1.5, math.nan])
def test_alpha_outside_zero_one_is_refused(alpha):
    with pytest.raises(SolverOptionError, match="alpha"):
        ContinuousSolver(1).insert([LJ], 0, LI, alpha)


def test_the_functional_forms_pass_n_and_options_on():
    for call in (lambda **kw: solve_insert([LJ], 0, LI, 0.5, **kw), lambda **kw: solve_remove([LI, LJ], 0, 0.5, **kw),
                 lambda **kw: solve_swap([LI, LJ], 0, 0.5, **kw)):
        with pytest.raises(SolverOptionError, match="eps_abs"):
            call(eps_abs=-1.0)
        with pytest.raises(ShapeError, match="columns"):
            call(n=2)


def test_the_scheduler_passes_its_bounds_to_the_solver():
    stack = TransitionStack(["j"], n=1, bounds=([-1.0], [1.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InfeasibleStackWarning)
        assert stack.step(0.0, {"j": LJ}).zeta[0] == pytest.approx(1.0, abs=1e-7)


# ---------------------------------------------------------------------- diagnostics of a transition step
def _top_and_target():
    top = Level.equality([[1.0, 0.0]], [5.0], "top")       # |z_0| <= 1 below: no zeta meets it
    far = Level.equality([[0.0, 1.0]], [4.0], "far")
    return top, far


def test_the_steady_top_level_is_flagged_infeasible_during_a_transition_below_it():
    top, far = _top_and_target()
    solver = ContinuousSolver(2, ([-1.0, -10.0], [1.0, 10.0]))
    with pytest.warns(InfeasibleStackWarning):
        res = solver.insert([top], 1, far, 0.5)
    assert res.diagnostics.infeasible == ("top",)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InfeasibleStackWarning)
        for res in (solver.remove([top, far], 1, 0.5), solver.swap([top, far, top.renamed("t2")], 1, 0.5)):
            assert res.diagnostics.infeasible == ("top",)


def test_a_level_entering_at_the_top_is_not_flagged_while_it_blends_in():
    _, far = _top_and_target()
    rest = Level.equality([[1.0, 0.0]], [0.0], "rest")
    solver = ContinuousSolver(2, ([-1.0, -10.0], [1.0, 10.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", InfeasibleStackWarning)
        for res in (solver.insert([rest], 0, far, 0.5), solver.remove([far, rest], 0, 0.5),
                    solver.swap([far, rest], 0, 0.5)):
            assert res.diagnostics.infeasible == ()
    # the same when the level swapping down from the top is one no zeta meets: it is in transition
    top, _ = _top_and_target()
    with warnings.catch_warnings():
        warnings.simplefilter("error", InfeasibleStackWarning)
        assert ContinuousSolver(2, ([-1.0, -10.0], [1.0, 10.0])).swap([top, far], 0, 0.5).diagnostics.infeasible == ()


@pytest.mark.parametrize("kind", ["insert", "remove", "swap"])
def test_a_transition_step_reports_its_alpha_text_and_time(kind):
    solver = ContinuousSolver(1)
    t0 = time.perf_counter()
    res = {"insert": lambda: solver.insert([LJ], 0, LI, 0.3), "remove": lambda: solver.remove([LI, LJ], 0, 0.3),
           "swap": lambda: solver.swap([LI, LJ], 0, 0.3)}[kind]()
    elapsed = time.perf_counter() - t0
    d = res.diagnostics
    assert d.alpha == 0.3 and d.phase == kind
    assert "'i'" in d.transition
    assert 0.0 < d.solve_time <= elapsed
    assert d.qp_count >= 0 and d.total_iterations >= 0


# ---------------------------------------------------------------------- the scheduler
def _three():
    a = Level.equality([[1.0, 0.0, 0.0]], [1.0], "A")
    b = Level.equality([[1.0, 1.0, 0.0]], [0.0], "B")
    c = Level.equality([[0.0, 1.0, 1.0]], [2.0], "C")
    d = Level.equality([[1.0, 1.0, 1.0]], [5.0], "D")
    return {"A": a, "B": b, "C": c, "D": d}


def _run(stack, lv, t=0.0, dt=0.05, limit=5.0):
    res = stack.step(t, lv)
    while stack.in_transition or stack.pending:
        t += dt
        res = stack.step(t, lv)
        assert t < limit
    return res, t


def test_removing_a_middle_level_keeps_the_ones_below():
    lv = _three()
    stack = TransitionStack(["A", "B", "C"], n=3)
    stack.remove("B", duration=0.2)
    res, _ = _run(stack, lv)
    assert stack.active_names == ("A", "C")
    np.testing.assert_allclose(res.zeta, solve_hierarchy([lv["A"], lv["C"]]), atol=1e-9)


def test_a_swap_below_the_top_moves_only_the_two_levels():
    lv = _three()
    stack = TransitionStack(["A", "B", "C", "D"], n=3)
    stack.swap("B", "D", duration=0.3)
    t, res = 0.0, stack.step(0.0, lv)
    while stack.in_transition or stack.pending:
        before, running = stack.active_names, stack.in_transition
        pair = stack.transition.split(" ", 1)[1].split(" / ") if running else None
        t += 0.05
        res = stack.step(t, lv)
        if running and (not stack.in_transition or stack.active_names != before):  # a step of the sequence ended
            p, q = before.index(pair[0]), before.index(pair[1])
            assert abs(p - q) == 1 and stack.active_names[p] == before[q] and stack.active_names[q] == before[p]
        assert t < 2.0
    assert stack.active_names == ("A", "D", "C", "B")
    np.testing.assert_allclose(res.zeta, solve_hierarchy([lv[k] for k in ("A", "D", "C", "B")]), atol=1e-9)


def test_requests_wait_for_their_time_and_zero_durations_switch_at_once():
    lv = _three()
    for request in (lambda s: s.remove("B", 0.5, t=1.0), lambda s: s.swap("A", "C", 0.5, t=1.0)):
        stack = TransitionStack(["A", "B", "C"], n=3)
        assert stack.alpha is None
        request(stack)
        stack.step(0.0, lv)
        stack.step(0.9, lv)
        assert not stack.in_transition and stack.alpha is None
        stack.step(1.0, lv)
        assert stack.in_transition
    stack = TransitionStack(["A", "B"], n=3)
    stack.add("C", index=2, duration=0.0)                # at the bottom, at once
    res = stack.step(0.0, lv)
    assert stack.active_names == ("A", "B", "C") and stack.alpha == 1.0
    np.testing.assert_allclose(res.zeta, solve_hierarchy([lv["A"], lv["B"], lv["C"]]), atol=1e-9)


def test_every_missing_level_is_named():
    stack = TransitionStack(["A", "B", "C"], n=3)
    with pytest.raises(UnknownLevelError) as info:
        stack.step(0.0, {"B": _three()["B"]})
    listed = str(info.value).split("needed")[0]          # the missing ones, before the list of needed ones
    assert "'A'" in listed and "'C'" in listed and "'B'" not in listed


def test_direct_mode_applies_removals_and_swaps_whose_time_has_come():
    lv = _three()
    stack = DirectStack(["A", "B", "C", "D"], n=3)
    stack.remove("B", duration=1.0, t=1.0)
    stack.swap("A", "D", duration=1.0, t=1.0)
    first = stack.step(0.5, lv)
    assert stack.alpha is None and first.diagnostics.phase == "steady"
    res = stack.step(1.0, lv)                            # exactly at the requests' time
    assert stack.active_names == ("D", "C", "A") and stack.alpha == 1.0
    d = res.diagnostics
    assert d.phase == "direct" and d.alpha == 1.0
    assert "B" in d.transition and "'A'" not in d.transition and "A" in d.transition and "D" in d.transition
    np.testing.assert_allclose(res.zeta, solve_hierarchy([lv[k] for k in ("D", "C", "A")]), atol=1e-9)
    stack.step(1.1, lv)
    assert stack.alpha is None


# ---------------------------------------------------------------------- the failure policy
def _failing():
    eq = Level.equality([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [1.0, 2.0], "E")
    tight = Level([[1.0, 1.0, 1.0]], [0.5], [0.6], "T")        # not met at zero: needs a QP, fails with max_iter = 1
    loose = Level([[1.0, 1.0, 1.0]], [-10.0], [10.0], "T")    # inactive: closed form
    return eq, tight, loose


def test_raise_means_raise_even_after_good_steps_and_hold_needs_a_previous_zeta():
    eq, tight, loose = _failing()
    opts = {"max_iter": 1, "accept_tol": 0.0, "active_set": False}  # T to ProxSuite (the active set solves it)
    strict = TransitionStack(["T", "E"], n=3, **opts)
    strict.step(0.0, {"T": loose, "E": eq})
    with pytest.raises(IterationLimitError):
        strict.step(0.01, {"T": tight, "E": eq})
    hold = TransitionStack(["T", "E"], n=3, on_failure="hold", **opts)
    with pytest.raises(IterationLimitError):
        hold.step(0.0, {"T": tight, "E": eq})


@pytest.mark.parametrize("kind", ["add", "remove", "swap", "direct"])
def test_a_held_step_reports_the_transition_it_belongs_to(kind):
    eq, tight, loose = _failing()
    other = Level.equality([[0.0, 0.0, 1.0]], [0.5], "P")
    opts = {"max_iter": 1, "accept_tol": 0.0, "active_set": False}  # T to ProxSuite (the active set solves it)
    names = ["T", "E", "P"] if kind in ("remove", "swap") else ["T", "E"]
    stack = (DirectStack(names, n=3, on_failure="hold", **opts) if kind == "direct"
             else TransitionStack(names, n=3, on_failure="hold", activation="linear", **opts))
    stack.step(0.0, {"T": loose, "E": eq, "P": other})
    if kind in ("add", "direct"):
        stack.add("P", index=2, duration=1.0, t=0.1)
    elif kind == "remove":
        stack.remove("P", duration=1.0, t=0.1)
    else:
        stack.swap("E", "P", duration=1.0, t=0.1)
    good = stack.step(0.1, {"T": loose, "E": eq, "P": other})
    held = stack.step(0.6, {"T": tight, "E": eq, "P": other})
    d = held.diagnostics
    assert d.fallback and d.phase == "fallback"
    np.testing.assert_array_equal(held.zeta, good.zeta)
    assert "P" in d.names
    assert [lv.residual_norm for lv in d.levels] == [lev.residual_norm(good.zeta) for lev in
                                                     [dict(T=tight, E=eq, P=other)[nm] for nm in d.names]]
    if kind != "direct":
        assert d.alpha == pytest.approx(0.5) and "P" in d.transition
