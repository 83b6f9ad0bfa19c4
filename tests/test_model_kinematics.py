"""End-effector placement and Jacobians against finite differences; configuration helpers."""

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state


def _fd_world_twist(robot, q, v, placement, h=1e-6):
    """Central difference of a placement along q (+) v t: linear velocity and angular velocity in I."""
    plus, minus = placement(robot.integrate(q, v, h)), placement(robot.integrate(q, v, -h))
    lin = (plus.translation - minus.translation) / (2 * h)
    ang = pin.log3(plus.rotation @ minus.rotation.T) / (2 * h)
    return np.concatenate([lin, ang])


@pytest.mark.parametrize("seed", range(8))
def test_ee_jacobian_matches_finite_differences(robot, seed):
    q, v = random_state(robot, np.random.default_rng(seed))
    fd = _fd_world_twist(robot, q, v, robot.ee_placement)
    analytic = robot.ee_jacobian(q) @ v
    assert np.linalg.norm(analytic - fd) <= 1e-6 * np.linalg.norm(fd)


@pytest.mark.parametrize("seed", range(4))
def test_local_ee_jacobian_is_the_world_one_rotated_into_e(robot, seed):
    q, v = random_state(robot, np.random.default_rng(seed))
    R = robot.ee_placement(q).rotation
    world = robot.ee_jacobian(q) @ v
    local = robot.ee_jacobian_local(q) @ v
    np.testing.assert_allclose(local, np.concatenate([R.T @ world[:3], R.T @ world[3:]]), atol=1e-12)


def test_tool_tip_jacobian_matches_finite_differences(robot):
    q, v = random_state(robot, np.random.default_rng(11))
    fd = _fd_world_twist(robot, q, v, robot.tool_placement)
    analytic = robot.frame_jacobian(q, robot.tool_frame) @ v
    assert np.linalg.norm(analytic - fd) <= 1e-6 * np.linalg.norm(fd)


def test_configuration_round_trips_through_the_pose_vector(robot):
    rng = np.random.default_rng(5)
    pos, rpy, joints = rng.normal(size=3), rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 6)
    eta = robot.pose_vector(robot.configuration(position=pos, rpy=rpy, joints=joints))
    np.testing.assert_allclose(eta, np.concatenate([pos, rpy, joints]), atol=1e-12)
    quat = pin.Quaternion(pin.rpy.rpyToMatrix(rpy))
    q2 = robot.configuration(position=pos, quaternion=[quat.w, quat.x, quat.y, quat.z], joints=joints)
    np.testing.assert_allclose(robot.pose_vector(q2), eta, atol=1e-12)


def test_integrate_and_difference_are_inverse(robot):
    q, v = random_state(robot, np.random.default_rng(2))
    q1 = robot.integrate(q, v, 0.1)
    np.testing.assert_allclose(robot.difference(q, q1), 0.1 * v, atol=1e-12)
    assert np.linalg.norm(q1[3:7]) == pytest.approx(1.0)


def test_body_velocity_is_the_papers_zeta(robot):
    """v[:3] is B's linear velocity in B: integrating a pure surge of a yawed vehicle moves it along its nose."""
    q = robot.configuration(rpy=[0.0, 0.0, np.pi / 2])
    v = np.zeros(robot.nv)
    v[0] = 1.0
    np.testing.assert_allclose(robot.integrate(q, v, 0.5)[:3], [0.0, 0.5, 0.0], atol=1e-12)
