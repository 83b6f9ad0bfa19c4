"""The compiled modules check their arguments before they size a buffer or index one: sizes a caller can pass
(0 x 0, -1, 10**12 steps), ids past the model's frames, NaN/Inf and out-of-range scalars raise the package's
named errors (translated from the C++ ones of cpp/errors.hpp), never abort, hang or read past a buffer."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc import _core, _sim
from uvms_wbc.control.velocity_controller import VelocityController
from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError, UvmsWbcError
from uvms_wbc.sim.plant import Plant


@pytest.fixture(scope="module")
def plant(robot):
    return Plant(robot, robot.neutral(), np.zeros(robot.nv), thruster_lag=0.05)


@pytest.fixture(scope="module")
def loop(robot, plant):
    ctrl = VelocityController(robot)
    return _sim.InnerLoop(plant.core, ctrl.core, 1e-3, 1, 10, 0.0, 0.0), ctrl


def _box_lsq(**changes):
    args = {
        "A": np.eye(2),
        "b": np.array([2.0, -0.5]),
        "lower": -np.ones(2),
        "upper": np.ones(2),
        "tol": 1e-12,
        "max_iter": 50,
    }
    args.update(changes)
    return _sim.bounded_least_squares(**args)


def test_bvls_solves_a_box_problem_by_hand_and_refuses_empty_and_bad_problems():
    x, status, _, _ = _box_lsq()
    np.testing.assert_allclose(x, [1.0, -0.5], atol=1e-12)  # identity A: the clip of b to the box
    assert status in (1, 2)
    for changes, error in [
        ({"A": np.zeros((0, 0)), "b": np.zeros(0), "lower": np.zeros(0), "upper": np.zeros(0)}, ShapeError),
        ({"A": np.zeros((2, 0)), "lower": np.zeros(0), "upper": np.zeros(0)}, ShapeError),
        ({"b": np.zeros(3)}, ShapeError),
        ({"max_iter": -1}, ParameterError),
        ({"max_iter": 0}, ParameterError),
        ({"tol": float("nan")}, ParameterError),
        ({"tol": -1.0}, ParameterError),
        ({"A": np.array([[np.nan, 0.0], [0.0, 1.0]])}, NonFiniteError),
        ({"b": np.array([np.inf, 0.0])}, NonFiniteError),
        ({"lower": np.array([np.nan, -1.0])}, NonFiniteError),
        ({"lower": np.ones(2)}, ParameterError),
    ]:
        with pytest.raises(error, match=r"bounded_least_squares"):
            _box_lsq(**changes)


@pytest.mark.parametrize("sizes", [(-1, 0, 0), (2, -1, 0), (2, 0, -1), (2, 3, 1), (100_000, 0, 0), (10, 0, 10**8)])
def test_level_qp_refuses_negative_inconsistent_and_huge_sizes(sizes):
    with pytest.raises(UvmsWbcError, match=r"LevelQP"):
        _core.LevelQP(*sizes, 1e-9, 10)


def test_level_qp_refuses_bad_settings_and_still_solves_a_small_qp():
    for eps, it in [(float("nan"), 10), (-1.0, 10), (1e-9, 0), (1e-9, -5)]:
        with pytest.raises(ParameterError, match=r"LevelQP"):
            _core.LevelQP(2, 0, 0, eps, it)
    qp = _core.LevelQP(2, 0, 0, 1e-10, 100)
    qp.H[:] = np.diag([2.0, 4.0])
    qp.g[:] = [-2.0, -4.0]  # min x^2 - 2x + 2 y^2 - 4 y: x = y = 1
    x, _, _ = qp.run()
    np.testing.assert_allclose(x, [1.0, 1.0], atol=1e-8)


def test_dynamics_checks_sizes_values_and_frame_ids(robot):
    dyn = robot._core_dynamics()
    q, v = robot.neutral(), np.zeros(robot.nv)
    with pytest.raises(ShapeError, match=r"Dynamics.compute: q"):
        dyn.compute(q[:-1], v)
    with pytest.raises(NonFiniteError, match=r"Dynamics.compute: v holds NaN at index 3"):
        dyn.compute(q, np.where(np.arange(robot.nv) == 3, np.nan, 0.0))
    for fid in (-1, robot.model.nframes, 999, 2**31 - 1):
        with pytest.raises(ParameterError, match=r"frame id"):
            dyn.frame(q, fid)
    with pytest.raises(ShapeError, match=r"Dynamics.pose: q"):
        dyn.pose(np.zeros(3))


def test_allocator_refuses_nan_and_an_overflowing_wrench_and_allocates_a_small_one(robot):
    alloc = robot.thrusters.compiled
    with pytest.raises(NonFiniteError, match=r"wrench holds NaN"):
        alloc.allocate(np.full(6, np.nan))
    with pytest.raises(NonFiniteError, match=r"overflow"):
        alloc.allocate(np.full(6, 1e308))
    w = np.array([5.0, -3.0, 2.0, 0.5, -0.2, 0.1])
    u, sat, ok = alloc.allocate(w)
    assert ok and not sat.any()
    np.testing.assert_allclose(robot.thrusters.matrix @ u, w, atol=1e-9)  # within limits: exact
    B = robot.thrusters.matrix
    with pytest.raises(ParameterError, match=r"max_iter"):
        _sim.Allocator(B, np.linalg.pinv(B), -np.ones(6), np.ones(6), 1e-6, 1e-6, 1e-9, 0)
    with pytest.raises(ShapeError, match=r"Allocator"):
        _sim.Allocator(B[:, :0], np.zeros((0, 6)), np.zeros(0), np.zeros(0), 1e-6, 1e-6, 1e-9, 10)


def test_compiled_plant_step_refuses_bad_steps_and_keeps_its_state(robot, plant):
    core = plant.core
    q0, v0 = core.q, core.v
    for dt in (0.0, -1.0, float("nan"), float("inf"), 1e6):
        with pytest.raises(ParameterError, match=r"Plant.step: dt"):
            core.step(np.zeros(robot.nv), np.zeros(6), dt)
    with pytest.raises(NonFiniteError, match=r"Plant.step: tau holds Inf at index 0"):
        core.step(np.r_[np.inf, np.zeros(robot.nv - 1)], np.zeros(6), 1e-3)
    with pytest.raises(ShapeError, match=r"Plant.step: tau"):
        core.step(np.zeros(robot.nv + 1), np.zeros(6), 1e-3)
    # finite but far too large: the step's state overflows, is put back, and the error names the channel
    with pytest.raises(NonFiniteError, match=r"Plant.step \(dt = 0.001 s\): the velocity became non-finite"):
        core.step(np.full(robot.nv, 1e308), np.zeros(6), 1e-3)
    np.testing.assert_array_equal(core.q, q0)
    np.testing.assert_array_equal(core.v, v0)
    with pytest.raises(NonFiniteError, match=r"Plant.tau_v"):
        core.tau_v = np.full(6, np.nan)
    with pytest.raises(ParameterError, match=r"stiffness"):
        core.set_contact(True, np.zeros(3), np.array([1.0, 0, 0]), -1.0, 0.0)


def test_compiled_plant_construction_checks_lag_state_and_frames(robot, plant):
    dyn, q, v = plant.dynamics, robot.neutral(), np.zeros(robot.nv)
    for lag in (float("nan"), -5.0, float("inf")):
        with pytest.raises(ParameterError, match=r"thruster_lag"):
            _sim.Plant(dyn, robot.ee_frame_id, -1, q, v, 0, lag)
    with pytest.raises(ParameterError, match=r"ee_frame"):
        _sim.Plant(dyn, 999, -1, q, v, 0, 0.0)
    with pytest.raises(ParameterError, match=r"tool_frame"):
        _sim.Plant(dyn, robot.ee_frame_id, -7, q, v, 0, 0.0)
    with pytest.raises(NonFiniteError, match=r"Plant: q"):
        _sim.Plant(dyn, robot.ee_frame_id, -1, np.full(robot.nq, np.nan), v, 0, 0.0)


def test_inner_loop_refuses_a_huge_or_backward_step_count_at_once(robot, loop):
    lp, _ = loop
    zeta = np.zeros(robot.nv)
    for k0, k1, total in [(0, 10**12, 10**12), (5, 4, 10), (-1, 3, 10), (0, 3, 2)]:
        with pytest.raises(ParameterError, match=r"InnerLoop.advance"):
            lp.advance(k0, k1, total, zeta, np.zeros(0))
    with pytest.raises(ShapeError, match=r"zeta_ref"):
        lp.advance(0, 1, 1, np.zeros(3), np.zeros(0))
    with pytest.raises(NonFiniteError, match=r"zeta_ref"):
        lp.advance(0, 1, 1, np.full(robot.nv, np.nan), np.zeros(0))
    with pytest.raises(ParameterError, match=r"alpha"):
        lp.set_sensor(True, 1.0, True, 1.5)
    out = lp.advance(0, 20, 20, zeta, np.zeros(0))  # a good call still runs: 20 steps, rows at 0 and 10
    assert out["status"] == 0 and out["next_step"] == 20 and out["steps"] == [0, 10]


def test_inner_loop_and_controller_construction_check_their_settings(robot, plant, loop):
    _, ctrl = loop
    for args in [(0.0, 1, 1), (float("nan"), 1, 1), (1e-3, 0, 1), (1e-3, 1, -2)]:
        with pytest.raises(ParameterError, match=r"InnerLoop"):
            _sim.InnerLoop(plant.core, ctrl.core, *args, 0.0, 0.0)
    with pytest.raises(ParameterError, match=r"VelocityController.step: dt"):
        ctrl.core.step(robot.neutral(), np.zeros(robot.nv), np.zeros(robot.nv), -1e-3)
    with pytest.raises(ShapeError, match=r"VelocityController.step: q"):
        ctrl.core.step(np.zeros(3), np.zeros(robot.nv), np.zeros(robot.nv), 1e-3)
    with pytest.raises(ShapeError, match=r"VelocityController.integral"):
        ctrl.core.integral = np.zeros(2)


def test_level_residuals_take_any_iterable_and_name_a_bad_level():
    class Lev:
        def __init__(self, J, lo, hi):
            self.J, self.lower, self.upper = J, lo, hi

    levels = (Lev(np.eye(1, 2), np.array([0.0]), np.array([0.5])) for _ in range(2))  # a generator
    r = _sim.level_residuals(levels, np.array([2.0, 0.0]))
    np.testing.assert_allclose(r, [1.5, 1.5])  # J zeta = 2, clipped to 0.5: |w| = 1.5
    with pytest.raises(ShapeError, match=r"level 0"):
        _sim.level_residuals([Lev(np.eye(1, 3), np.zeros(1), np.zeros(1))], np.zeros(2))
    with pytest.raises(ShapeError, match=r"level 0"):
        _sim.level_residuals([Lev("J", np.zeros(1), np.zeros(1))], np.zeros(2))
    with pytest.raises(NonFiniteError, match=r"zeta"):
        _sim.level_residuals([], np.array([np.nan]))
