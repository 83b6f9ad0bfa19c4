"""The argument contract of the public entries that reach the compiled core (uvms_wbc.validation): real float64
arrays of the stated shape (ints converted; complex, strings, None refused), counts that are integers (not
bool, not 1.5), scalars in range; the error names the argument and the function. Checked item by item on the
calls a hostile but realistic user makes."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc.control.velocity_controller import VelocityController
from uvms_wbc.exceptions import DTypeError, NonFiniteError, ParameterError, ShapeError, UvmsWbcError
from uvms_wbc.sim.plant import Plant
from uvms_wbc.solvers import Level, TransitionStack
from uvms_wbc.validation import as_count, as_scalar, as_vector


def test_vectors_convert_ints_and_refuse_complex_strings_none_and_huge_integers():
    np.testing.assert_array_equal(as_vector([1, 2, 3], 3, "x"), [1.0, 2.0, 3.0])
    assert as_vector(np.arange(3, dtype=np.int8), 3, "x").dtype == np.float64
    assert as_vector(np.ones(2, np.float32), 2, "x").dtype == np.float64
    for bad, error in [
        (np.ones(3) + 1j, DTypeError),
        ("abc", DTypeError),
        (None, DTypeError),
        ([1.0, None, 2.0], DTypeError),
        ([[1.0], [2.0, 3.0]], DTypeError),
        ([10**400, 0, 0], NonFiniteError),
        (np.array(["1", "2", "3"]), DTypeError),
        (np.ones(4), ShapeError),
        (np.ones((3, 1)), ShapeError),
    ]:
        with pytest.raises(error, match=r"^f: x"):
            as_vector(bad, 3, "f: x")


def test_scalars_and_counts_refuse_bools_floats_and_out_of_range_values():
    assert as_scalar(np.float32(0.5), "x", low=0.0) == 0.5 and as_scalar(3, "x") == 3.0
    assert as_count(np.int64(7), "n", low=1) == 7
    for bad in (True, "1", None, 1 + 0j, np.array([1.0])):
        with pytest.raises(ParameterError, match=r"x must be a real number"):
            as_scalar(bad, "x")
    with pytest.raises(NonFiniteError, match=r"too large"):
        as_scalar(10**400, "x")
    with pytest.raises(ParameterError, match=r"x must be in \(0, 1\]"):
        as_scalar(0.0, "x", low=0.0, low_open=True, high=1.0)
    for bad in (True, 1.5, 2.0, "3", None):
        with pytest.raises(ParameterError, match=r"n must be an integer"):
            as_count(bad, "n")
    with pytest.raises(ParameterError, match=r"n must be an integer \[1, 10\], got 11"):
        as_count(11, "n", low=1, high=10)


@pytest.mark.parametrize("dt", [0, -1.0, float("nan"), float("inf"), 1e6, True, "0.001", None, 1e-3 + 0j])
def test_plant_step_refuses_a_bad_dt_naming_it(robot, dt):
    plant = Plant(robot, robot.neutral(), np.zeros(robot.nv))
    with pytest.raises(UvmsWbcError, match=r"Plant.step: dt"):
        plant.step(np.zeros(robot.nv), None, dt)
    np.testing.assert_array_equal(plant.q, robot.neutral())


@pytest.mark.parametrize(
    "tau, error", [(np.nan, NonFiniteError), (np.inf, NonFiniteError), (1j, DTypeError), ("x", DTypeError)]
)
def test_plant_step_refuses_bad_torques_naming_them(robot, tau, error):
    plant = Plant(robot, robot.neutral(), np.zeros(robot.nv))
    with pytest.raises(error, match=r"Plant.step: tau"):
        plant.step(np.full(robot.nv, tau) if not isinstance(tau, str) else tau, None, 1e-3)


def test_a_step_that_overflows_names_the_channel_and_keeps_the_state(robot):
    plant = Plant(robot, robot.neutral(), np.zeros(robot.nv))
    with pytest.raises(NonFiniteError, match=r"Plant.step.*velocity became non-finite: v holds"):
        plant.step(np.full(robot.nv, 1e308), None, 1e-3)
    np.testing.assert_array_equal(plant.v, np.zeros(robot.nv))
    plant.step(np.zeros(robot.nv), None, 1e-3)  # still usable
    assert np.isfinite(plant.v).all()


def test_an_external_wrench_is_checked(robot):
    plant = Plant(robot, robot.neutral(), np.zeros(robot.nv))
    with pytest.raises(NonFiniteError, match=r"wrench of external"):
        plant.step(np.zeros(robot.nv), lambda r, v: np.full(6, np.nan), 1e-3)
    with pytest.raises(ShapeError, match=r"wrench of external"):
        plant.step(np.zeros(robot.nv), lambda r, v: np.zeros(3), 1e-3)


@pytest.mark.parametrize("lag", [float("nan"), -5.0, float("inf"), "0.1", None])
def test_a_bad_thruster_lag_is_refused(robot, lag):
    with pytest.raises(UvmsWbcError, match=r"thruster_lag"):
        Plant(robot, robot.neutral(), np.zeros(robot.nv), thruster_lag=lag)


def test_forward_dynamics_refuses_what_dynamics_refuses_and_overflowing_accelerations(robot):
    q, tau = robot.neutral(), np.zeros(robot.nv)
    for speed in (1e150, 1e154, 1e200):
        v = np.full(robot.nv, speed)
        with pytest.raises(NonFiniteError, match=r"dynamics"):
            robot.forward_dynamics(q, v, tau)
    with pytest.raises(NonFiniteError, match=r"forward_dynamics"):
        robot.forward_dynamics(q, np.zeros(robot.nv), np.full(robot.nv, 1e306))
    with pytest.raises(DTypeError, match=r"v"):
        robot.forward_dynamics(q, np.zeros(robot.nv) + 0j, tau)
    # a modest state still gives the answer of M a = tau - n
    v = np.linspace(-0.2, 0.2, robot.nv)
    M, n = robot.dynamics(q, v)
    np.testing.assert_allclose(M @ robot.forward_dynamics(q, v, tau), -n, atol=1e-9)


def test_allocate_refuses_an_overflowing_or_complex_wrench(robot):
    with pytest.raises(NonFiniteError, match=r"overflow"):
        robot.thrusters.allocate([1e308] * 6)
    with pytest.raises(DTypeError, match=r"wrench"):
        robot.thrusters.allocate(np.zeros(6) + 1j)


def test_velocity_controller_refuses_bad_gains_and_counts(robot):
    for kwargs, match in [
        ({"omega": -1.0}, "omega"),
        ({"omega_joints": float("nan")}, "omega_joints"),
        ({"kp": np.full(robot.nv, np.nan)}, "kp"),
        ({"ki": np.ones(3)}, "ki"),
        ({"model_every": 1.5}, "model_every"),
        ({"model_every": True}, "model_every"),
    ]:
        with pytest.raises(UvmsWbcError, match=match):
            VelocityController(robot, **kwargs)
    ctrl = VelocityController(robot)
    with pytest.raises(ParameterError, match=r"VelocityController.step: dt"):
        ctrl.step(robot.neutral(), np.zeros(robot.nv), np.zeros(robot.nv), 0.0)


def _stack():
    lev = {"a": Level.equality(np.eye(1, 2), 0.5, "a"), "b": Level.equality(np.eye(1, 2, 1), 0.25, "b")}
    return TransitionStack(["a"], n=2), lev


@pytest.mark.parametrize("index", [1.7, True, "0", None, np.float64(0.0)])
def test_a_stack_insertion_index_must_be_an_integer(index):
    stack, _ = _stack()
    with pytest.raises(UvmsWbcError, match=r"index"):
        stack.add("b", index, duration=1.0, t=0.0)


def test_time_may_not_go_backwards_inside_a_transition():
    stack, lev = _stack()
    stack.add("b", 1, duration=1.0, t=0.0)
    stack.step(0.0, lev)
    stack.step(0.5, lev)
    with pytest.raises(ParameterError, match=r"time must not go backwards"):
        stack.step(0.25, lev)
    out = stack.step(1.0, lev)  # the transition still ends: both levels met
    np.testing.assert_allclose(out.zeta, [0.5, 0.25], atol=1e-8)
    for t in (float("inf"), "1.0", None):
        with pytest.raises(UvmsWbcError, match=r"t"):
            stack.step(t, lev)


def test_foreign_errors_of_the_solvers_are_named_ones():
    from uvms_wbc.solvers import HierarchicalSolver, SolverOptions, solve_hierarchy
    from uvms_wbc.solvers.exceptions import SolverOptionError
    from uvms_wbc.solvers.qp_pool import QPPool

    lev = Level.equality(np.eye(1, 2), 0.5, "a")
    # a generator of levels is read once (it raised nanobind's "incompatible function arguments")
    np.testing.assert_allclose(solve_hierarchy(x for x in [lev]), [0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(HierarchicalSolver(2).solve(x for x in [lev]).zeta, [0.5, 0.0], atol=1e-12)
    with pytest.raises(ParameterError, match=r"levels must be a sequence"):
        solve_hierarchy(5)
    for bad in ({"damping": 10**400}, {"max_iter": 2**40}, {"max_iter": 1.5}, {"eps_abs": "1e-9"}):
        with pytest.raises(SolverOptionError):
            SolverOptions(**bad)
    with pytest.raises(ParameterError, match=r"QPPool: max_iter"):
        QPPool(1e-9, 1.5, 1e-6)
    for n in (True, 2.0, 10**7):
        with pytest.raises(ShapeError, match=r"n must be an integer"):
            HierarchicalSolver(n)
    for bound in (None, "x", 10**400):
        with pytest.raises(UvmsWbcError, match=r"lower"):
            Level(np.eye(1, 2), bound, 1.0)


class _Fixed:
    """A task whose level is ``zeta_i = target`` whatever the observation."""

    def __init__(self, name: str, i: int, target: float, n: int = 7) -> None:
        self.name = name
        self._level = Level.equality(np.eye(1, n, i), target, name)

    def level(self, obs, t):
        return self._level


@pytest.mark.parametrize("mode", ["hwbc", "cwbc", "owbc"])
def test_whole_body_controller_add_takes_an_integer_index_and_a_real_duration(mode):
    from uvms_wbc.control.whole_body import WholeBodyController

    tasks = {"a": _Fixed("a", 0, 1.0), "b": _Fixed("b", 1, 2.0)}
    weights = {"a": 1.0, "b": 1.0} if mode == "owbc" else None
    wbc = WholeBodyController(tasks, ["a"], mode, n=7, weights=weights)
    for index in (1.7, True, "1", -1):
        with pytest.raises(ParameterError, match=r"WholeBodyController.add: index"):
            wbc.add("b", index, t=0.0)
    for duration in (-1.0, float("nan"), "1"):
        with pytest.raises(UvmsWbcError, match=r"duration"):
            wbc.add("b", 1, t=0.0, duration=duration)
    wbc.add("b", np.int64(1), t=0.0, duration=0.0)  # a numpy integer is an index
    assert wbc._stack.final_names[-1] == "b"
