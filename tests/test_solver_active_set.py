"""The warm-started primal active set of the compiled cascade (binding inequality rows without a QP) against the
cascade's oracles: the Python cascade (tests/_python_cascade.py, ProxSuite QPs for those levels) and the
textbook cascade through another QP solver (tests/_reference_cascade.py). Strict priority: each level's
residual no worse than the reference's (lexicographically, within tolerance); the answer (the minimum-norm
point, unique) the same zeta. On sequences of slowly moving stacks whose binding rows change along the way."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from _python_cascade import PythonHierarchicalSolver
from _reference_cascade import qp_cascade, random_stack

from uvms_wbc.solvers import HierarchicalSolver, Level
from uvms_wbc.solvers.diagnostics import CLOSED_FORM
from uvms_wbc.solvers.exceptions import InfeasibleStackWarning

KINDS = ("eq", "ineq", "upper", "mixed")


def _sequence(rng: np.random.Generator, steps: int) -> tuple[int, list[list[Level]], tuple | None]:
    """A random stack (2 to 12 variables, 1 to 6 levels, a two-sided inequality level on top, narrow bands so
    that rows bind) whose Jacobians turn and bounds slide over ``steps`` steps: rows start and stop binding."""
    n = int(rng.integers(2, 13))
    k = int(rng.integers(1, 7))
    kinds = ["ineq", *rng.choice(KINDS, size=k - 1)]
    base = random_stack(rng, n, kinds, width=float(rng.choice([0.02, 0.2, 1.0])), duplicate=list(rng.random(k) < 0.2))
    dJ = [rng.standard_normal(lev.J.shape) for lev in base]
    phase = rng.uniform(0.0, 2.0 * np.pi, k)
    amp = float(rng.choice([0.05, 0.5, 2.0]))
    bounds = None
    if rng.random() < 0.5:
        half = rng.uniform(0.3, 2.0, n)
        bounds = (-half, half)
    seq = []
    for s in range(steps):
        stack = []
        for i, lev in enumerate(base):
            shift = amp * np.sin(0.4 * s + phase[i])
            J = lev.J + 0.05 * np.sin(0.3 * s + phase[i]) * dJ[i]
            stack.append(Level(J, lev.lower + shift, lev.upper + shift, lev.name))
        seq.append(stack)
    return n, seq, bounds


def _residuals(levels: list[Level], z: np.ndarray) -> np.ndarray:
    """||w_k|| of every level at z, computed here (numpy): J z - clip(J z, lower, upper)."""
    out = []
    for lev in levels:
        v = lev.J @ z
        out.append(np.linalg.norm(v - np.clip(v, lev.lower, lev.upper)))
    return np.array(out)


def _no_worse(ours: np.ndarray, ref: np.ndarray, tol: float) -> bool:
    """Lexicographically no worse: at the first level where they differ beyond tol, ours is the smaller."""
    for a, b in zip(ours, ref, strict=True):
        t = tol * (1.0 + b)
        if a < b - t:
            return True
        if a > b + t:
            return False
    return True


def test_the_active_set_gives_the_python_cascades_answers_on_thousands_of_binding_stacks():
    """3000 stacks (300 sequences of 10 steps), both solvers kept across the steps (warm-started). Tolerances:
    the rows of a solved level are kept widened by feasibility_tol (1e-8), which the levels below and the
    minimum-norm point use; the reference's QPs stop at eps_abs. Where rows are nearly parallel, that 1e-8
    moves a lower level's residual or zeta by up to ~5e-5 (relative; seen on 1 stack in 3000), so: within
    1e-6 on 99 % of the stacks, within 1e-4 on all."""
    rng = np.random.default_rng(20261222)
    stacks = used = warm = qp_ours = qp_ref = 0
    loose_res = loose_zeta = missed = 0
    for _ in range(300):
        n, seq, bounds = _sequence(rng, 10)
        ours, ref = HierarchicalSolver(n, bounds), PythonHierarchicalSolver(n, bounds)
        for levels in seq:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", InfeasibleStackWarning)  # tops out of the bounds' reach, both
                a, b = ours.solve(levels), ref.solve(levels)
            stacks += 1
            ra, rb = _residuals(levels, a.zeta), _residuals(levels, b.zeta)
            assert _no_worse(ra, rb, 1e-4), (ra, rb)
            loose_res += not _no_worse(ra, rb, 1e-6)
            if not _no_worse(rb, ra, 1e-6):
                # ours strictly better on some level: the reference's warm-started QP stopped short of that
                # level's optimum (seen on about 1 stack in 3000, not on every run: ProxSuite's path depends
                # on rounding); the third solver decides, and ours must be as good as it
                missed += 1
                z_ref, _ = qp_cascade(levels, n, bounds, tol=1e-8)
                assert _no_worse(ra, _residuals(levels, z_ref), 1e-4)
                continue
            # the answer is the unique minimum-norm point of the last level's set: the same zeta
            dz = np.linalg.norm(a.zeta - b.zeta) / (1.0 + np.linalg.norm(b.zeta))
            assert dz <= 1e-4, (a.zeta, b.zeta)
            loose_zeta += dz > 1e-6
            qp_ours += a.diagnostics.qp_count
            qp_ref += b.diagnostics.qp_count
        used += ours._engine.active_set_accepted
        warm += ours._engine.active_set_warm
    assert stacks == 3000
    assert loose_res <= 30 and loose_zeta <= 30 and missed <= 30, (loose_res, loose_zeta, missed)
    # the path under test ran: most binding levels solved without a QP, many from the last step's held set
    assert used > 1000 and warm > 1000, (used, warm)
    assert qp_ours < 0.1 * qp_ref, (qp_ours, qp_ref)


def test_the_active_set_keeps_strict_priority_against_another_qp_solver():
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(40):
        n, seq, bounds = _sequence(rng, 5)
        ours = HierarchicalSolver(n, bounds)
        for levels in seq:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", InfeasibleStackWarning)
                a = ours.solve(levels)
            try:
                z_ref, _ = qp_cascade(levels, n, bounds, tol=1e-8)  # clarabel, rows widened as ours
            except AssertionError:  # the reference itself failed (degenerate case): nothing to compare
                continue
            ra, rb = _residuals(levels, a.zeta), _residuals(levels, z_ref)
            # 1e-4: clarabel's interior point leaves ~1e-7 on the rows it holds, which the levels below use
            assert _no_worse(ra, rb, 1e-4), (ra, rb)
            compared += 1
    assert compared > 150


def test_binding_rows_solved_by_hand():
    """n = 2. Top: zeta_0 >= 1 and zeta_1 <= -1 (both bind at the minimum-norm point): (1, -1). Then a level
    that contradicts itself, zeta_0 >= 3 and zeta_0 <= -3 under the top's rows: the slacks balance at
    zeta_0 = 1 (held by the top) ... least squares (zeta_0 - 3)^2 + (zeta_0 + 3)^2 minimal at zeta_0 = 0,
    but the top holds zeta_0 >= 1, so zeta_0 = 1: residual sqrt(2^2 + 4^2)."""
    top = Level(np.eye(2), [1.0, -np.inf], [np.inf, -1.0], "top")
    s = HierarchicalSolver(2)
    res = s.solve([top])
    np.testing.assert_allclose(res.zeta, [1.0, -1.0], atol=1e-7)
    clash = Level(np.array([[1.0, 0.0], [1.0, 0.0]]), [3.0, -np.inf], [np.inf, -3.0], "clash")
    for _ in range(3):  # warm-started: the same answer from the last call's held set
        res = s.solve([top, clash])
        np.testing.assert_allclose(res.zeta, [1.0, -1.0], atol=1e-7)
        np.testing.assert_allclose(res.diagnostics.residual_norms, [0.0, np.hypot(2.0, 4.0)], atol=1e-7)
        assert res.diagnostics.qp_count == 0
        assert [r.method for r in res.diagnostics.levels] == [CLOSED_FORM, CLOSED_FORM]
    assert s._engine.active_set_warm >= 2
    # the same with the active set off: ProxSuite's QPs, the same answer to their tolerance
    off = HierarchicalSolver(2, active_set=False).solve([top, clash])
    assert off.diagnostics.qp_count > 0
    np.testing.assert_allclose(off.zeta, res.zeta, atol=1e-6)


@pytest.mark.parametrize("closed_form", [True, False])
def test_a_state_of_another_solver_is_refused(closed_form):
    from uvms_wbc.exceptions import ShapeError

    a, b = HierarchicalSolver(6, closed_form=closed_form), HierarchicalSolver(18, closed_form=closed_form)
    with pytest.raises(ShapeError, match=r"n = 6 .* n = 18"):
        b.advance(a.begin(), [Level(np.eye(18), 1.0, 1.0)], minimum_norm=True)
    with pytest.raises(ShapeError, match=r"n = 18 .* n = 6"):
        a.advance(b.begin(), [Level(np.eye(6), 1.0, 1.0)])
    st = b.advance(b.begin(), [Level(np.eye(18), 1.0, 1.0)], minimum_norm=True)  # its own state: fine
    assert st.n == 18
    np.testing.assert_allclose(st.z, np.ones(18), atol=1e-9)
    with pytest.raises(ShapeError):
        a.advance(st.copy(), [])  # a copy keeps its n
