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
    # the vehicle's effort bounds are these limits: each the largest c with B u = c e_i, u within the limits,
    # found here by a linear program instead of the closed form axis_capability uses (also on a set built
    # here, so the capability is computed in the test and not only when the robot was loaded)
    from scipy.optimize import linprog

    fresh = ThrusterSet(t.layout).axis_capability()
    for i in range(6):
        e = np.zeros(6)
        e[i] = 1.0
        cost = np.zeros(t.count + 1)
        cost[-1] = -1.0                                      # maximise c over (u, c)
        lp = linprog(cost, A_eq=np.column_stack([t.matrix, -e]), b_eq=np.zeros(6),
                     bounds=[*zip(t.min_thrust, t.max_thrust, strict=True), (0, None)])
        assert lp.status == 0
        assert robot.bounds.effort_upper[i] == pytest.approx(lp.x[-1], rel=1e-7)
        assert robot.bounds.effort_lower[i] == pytest.approx(-lp.x[-1], rel=1e-7)   # symmetric limits
        assert fresh[i] == pytest.approx(lp.x[-1], rel=1e-7)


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


@pytest.mark.parametrize("scale", [0.2, 0.4, 5.0, 10.0])
def test_delivered_wrench_is_b_u_and_the_bounded_least_squares_optimum(robot, scale):
    """Saturated or not, the reported wrench is what the commands produce (B u), the commands respect their
    limits, and they satisfy the optimality conditions of min ||B u - tau||^2 on the box: the gradient
    B^T (B u - tau) vanishes on free thrusters, is <= 0 at an upper limit and >= 0 at a lower one."""
    t = robot.thrusters
    rng = np.random.default_rng(int(scale * 10))
    saturated = []
    for _ in range(5):
        tau = scale * rng.normal(size=6) * np.array([150.0, 150.0, 150.0, 40.0, 40.0, 40.0])
        alloc = t.allocate(tau)
        np.testing.assert_allclose(alloc.wrench, t.matrix @ alloc.thrust, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(alloc.requested, tau)
        assert alloc.error == pytest.approx(np.linalg.norm(t.matrix @ alloc.thrust - tau), abs=1e-9)
        assert np.all(alloc.thrust <= t.max_thrust + 1e-9) and np.all(alloc.thrust >= t.min_thrust - 1e-9)
        grad = t.matrix.T @ (t.matrix @ alloc.thrust - tau)
        tol = 1e-5 * (1.0 + np.linalg.norm(tau))
        at_hi = alloc.thrust >= t.max_thrust - 1e-6
        at_lo = alloc.thrust <= t.min_thrust + 1e-6
        free = ~(at_hi | at_lo)
        assert np.all(np.abs(grad[free]) <= tol)
        assert np.all(grad[at_hi] <= tol) and np.all(grad[at_lo] >= -tol)
        np.testing.assert_array_equal(alloc.saturated, at_hi | at_lo)
        if not alloc.any_saturated:
            assert alloc.error < 1e-6
        saturated.append(alloc.any_saturated)
    assert any(saturated) == (scale >= 5.0)          # the small requests are met, the large ones not all


def test_thrust_of_the_wrong_size_is_named(robot):
    from uvms_wbc.exceptions import ShapeError

    with pytest.raises(ShapeError, match=r"thrust.*6"):
        robot.thrusters.wrench(np.zeros(5))


def test_saturation_flags_are_booleans_on_both_paths(robot):
    t = robot.thrusters
    assert t.allocate(np.zeros(6)).saturated.dtype == bool
    assert t.allocate(np.array([5000.0, 0, 0, 0, 0, 0])).saturated.dtype == bool


def test_seven_thrusters_of_rank_six_allocate_through_the_qp():
    rng = np.random.default_rng(8)
    directions = rng.normal(size=(7, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    layout = ThrusterLayout(tuple(f"t{k}" for k in range(7)), rng.uniform(-0.5, 0.5, (7, 3)), directions,
                            -100.0 * np.ones(7), 100.0 * np.ones(7))
    t = ThrusterSet(layout)
    assert t.count == 7 and t.rank == 6 and t.names == layout.names and t.layout is layout
    assert t.unactuated_basis.shape == (6, 0)
    tau = np.array([10.0, -5.0, 3.0, 1.0, 0.5, -0.2])
    alloc = t.allocate(tau)
    np.testing.assert_allclose(t.matrix @ alloc.thrust, tau, atol=1e-6)


def test_the_rank_of_a_thrust_map_is_relative_to_its_largest_singular_value():
    from uvms_wbc.exceptions import ThrusterAllocationError
    from uvms_wbc.model.thrusters import unactuated_directions

    B = np.diag([1e6, 1e6, 1e6, 1e6, 1e6, 1e-4])          # 1e-10 of the largest: numerically zero
    U = unactuated_directions(B)
    assert U.shape == (6, 1) and abs(U[5, 0]) == pytest.approx(1.0)
    assert unactuated_directions(np.diag([1e-6] * 5 + [1e-12])).shape == (6, 1)   # below 1e-9 absolute
    assert unactuated_directions(np.diag([1e-6] * 6)).shape == (6, 0)
    with pytest.raises(ThrusterAllocationError, match=r"\(6, k\)"):
        unactuated_directions(np.zeros((5, 6)))
    with pytest.raises(ThrusterAllocationError, match=r"\(6, k\)"):
        unactuated_directions(np.zeros(6))


def test_axis_capability_with_asymmetric_limits_is_the_weaker_direction(robot):
    """Thrusters that push 100 N one way and 40 N the other (alternately): along each axis the capability is the smaller
    of the largest +c and the largest -c with B u = c e_i within the limits (two linear programs)."""
    from scipy.optimize import linprog

    lay = robot.thrusters.layout
    t = ThrusterSet(ThrusterLayout(lay.names, lay.positions, lay.directions, np.array([-40.0, -100.0] * 3),
                                 np.array([100.0, 40.0] * 3)))
    caps = t.axis_capability()
    for i in range(6):
        e = np.zeros(6)
        e[i] = 1.0
        best = []
        for sign in (1.0, -1.0):
            cost = np.zeros(7)
            cost[-1] = -1.0
            lp = linprog(cost, A_eq=np.column_stack([t.matrix, -sign * e]), b_eq=np.zeros(6),
                         bounds=[*zip(t.min_thrust, t.max_thrust, strict=True), (0, None)])
            best.append(lp.x[-1])
        assert caps[i] == pytest.approx(min(best), rel=1e-7)
