"""The compiled cascade (uvms_wbc._core.Cascade behind HierarchicalSolver and ContinuousSolver) against the
Python cascade it replaced (tests/_python_cascade.py): equal to 1e-8 on every level of the property-test
stacks, alone, warm-started over a sequence of steps, damped, inside the CWBC transitions, and in failure."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _python_cascade import PythonContinuousSolver, PythonHierarchicalSolver
from _python_residual import python_residual_norm
from hypothesis import given
from hypothesis import strategies as st
from test_solver_hierarchical import SETTINGS, stacks

from uvms_wbc import _core, _sim
from uvms_wbc.exceptions import ShapeError
from uvms_wbc.solvers import (
    ContinuousSolver,
    HierarchicalSolver,
    IterationLimitError,
    Level,
    SolverError,
    SolverOptions,
)
from uvms_wbc.solvers.diagnostics import CLOSED_FORM, EMPTY, QP


def _equal(a, b, tol: float = 1e-8) -> None:  # type: ignore[no-untyped-def]
    """Same answer: every level's residual to tol (relative to its size: a relaxed level can be left tens of units
    off, and the QPs stop at a tolerance relative to the data), zeta to tol (relative to its size)."""
    np.testing.assert_allclose(a.diagnostics.residual_norms, b.diagnostics.residual_norms, rtol=tol, atol=tol)
    np.testing.assert_allclose(a.zeta, b.zeta, rtol=0, atol=tol * (1.0 + np.linalg.norm(b.zeta)))


def _same_path(a, b) -> None:  # type: ignore[no-untyped-def]
    """Every level solved the same way (closed form or QP) and as many QPs. Checked where no certificate
    is near its tolerance: with the certificates off, and on the warm-started sequences' first step."""
    assert [r.method for r in a.diagnostics.levels] == [r.method for r in b.diagnostics.levels]
    assert a.diagnostics.qp_count == b.diagnostics.qp_count


@SETTINGS
@given(case=stacks())
@pytest.mark.parametrize("closed_form", [True, False])
def test_the_compiled_cascade_equals_the_python_cascade_on_every_level(closed_form, case):
    n, levels, bounds = case
    a = HierarchicalSolver(n, bounds, closed_form=closed_form).solve(levels)
    b = PythonHierarchicalSolver(n, bounds, closed_form=closed_form).solve(levels)
    _equal(a, b)
    if not closed_form:
        _same_path(a, b)


@SETTINGS
@given(case=stacks(max_levels=5), drift=st.floats(0.01, 0.3))
def test_warm_started_over_a_sequence_of_steps_it_stays_equal(case, drift):
    """Persistent solvers over slowly moving bounds (rows start and stop binding): the kept QPs, the
    skipped whole-chain attempts and the cached SVDs must not change the answer."""
    n, levels, bounds = case
    # active_set=False: the oracle solves a level's binding rows by QP; the active set (more accurate than a QP at
    # eps_abs, tests/test_solver_active_set.py) is checked against the references there
    a, b = HierarchicalSolver(n, bounds, active_set=False), PythonHierarchicalSolver(n, bounds)
    for k in range(6):
        shift = drift * np.sin(0.7 * k)
        stack = [Level(lev.J, lev.lower + shift, lev.upper + shift, lev.name) for lev in levels]
        # 3e-8, not 1e-8: on data that differ by rounding (Eigen's and numpy's products) a warm start can
        # end after 0 or after 1 iteration, and ProxSuite at eps_abs = 1e-9 leaves ~1e-8 slacks on these
        # degenerate QPs either way (seen: 1.0e-8 against 0 on one level, both within the QP's tolerance)
        _equal(a.solve(stack), b.solve(stack), tol=3e-8)


@SETTINGS
@given(case=stacks(max_levels=5))
def test_damped_cascades_are_equal(case):
    n, levels, bounds = case
    # 3e-8 as in the warm-started test: ProxSuite's QPs at eps_abs = 1e-9 on both sides (seen: 2.6e-8 on a level
    # residual of 1.9e-3, on an example this test's source draws; the compiled cascade with active_set=False
    # equals the one before the active set to 1e-15 on 300 damped random stacks)
    _equal(HierarchicalSolver(n, bounds, damping=1e-3, active_set=False).solve(levels),
           PythonHierarchicalSolver(n, bounds, damping=1e-3).solve(levels), tol=3e-8)


@SETTINGS
@given(case=stacks(max_levels=5), alpha=st.sampled_from([0.0, 0.3, 0.7, 1.0]))
def test_the_transition_steps_on_the_compiled_engine_equal_the_python_cascade(case, alpha):
    n, levels, bounds = case
    compiled, oracle = ContinuousSolver(n, bounds, active_set=False), PythonContinuousSolver(n, bounds)
    for s in (compiled, oracle):  # the same order of calls: each branch warm-starts from its own past
        s.results = [s.insert(levels[:-1], 0, levels[-1], alpha), s.remove(levels, len(levels) - 1, alpha)]
        if len(levels) > 1:
            s.results.append(s.swap(levels, 0, alpha))
    for a, b in zip(compiled.results, oracle.results, strict=True):
        _equal(a, b)


