"""Thrust map and allocation within thrust limits."""

import numpy as np
import pytest
import qpsolvers

from uvms_wbc.model import ThrusterSet
from uvms_wbc.model.parameters import ThrusterLayout


def test_thrust_map_has_full_rank(robot):
    assert robot.thrusters.matrix.shape == (6, 6)
    assert robot.thrusters.rank == 6
    assert np.linalg.cond(robot.thrusters.matrix) < 100.0


def test_thrust_map_columns_are_force_and_moment(robot):
    t = robot.thrusters
    for k in range(t.count):
        u = np.zeros(t.count)
        u[k] = 1.0
        d, p = t.layout.directions[k], t.layout.positions[k]
        np.testing.assert_allclose(t.wrench(u), np.concatenate([d, np.cross(p, d)]))


def test_feasible_wrench_is_reproduced_exactly(robot):
    wrench = np.array([50.0, -20.0, 30.0, 5.0, -8.0, 12.0])
    alloc = robot.thrusters.allocate(wrench)
    np.testing.assert_allclose(alloc.wrench, wrench, atol=1e-9)
    np.testing.assert_allclose(robot.thrusters.matrix @ alloc.thrust, wrench, atol=1e-9)
    assert not alloc.any_saturated and alloc.error < 1e-9


def test_infeasible_wrench_is_saturated_and_reported(robot):
    t = robot.thrusters
    wrench = np.array([2000.0, 0.0, 0.0, 0.0, 0.0, 300.0])
    alloc = t.allocate(wrench)
    assert alloc.any_saturated
    assert np.all(alloc.thrust <= t.max_thrust + 1e-9) and np.all(alloc.thrust >= t.min_thrust - 1e-9)
    assert alloc.error > 100.0
    # the answer is the bounded least-squares optimum: compare with an independent QP solver
    B = t.matrix
    ref = qpsolvers.solve_ls(B, wrench, lb=t.min_thrust, ub=t.max_thrust, solver="quadprog")
    assert np.linalg.norm(B @ alloc.thrust - wrench) == pytest.approx(np.linalg.norm(B @ ref - wrench),
                                                                      rel=1e-6)


def test_axis_capability_is_the_exact_single_axis_limit(robot):
    t = robot.thrusters
    caps = t.axis_capability()
    for i in range(6):
        e = np.zeros(6)
        e[i] = caps[i]
        assert not t.allocate(0.999 * e).any_saturated
        assert t.allocate(1.01 * e).any_saturated
    np.testing.assert_allclose(robot.bounds.effort_upper[:6], caps)


def test_an_underactuated_layout_reports_its_rank():
    layout = ThrusterLayout(("a", "b"), np.zeros((2, 3)), np.eye(3)[:2], -np.ones(2), np.ones(2))
    t = ThrusterSet(layout)
    assert t.rank == 2
    alloc = t.allocate(np.array([0.5, 0.5, 1.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(alloc.thrust, [0.5, 0.5], atol=1e-6)
    assert alloc.error == pytest.approx(1.0, abs=1e-6)


def test_unactuated_directions_span_the_left_null_space():
    from uvms_wbc.model.thrusters import unactuated_directions

    rng = np.random.default_rng(3)
    # four thrusters: surge, sway, heave and yaw only (roll and pitch cannot be produced)
    B = np.zeros((6, 4))
    B[[0, 1, 2, 5], [0, 1, 2, 3]] = [1.0, 2.0, 3.0, 0.5]
    B = B @ rng.normal(size=(4, 4))            # mix the columns: same range
    U = unactuated_directions(B)
    assert U.shape == (6, 2)
    np.testing.assert_allclose(U.T @ U, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(U.T @ B, 0.0, atol=1e-12)
    # the basis spans exactly roll and pitch
    P = U @ U.T
    np.testing.assert_allclose(P[3:5, 3:5], np.eye(2), atol=1e-12)
    assert np.abs(P[[0, 1, 2, 5]]).max() < 1e-12
    assert unactuated_directions(rng.normal(size=(6, 8))).shape == (6, 0)


def test_paper_vehicle_is_fully_actuated(robot):
    assert robot.thrusters.unactuated_basis.shape == (6, 0)
