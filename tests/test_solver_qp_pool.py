"""The QP pool's retry policy and counters as cpp/qp_pool.hpp documents them, on scripted workspaces: through the
Python oracle of the policy (tests/_python_qp_pool.py, its ``workspace_class`` hook; tests/test_compiled_qp_pool.py
checks that the compiled pool answers as the oracle does): which attempts run with which penalty rule, which
answer is accepted ("solved", "inaccurate", a failure), what is kept for the next warm start, what is counted
and what is raised."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pytest
from _python_qp_pool import QPPool
from uvms_wbc._core import STATUS_MAX_ITER, STATUS_SOLVED

from uvms_wbc.solvers.exceptions import IterationLimitError, SolverError

PRIMAL_INFEASIBLE = 2   # any status other than solved and max_iter


class _QP:
    def __init__(self, outcome: dict) -> None:
        self.iterations = outcome.get("iterations", outcome["it"])
        self.primal_residual = outcome.get("primal", 0.0)
        self.dual_residual = outcome.get("dual", 0.0)
        self.duality_gap = outcome.get("gap", 0.0)
        self.objective = outcome.get("objective", 0.0)
        self._complementary = outcome.get("complementary", True)

    def complementary(self) -> bool:
        return self._complementary


class Scripted:
    """A workspace whose runs return the next scripted outcome; records how it was built."""

    script: ClassVar[list[dict]] = []
    built: ClassVar[list[bool]] = []

    def __init__(self, d: int, s: int, nc: int, eps_abs: float, max_iter: int, bcl: bool = True) -> None:
        self.sig = (d, s, nc)
        Scripted.built.append(bcl)
        self.qp: _QP | None = None

    def run(self) -> tuple[np.ndarray, int, int]:
        outcome = Scripted.script.pop(0)
        self.qp = _QP(outcome)
        return np.asarray(outcome.get("x", [1.0, 2.0]), float), outcome["status"], outcome["it"]


def _ok(it: int = 3, x=(1.0, 2.0), **kw) -> dict:
    return {"status": STATUS_SOLVED, "it": it, "x": x, **kw}


def _fail(it: int = 5, status: int = PRIMAL_INFEASIBLE, **kw) -> dict:
    return {"status": status, "it": it, **kw}


@pytest.fixture
def pool(monkeypatch):
    monkeypatch.setattr(QPPool, "workspace_class", Scripted)
    Scripted.script, Scripted.built = [], []
    return QPPool(1e-9, 100, 1e-6)


def _run(pool: QPPool, key=("main", 0), sizes=(2, 0, 1)):
    return pool.run(key, *sizes, lambda ws: None, "L", 0)


def test_a_new_key_is_solved_on_a_fresh_workspace_with_the_first_rule_and_counted(pool):
    assert (pool.qp_count, pool.total_iterations, pool.workspaces_built, len(pool)) == (0, 0, 0, 0)
    Scripted.script = [_ok(it=4, x=(3.0, -1.0))]
    x, status, iters = _run(pool)
    np.testing.assert_array_equal(x, [3.0, -1.0])
    assert (status, iters) == ("solved", 4)
    assert Scripted.built == [True]
    assert (pool.qp_count, pool.total_iterations, pool.workspaces_built, len(pool)) == (1, 4, 1, 1)


def test_the_kept_workspace_warm_starts_the_next_solve_of_its_key(pool):
    Scripted.script = [_ok(it=4), _ok(it=2)]
    _run(pool)
    _, status, iters = _run(pool)
    assert (status, iters) == ("solved", 2)
    assert Scripted.built == [True]                       # nothing built for the second solve
    assert (pool.qp_count, pool.total_iterations, pool.workspaces_built) == (2, 6, 1)
    Scripted.script = [_ok(it=1)]
    _run(pool, sizes=(3, 0, 1))                            # other sizes: a new workspace
    assert Scripted.built == [True, True] and pool.workspaces_built == 2


def test_a_failing_warm_workspace_is_retried_fresh_then_with_the_other_rule(pool):
    Scripted.script = [_ok(it=4), _fail(it=5), _fail(it=6), _ok(it=7, x=(9.0, 9.0))]
    _run(pool)
    x, status, iters = _run(pool)
    np.testing.assert_array_equal(x, [9.0, 9.0])
    assert (status, iters) == ("solved", 5 + 6 + 7)        # the iterations of every attempt of this solve
    assert Scripted.built == [True, True, False]
    assert (pool.qp_count, pool.total_iterations, pool.workspaces_built) == (4, 4 + 18, 3)


def test_a_new_key_that_fails_first_is_retried_with_the_other_rule_only(pool):
    Scripted.script = [_fail(it=2), _ok(it=3)]
    _, status, iters = _run(pool)
    assert (status, iters) == ("solved", 5)
    assert Scripted.built == [True, False]


def test_an_inaccurate_run_is_used_when_nothing_solves_and_is_kept(pool):
    near = {"primal": 1e-8, "dual": 1e-8, "gap": 1e-5}
    Scripted.script = [_fail(it=10, status=STATUS_MAX_ITER, x=(4.0, 4.0), **near),
                       _fail(it=10, status=STATUS_MAX_ITER, x=(5.0, 5.0), **near)]
    x, status, iters = _run(pool)
    np.testing.assert_array_equal(x, [4.0, 4.0])          # the first acceptable run
    assert (status, iters) == ("inaccurate", 20)
    Scripted.script = [_ok(it=2)]
    _run(pool)
    assert Scripted.built == [True, False]                 # the inaccurate run's workspace was kept, warm


@pytest.mark.parametrize("status, error", [(STATUS_MAX_ITER, IterationLimitError), (PRIMAL_INFEASIBLE, SolverError)])
def test_when_every_attempt_fails_the_error_names_the_level_and_the_key_is_dropped(pool, status, error):
    Scripted.script = [_ok(it=1), _fail(status=status, primal=1.0), _fail(status=status, primal=1.0, it=7)]
    _run(pool)
    with pytest.raises(error) as info:          # a new key: two attempts
        pool.run(("swap-01", 2), 2, 0, 1, lambda ws: None, "L_q", 2)
    if error is SolverError:
        assert not isinstance(info.value, IterationLimitError)
    err = info.value
    assert (err.level_name, err.level_index, err.branch, err.iterations) == ("L_q", 2, "swap-01", 5 + 7)
    Scripted.script = [_fail(status=status, primal=1.0)] * 3
    with pytest.raises(error):
        _run(pool)                       # the kept workspace of ("main", 0) is retried as warm, then fails
    Scripted.script = [_ok(it=1)]
    built = len(Scripted.built)
    _run(pool)                           # dropped after the failure: a fresh workspace, first rule
    assert Scripted.built[built:] == [True]


def _verdict(pool: QPPool, **outcome) -> str | None:
    Scripted.script = [{"it": 3, **outcome}, _fail(it=1), _fail(it=1)]
    Scripted.built = []
    try:
        return _run(pool, key=("v", len(pool)))[1]
    except SolverError:
        return None


@pytest.mark.parametrize("outcome, expected", [
    ({"status": STATUS_SOLVED, "iterations": 1, "complementary": False}, "solved"),   # it iterated: fresh multipliers
    ({"status": STATUS_SOLVED, "iterations": 0, "complementary": False}, None),       # a stale warm exit
    ({"status": STATUS_SOLVED, "iterations": 0, "complementary": True}, "solved"),
    ({"status": STATUS_SOLVED, "x": (math.nan, 0.0)}, None),
    ({"status": STATUS_MAX_ITER, "primal": 1e-7, "dual": 1e-7, "gap": 1e-4}, "inaccurate"),
    # the gap test is relative: sqrt(tol) (1 + |objective|) = 1e-3 * 101 here
    ({"status": STATUS_MAX_ITER, "primal": 1e-7, "dual": 1e-7, "gap": 0.05, "objective": -100.0}, "inaccurate"),
    ({"status": STATUS_MAX_ITER, "primal": 1e-7, "dual": 1e-7, "gap": 1.5e-3}, None),
    ({"status": STATUS_MAX_ITER, "primal": 1e-5, "dual": 1e-7, "gap": 0.0}, None),
    ({"status": STATUS_MAX_ITER, "primal": 1e-7, "dual": 1e-5, "gap": 0.0}, None),
    ({"status": STATUS_MAX_ITER, "primal": 1e-5, "dual": 1e-5, "gap": 0.0}, None),
    ({"status": PRIMAL_INFEASIBLE, "primal": 0.0, "dual": 0.0, "gap": 0.0}, None),   # only max_iter may pass
])
def test_which_runs_are_accepted(pool, outcome, expected):
    assert _verdict(pool, **outcome) == expected


def test_no_inaccurate_answer_without_an_accept_tolerance(monkeypatch):
    monkeypatch.setattr(QPPool, "workspace_class", Scripted)
    Scripted.script = [_fail(status=STATUS_MAX_ITER, primal=1e-12, dual=1e-12, gap=1e-12), _fail(), _fail()]
    Scripted.built = []
    with pytest.raises(SolverError):
        QPPool(1e-9, 100, 0.0).run(("main", 0), 2, 0, 1, lambda ws: None, "L", 0)