def test_a_branch_leaves_the_state_it_starts_from_as_is():
    rng = np.random.default_rng(3)
    top = Level(rng.normal(size=(2, 6)), -np.ones(2), np.ones(2), "top")
    eq = Level.equality(rng.normal(size=(2, 6)), rng.normal(size=2), "eq")
    s = HierarchicalSolver(6)
    prefix = s.advance(s.begin(), [top], "main")
    z0, depth = prefix.z, prefix.depth
    one = s.advance(prefix, [eq], "one", minimum_norm=True)
    two = s.advance(prefix, [eq], "two", minimum_norm=True)
    np.testing.assert_array_equal(prefix.z, z0)
    assert prefix.depth == depth == 1 and one.depth == two.depth == 2
    np.testing.assert_allclose(one.z, two.z, atol=1e-12)
    np.testing.assert_allclose(one.z, s.solve([top, eq]).zeta, atol=1e-12)


def test_a_failed_qp_raises_the_same_error_as_the_python_cascade():
    rng = np.random.default_rng(0)
    n = 8
    levels = [Level(rng.normal(size=(6, n)), -0.1 * np.ones(6), 0.1 * np.ones(6), "box"),
              Level.equality(rng.normal(size=(4, n)), 5.0 * rng.normal(size=4), "far")]
    errors = []
    for cls in (HierarchicalSolver, PythonHierarchicalSolver):
        with pytest.raises(SolverError) as info:
            cls(n, max_iter=1, accept_tol=0.0, active_set=False).solve(levels)  # the QPs, not the active set
        errors.append(info.value)
    a, b = errors
    assert isinstance(a, IterationLimitError) and type(a) is type(b)
    assert (a.level_name, a.level_index, a.branch, a.status) == (b.level_name, b.level_index, b.branch, b.status)
    assert a.level_name in ("box", "far", "<minimum norm>") and str(a).startswith("ProxSuite failed on level")


def test_the_compiled_log_speaks_the_diagnostics_tags_and_uses_lapack():
    lev = Level(np.eye(3), -np.ones(3), np.ones(3), "box")
    far = Level.equality(np.ones((1, 3)), [9.0], "far")
    res = HierarchicalSolver(3).solve([Level(np.zeros((0, 3)), [], [], "none"), lev, far])
    assert {r.method for r in res.diagnostics.levels} <= {CLOSED_FORM, QP, EMPTY}
    # the box binds: far gets 3, not 9, in closed form with the three box rows held (their multipliers > 0)
    assert res.diagnostics.levels[0].method == EMPTY and res.diagnostics.levels[2].method == CLOSED_FORM
    assert res.diagnostics.qp_count == 0
    np.testing.assert_allclose(res.zeta, [1.0, 1.0, 1.0], atol=1e-12)
    assert _core.has_lapack_svd()  # SciPy's dgesdd, as the Python cascade (same null-space bases)


