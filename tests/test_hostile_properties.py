"""Property tests (Hypothesis) of every public entry that reaches the compiled core, on arbitrary arguments
(shapes, dtypes, values, non-arrays): each call either raises a named error of the package (a subclass of
UvmsWbcError, never its base alone) or returns a finite answer of the stated shape that passes a check of its
own (a unit quaternion, thrusts within their limits, M a = tau - n). Derandomized, with small example counts,
so that the fast subset stays fast and CI is reproducible."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from uvms_wbc import _core, _sim
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.sim.plant import Plant
from uvms_wbc.solvers import HierarchicalSolver, Level, SolverOptions, TransitionStack

FAST = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

_DTYPES = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.uint8, np.complex128, np.bool_])
NEUTRAL = np.r_[np.zeros(6), 1.0, np.zeros(6)]  # the paper robot's neutral configuration (nq = 13)
_SPECIAL = st.sampled_from([0.0, -0.0, 1e-300, 1e150, -1e155, 1e308, np.nan, np.inf, -np.inf])


def weighted(good: st.SearchStrategy, bad: st.SearchStrategy, odds: int) -> st.SearchStrategy:
    """``good`` ``odds`` times in ``odds + 1``, else ``bad`` (one_of would draw each branch equally)."""
    return st.integers(0, odds).flatmap(lambda k: bad if k == 0 else good)


def _arrays(shape: tuple[int, ...]) -> st.SearchStrategy:
    """Arrays of the stated shape or another, of several dtypes, values anywhere (NaN, Inf, huge)."""
    shapes = st.one_of(st.just(shape), hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=14))
    return st.one_of(
        hnp.arrays(np.float64, shapes, elements=st.one_of(st.floats(-1e3, 1e3), _SPECIAL)),
        hnp.arrays(_DTYPES, shapes),
    )


def anything(shape: tuple[int, ...]) -> st.SearchStrategy:
    """What a caller may pass where an array of ``shape`` goes: two draws in three a plausible float64 array of
    that shape (so that answers get checked too), else arrays of any shape and dtype holding anything, lists,
    scalars, None, strings, bools and huge integers."""
    n = int(np.prod(shape)) if shape else 1
    plausible = hnp.arrays(np.float64, shape, elements=st.floats(-100.0, 100.0))
    hostile = st.one_of(
        _arrays(shape),
        st.lists(st.one_of(st.floats(allow_nan=True), st.integers(-(10**400), 10**400)), min_size=n, max_size=n),
        st.none(),
        st.text(max_size=5),
        st.booleans(),
        st.integers(-(10**400), 10**400),
        st.complex_numbers(),
    )
    return weighted(plausible, hostile, 2)


def scalars(low: float = -1e3, high: float = 1e3) -> st.SearchStrategy:
    """What a caller may pass where a number goes: two draws in three a float in ``[low, high]``."""
    hostile = st.one_of(
        _SPECIAL,
        st.floats(),
        st.integers(-(10**400), 10**400),
        st.booleans(),
        st.none(),
        st.text(max_size=3),
        st.complex_numbers(),
        st.just(np.float32(1e-3)),
    )
    return weighted(st.floats(low, high), hostile, 2)


def _named(err: BaseException) -> None:
    event(type(err).__name__)  # --hypothesis-show-statistics: which errors, and how many answers
    assert isinstance(err, UvmsWbcError) and type(err) is not UvmsWbcError, repr(err)
    assert str(err), "an error must say what was wrong"


@pytest.fixture(scope="module")
def plant(robot):
    return Plant(robot, robot.neutral(), np.zeros(robot.nv))


@FAST
@given(tau=anything((12,)), dt=scalars(1e-4, 0.01))
def test_plant_step_raises_a_named_error_or_keeps_a_finite_state_on_the_manifold(robot, plant, tau, dt):
    plant.q, plant.v = robot.neutral(), np.zeros(robot.nv)
    try:
        plant.step(tau, None, dt)
    except UvmsWbcError as err:
        _named(err)
        np.testing.assert_array_equal(plant.q, robot.neutral())  # a refused step leaves the state
        np.testing.assert_array_equal(plant.v, np.zeros(robot.nv))
        return
    event("answer")
    assert np.isfinite(plant.q).all() and np.isfinite(plant.v).all()
    assert abs(np.linalg.norm(plant.q[3:7]) - 1.0) < 1e-9


@FAST
@given(v=anything((12,)), tau=anything((12,)))
def test_forward_dynamics_raises_a_named_error_or_solves_the_equations_of_motion(robot, v, tau):
    q = robot.neutral()
    try:
        a = robot.forward_dynamics(q, v, tau)
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    M, n = robot.dynamics(q, v)
    vv, tt = np.asarray(v, float), np.asarray(tau, float)
    assert a.shape == (robot.nv,) and np.isfinite(a).all()
    scale = 1.0 + np.abs(tt).max() + np.abs(n).max()
    np.testing.assert_allclose(M @ a, tt - n, atol=1e-9 * scale)
    assert vv.shape == (robot.nv,)


@FAST
@given(wrench=anything((6,)))
def test_thrust_allocation_raises_a_named_error_or_gives_thrusts_within_their_limits(robot, wrench):
    t = robot.thrusters
    try:
        out = t.allocate(wrench)
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    assert np.isfinite(out.thrust).all() and out.thrust.shape == (t.count,)
    assert (out.thrust >= t.min_thrust - 1e-9).all() and (out.thrust <= t.max_thrust + 1e-9).all()
    requested = np.asarray(wrench, float)
    np.testing.assert_array_equal(out.requested, requested)
    assert out.error == pytest.approx(np.linalg.norm(t.matrix @ out.thrust - requested), rel=1e-9, abs=1e-9)
    if not out.saturated.any():  # six independent thrusters, none at a limit: the wrench is met exactly
        assert out.error <= 1e-7 * (1.0 + np.abs(requested).max())


@FAST
@given(
    frame=st.one_of(
        st.integers(-(2**70), 2**70),
        st.integers(-3, 30),
        st.sampled_from(["universe", "nope", ""]),
        st.floats(allow_nan=True),
        st.booleans(),
        st.none(),
        st.integers(0, 20).map(np.int64),
    ),
    q=st.one_of(st.just(NEUTRAL), st.just(NEUTRAL), anything((13,))),
)
def test_frame_queries_raise_a_named_error_or_give_pinocchio_s_frame(robot, frame, q):
    try:
        placement = robot.frame_placement(q, frame)
        J = robot.frame_jacobian(q, frame)
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    fid = robot.frame_id(frame)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, float))
    np.testing.assert_allclose(placement.homogeneous, data.oMf[fid].homogeneous, atol=1e-12)
    assert J.shape == (6, robot.nv) and np.isfinite(J).all()


@FAST
@given(m=st.integers(-1, 5), n=st.integers(-1, 5), data=st.data())
def test_bounded_least_squares_raises_a_named_error_or_stays_within_its_bounds(m, n, data):
    A = data.draw(hnp.arrays(np.float64, (max(m, 0), max(n, 0)), elements=st.one_of(st.floats(-10, 10), _SPECIAL)))
    b = data.draw(hnp.arrays(np.float64, max(m, 0) + data.draw(st.integers(0, 1)), elements=st.floats(-10, 10)))
    lo = data.draw(hnp.arrays(np.float64, max(n, 0), elements=st.floats(-5, 0)))
    tol, max_iter = data.draw(st.sampled_from([1e-12, -1.0, np.nan])), data.draw(st.integers(-2, 50))
    try:
        x, status, iterations, _ = _sim.bounded_least_squares(A, b, lo, lo + 1.0, tol, max_iter)
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    assert np.isfinite(x).all() and (x >= lo - 1e-12).all() and (x <= lo + 1.0 + 1e-12).all()
    assert status in (0, 1, 2, 3) and 0 <= iterations


@FAST
@given(
    d=st.integers(-3, 40),
    s=st.integers(-3, 8),
    nc=st.integers(-3, 40),
    eps=st.one_of(st.floats(0, 1e-3), _SPECIAL, st.floats()),
    it=st.integers(-5, 10**7),
)
def test_level_qp_raises_a_named_error_or_has_buffers_of_its_sizes(d, s, nc, eps, it):
    try:
        qp = _core.LevelQP(d, s, nc, eps, it)
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    assert qp.H.shape == (d + s, d + s) and qp.g.shape == (d + s,)


@FAST
@given(
    k0=st.sampled_from([-1, 0, 7, 7]),
    span=st.sampled_from([-1, 0, 3, 3, 3, 10**6 + 1, 10**12]),
    extra=st.sampled_from([-1, 0, 2, 2]),
    zeta=hnp.arrays(
        np.float64,
        st.sampled_from([(12,), (12,), (12,), (11,), (0,)]),
        elements=weighted(st.floats(-1, 1), _SPECIAL, 30),
    ),
)
def test_inner_loop_advance_raises_a_named_error_or_runs_the_steps_asked(robot, plant, k0, span, extra, zeta):
    from uvms_wbc.control.velocity_controller import VelocityController

    ctrl = VelocityController(robot)
    loop = _sim.InnerLoop(plant.core, ctrl.core, 1e-3, 1, 1, 0.0, 0.0)
    plant.q, plant.v = robot.neutral(), np.zeros(robot.nv)
    k1 = k0 + span
    try:
        out = loop.advance(k0, k1, k1 + extra, zeta, np.zeros(0))
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    assert out["next_step"] == k1 and out["steps"] == list(range(k0, k1))


@FAST
@given(option=st.sampled_from([f.name for f in SolverOptions.__dataclass_fields__.values()]), value=scalars())
def test_solver_options_raise_a_named_error_or_hold_a_value_in_range(option, value):
    try:
        opts = SolverOptions(**{option: value})
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    got = getattr(opts, option)
    assert got is True or got is False or (np.isfinite(got) and got >= 0)


@FAST
@given(
    J=anything((2, 3)),
    lower=anything((2,)),
    upper=weighted(st.none(), anything((2,)), 1),
    n=weighted(st.just(3), st.one_of(st.integers(-1, 4), scalars()), 2),
)
def test_a_stack_raises_a_named_error_or_gives_a_finite_zeta(J, lower, upper, n):
    upper = lower if upper is None else upper  # half the levels are equalities: rows always in order
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = HierarchicalSolver(n).solve([Level(J, lower, upper, "hostile")])
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    assert result.zeta.shape == (n,) and np.isfinite(result.zeta).all()


@FAST
@given(index=st.one_of(st.integers(-3, 3), scalars()), t=scalars(), duration=scalars(0, 2))
def test_stack_requests_raise_a_named_error_or_are_queued(index, t, duration):
    stack = TransitionStack(["a"], n=2)
    try:
        stack.add("b", index, duration=duration, t=t)
    except UvmsWbcError as err:
        _named(err)
        return
    event("answer")
    assert stack.pending == 1 and stack.final_names in (("b", "a"), ("a", "b"))
