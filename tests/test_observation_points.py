"""The kinematic observation's joint and point Jacobians (what the collision task reads) against finite
differences and Pinocchio, and its shared data: an older observation read after a newer one has used the
observer's data still gives its own state's kinematics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.model.obstacles import collision_model
from uvms_wbc.observation import KinematicObserver


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    q = robot.configuration(position=[0.2, -0.1, 2.0], rpy=rng.uniform(-0.3, 0.3, 3),
                            joints=rng.uniform(-0.8, 0.8, robot.n_joints))
    return q, rng.normal(size=robot.nv)


def _point_in_I(robot, q, joint, point_J):
    """The point fixed at ``point_J`` in joint ``joint``'s frame, in I at configuration ``q``."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    return data.oMi[joint].act(point_J)


@pytest.mark.parametrize("seed", range(3))
def test_a_body_points_jacobian_is_its_velocity_by_finite_differences(robot, seed):
    q, v = _state(robot, seed)
    obs = KinematicObserver(robot).observe(q, v)
    joint = robot.model.njoints - 2                          # a joint of the arm, with bodies above and below
    point_J = np.array([0.05, -0.03, 0.11])
    p = _point_in_I(robot, q, joint, point_J)
    h = 1e-6
    fd = (_point_in_I(robot, robot.integrate(q, v, h), joint, point_J)
          - _point_in_I(robot, robot.integrate(q, v, -h), joint, point_J)) / (2 * h)
    J = obs.point_jacobian(joint, p)
    assert J.shape == (3, robot.nv)
    np.testing.assert_allclose(J @ v, fd, rtol=1e-6, atol=1e-8)
    direction = np.array([0.3, -0.5, 0.81])
    np.testing.assert_allclose(obs.point_rate_row(joint, p, direction), direction @ J, rtol=1e-12, atol=1e-14)
    # the joint's own origin: its Jacobian's linear rows
    origin = _point_in_I(robot, q, joint, np.zeros(3))
    np.testing.assert_allclose(obs.point_jacobian(joint, origin), obs.joint_jacobian(joint)[:3], atol=1e-14)


def test_a_joint_jacobian_is_pinocchios_and_the_world_has_none(robot):
    q, v = _state(robot, 5)
    obs = KinematicObserver(robot).observe(q, v)
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    for joint in range(1, robot.model.njoints):
        expected = pin.getJointJacobian(robot.model, data, joint, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_array_equal(obs.joint_jacobian(joint), expected)
        assert obs.joint_jacobian(joint) is obs.joint_jacobian(joint)            # computed once, kept
    np.testing.assert_array_equal(obs.joint_jacobian(0), np.zeros((6, robot.nv)))
    np.testing.assert_array_equal(obs.point_rate_row(0, [1.0, 2.0, 3.0], [0.0, 0.0, 1.0]), np.zeros(robot.nv))


def test_geometry_is_placed_at_the_observations_configuration(robot):
    q, v = _state(robot, 2)
    gm = collision_model(robot)
    assert gm.ngeoms > 0
    gd = gm.createData()
    KinematicObserver(robot).observe(q, v).update_geometry(gm, gd)
    data, expected = robot.model.createData(), gm.createData()
    pin.updateGeometryPlacements(robot.model, data, gm, expected, q)
    for mine, theirs in zip(gd.oMg, expected.oMg, strict=True):
        np.testing.assert_allclose(mine.homogeneous, theirs.homogeneous, rtol=0, atol=1e-14)


def test_an_older_observation_read_after_a_newer_one_gives_its_own_kinematics(robot):
    observer = KinematicObserver(robot)
    (q1, v1), (q2, v2) = _state(robot, 0), _state(robot, 1)
    first = observer.observe(q1, v1)
    second = observer.observe(q2, v2)                # the observer's data now hold q2's kinematics
    fid = robot.ee_frame_id
    np.testing.assert_allclose(first.placement(fid).homogeneous, robot.frame_placement(q1, fid).homogeneous,
                               rtol=0, atol=1e-14)
    np.testing.assert_allclose(first.jacobian(fid), robot.frame_jacobian(q1, fid), rtol=0, atol=1e-14)
    np.testing.assert_allclose(second.placement(fid).homogeneous, robot.frame_placement(q2, fid).homogeneous,
                               rtol=0, atol=1e-14)      # and the newer one after the older was read again
    np.testing.assert_allclose(second.jacobian(fid), robot.frame_jacobian(q2, fid), rtol=0, atol=1e-14)
    j = robot.model.njoints - 1
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q1)
    np.testing.assert_allclose(first.joint_jacobian(j), pin.getJointJacobian(robot.model, data, j,
                               pin.LOCAL_WORLD_ALIGNED), rtol=0, atol=1e-14)