@SETTINGS
@given(case=stacks(max_levels=4))
def test_a_state_left_by_a_minimum_norm_advance_advances_again_as_the_python_cascade(case):
    """The minimum-norm chain leaves the frozen directions instead of a null-space basis; advancing such a state
    builds the basis first. Its free dimension (the rank decisions of the one-sided Jacobi SVDs) and what the next
    levels make of it must be the Python cascade's (LAPACK SVDs)."""
    n, levels, bounds = case
    a, b = HierarchicalSolver(n, bounds, active_set=False), PythonHierarchicalSolver(n, bounds)  # QPs, as the oracle
    head, tail = levels[: len(levels) // 2 + 1], levels[len(levels) // 2 + 1 :]
    sa, sb = a.advance(a.begin(), head, minimum_norm=True), b.advance(b.begin(), head, minimum_norm=True)
    assert sa.free_dim == sb.free_dim
    np.testing.assert_allclose(sa.z, sb.z, rtol=0, atol=1e-8 * (1.0 + np.linalg.norm(sb.z)))
    ta, tb = a.advance(sa, tail, "next", minimum_norm=True), b.advance(sb, tail, "next", minimum_norm=True)
    assert ta.free_dim == tb.free_dim
    np.testing.assert_allclose(ta.z, tb.z, rtol=0, atol=1e-8 * (1.0 + np.linalg.norm(tb.z)))


def test_rank_decisions_near_the_tolerance_are_the_svds():
    """Rows whose part in the free space is just above or just below rank_tol: the chain's Jacobi SVD keeps or
    drops the same directions as LAPACK's SVD (free dimensions equal, and what the rank rule predicts)."""
    rng = np.random.default_rng(5)
    n = 6
    for gap, frozen in ((1e-7, 3), (1e-11, 2)):
        top = Level.equality(rng.normal(size=(2, n)), rng.normal(size=2), "top")
        tilted = top.J[0] + gap * rng.normal(size=n)  # a copy of a frozen row, tilted by gap
        low = Level.equality(tilted[None, :], [0.3], "low")
        a, b = HierarchicalSolver(n), PythonHierarchicalSolver(n)
        sa = a.advance(a.begin(), [top, low], minimum_norm=True)
        sb = b.advance(b.begin(), [top, low], minimum_norm=True)
        assert sa.free_dim == sb.free_dim == n - frozen


def test_rows_that_bind_in_turn_are_held_in_closed_form_and_match_the_qps():
    """An equality level whose least-squares point crosses a box row, then a second row on the way: the active
    set steps to the first row, holds it, and ends on the rows the QP cascade finds (no QP, same answer)."""
    box = Level(np.eye(3), -np.ones(3), np.ones(3), "box")
    cap = Level([[1.0, 1.0, 0.0]], [-np.inf], [1.5], "cap")
    far = Level.equality([[1.0, 2.0, 0.5]], [6.0], "far")
    stack = [box, cap, far]
    s = HierarchicalSolver(3)
    res = s.solve(stack)
    ref = HierarchicalSolver(3, closed_form=False).solve(stack)
    assert res.diagnostics.levels[2].method == CLOSED_FORM and s._engine.held_rows_accepted >= 1
    np.testing.assert_allclose(res.diagnostics.residual_norms, ref.diagnostics.residual_norms, atol=1e-7)
    oracle = PythonHierarchicalSolver(3).solve(stack)
    _equal(res, oracle)


@SETTINGS
@given(case=stacks(max_levels=3), seed=st.integers(0, 2**16))
def test_the_compiled_residual_norm_is_the_numpy_one(case, seed):
    """One kernel behind Level.residual_norm, _core.level_residual_norm and the record's _sim.level_residuals:
    the numpy formula's value (tests/_python_residual.py) to 1e-12; Level's is _core's, bit for bit."""
    n, levels, _ = case
    z = np.random.default_rng(seed).normal(size=n)
    recorded = _sim.level_residuals(levels, z)
    for lev, r in zip(levels, recorded, strict=True):
        want = python_residual_norm(lev, z)
        assert lev.residual_norm(z) == _core.level_residual_norm(lev, z)
        np.testing.assert_allclose(_core.level_residual_norm(lev, z), want, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(r, want, rtol=1e-12, atol=1e-12)
    with pytest.raises(ShapeError, match="C-contiguous float64"):
        _core.level_residual_norm(levels[0], np.zeros((n, 2))[:, 0])
    solver = HierarchicalSolver(n)           # the cascade's own: the top level's, at its answer
    state = solver.advance(solver.begin(), levels, "main", minimum_norm=True)
    if not state.failed:
        np.testing.assert_allclose(state.top_residual, python_residual_norm(levels[0], state.z), rtol=1e-12,
                                   atol=1e-12)


_OPTION_NAMES = ("damping", "closed_form", "eps_abs", "max_iter", "accept_tol", "feasibility_tol", "rank_tol",
                 "violation_tol", "active_set")


def test_the_cascade_options_default_to_the_solvers_and_carry_its_settings():
    defaults = SolverOptions()
    assert sorted(f.name for f in dataclasses.fields(SolverOptions)) == sorted(_OPTION_NAMES)   # field for field
    o = _core.CascadeOptions()
    for name in _OPTION_NAMES:
        assert getattr(o, name) == getattr(defaults, name), name
        assert getattr(_core.CascadeOptions, name).__doc__, name  # every field documented
    given_ = {"damping": 1e-3, "closed_form": False, "eps_abs": 1e-8, "max_iter": 57, "accept_tol": 1e-5,
              "feasibility_tol": 1e-7, "rank_tol": 1e-8, "violation_tol": 1e-6, "active_set": False}
    solver = HierarchicalSolver(3, **given_)
    o = solver.options.core()
    assert {name: getattr(o, name) for name in _OPTION_NAMES} == given_
    assert HierarchicalSolver(3, options=SolverOptions(**given_)).options == solver.options


def test_the_engine_takes_its_settings_from_the_options_and_checks_the_bounds():
    box = Level(np.eye(2), -np.ones(2), np.ones(2), "box")
    o = _core.CascadeOptions()
    o.closed_form = False
    engine = _core.Cascade(2, np.zeros(2), np.zeros(2), False, o)
    st = engine.advance(engine.begin(), [box], "main", True)
    assert st.methods == [QP] and st.qp_count == 2  # the level and the final minimum-norm level
    o.closed_form = True   # the engine took a copy: it keeps its settings
    assert engine.advance(engine.begin(), [box], "main", True).methods == [QP]
    other = _core.Cascade(2, np.zeros(2), np.zeros(2), False, o)
    assert other.advance(other.begin(), [box], "main", True).methods == [CLOSED_FORM]
    with pytest.raises(ShapeError, match="bounds lb and ub must have n = "):
        _core.Cascade(2, np.zeros(3), np.zeros(2), True, o)
