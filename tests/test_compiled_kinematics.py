"""The observation's kinematics in one compiled call (:func:`uvms_wbc._sim.kinematic_view`, behind
:class:`~uvms_wbc.observation.KinematicObservation`) against Pinocchio's Python functions: the same bits for
the pose, the end-effector's and tool's placements and Jacobians; any other frame read from Pinocchio as before;
bad arguments named."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state

from uvms_wbc import _sim
from uvms_wbc.exceptions import NonFiniteError, ParameterError, QuaternionNormError, ShapeError
from uvms_wbc.observation import KinematicObserver


def _python_frames(robot, q, fid):
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacement(robot.model, data, fid)
    return (data.oMf[fid].copy(), pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL_WORLD_ALIGNED),
            pin.getFrameJacobian(robot.model, data, fid, pin.LOCAL))


def test_the_compiled_frames_and_pose_are_pinocchios_bits(robot):
    rng = np.random.default_rng(21)
    observer = KinematicObserver(robot)
    assert observer.frames == (robot.ee_frame_id, robot.tool_frame_id)
    for _ in range(50):
        q, v = random_state(robot, rng)
        obs = observer.observe(q, v)
        np.testing.assert_array_equal(obs.eta, robot._pose_vector(q))
        for fid in observer.frames:
            M, J_world, J_local = _python_frames(robot, q, fid)
            np.testing.assert_array_equal(obs.rotation(fid), M.rotation)
            np.testing.assert_array_equal(obs.position(fid), M.translation)
            np.testing.assert_array_equal(obs.placement(fid).homogeneous, M.homogeneous)
            quat = pin.Quaternion(M.rotation)
            np.testing.assert_array_equal(obs.quaternion(fid), [quat.w, quat.x, quat.y, quat.z])
            np.testing.assert_array_equal(obs.jacobian(fid), J_world)
            assert not obs.jacobian(fid).flags.writeable
            if fid == robot.ee_frame_id:
                np.testing.assert_array_equal(obs.J_m_E, J_local)


def test_another_frame_is_read_from_pinocchio_after_the_compiled_call(robot):
    """A frame the compiled call does not give (a link of the arm) comes from the observer's own data, computed
    on first use: right also after a newer observation used that data."""
    rng = np.random.default_rng(4)
    observer = KinematicObserver(robot)
    fid = next(i for i, f in enumerate(robot.model.frames) if i not in observer.frames and f.parentJoint > 3)
    q1, v1 = random_state(robot, rng)
    q2, v2 = random_state(robot, rng)
    first, second = observer.observe(q1, v1), observer.observe(q2, v2)
    for obs, q in ((second, q2), (first, q1)):
        M, J_world, J_local = _python_frames(robot, q, fid)
        np.testing.assert_array_equal(obs.placement(fid).homogeneous, M.homogeneous)
        np.testing.assert_array_equal(obs.rotation(fid), M.rotation)
        quat = pin.Quaternion(M.rotation)
        np.testing.assert_array_equal(obs.quaternion(fid), [quat.w, quat.x, quat.y, quat.z])
        np.testing.assert_array_equal(obs.jacobian(fid), J_world)
        np.testing.assert_array_equal(obs.local_jacobian(fid), J_local)


def test_kinematic_view_names_bad_arguments(robot):
    core = robot._core_dynamics()
    q = robot.neutral()
    with pytest.raises(ShapeError, match="q"):
        _sim.kinematic_view(core, q[:-1], [robot.ee_frame_id], -1)
    bad = q.copy()
    bad[0] = np.nan
    with pytest.raises(NonFiniteError, match="q"):
        _sim.kinematic_view(core, bad, [robot.ee_frame_id], -1)
    with pytest.raises(ParameterError, match="frame id"):
        _sim.kinematic_view(core, q, [robot.model.nframes], -1)
    with pytest.raises(ParameterError, match="frame id"):
        _sim.kinematic_view(core, q, [-1], -1)
    values = np.frombuffer(_sim.kinematic_view(core, q, [robot.ee_frame_id, 0], 0))
    assert values.size == robot.nv + 2 * (16 + 6 * robot.nv) + 6 * robot.nv    # frame 0 with its LOCAL one
    np.testing.assert_array_equal(values[-12 * robot.nv:-6 * robot.nv], 0.0)   # the world frame: no motion


def test_pose_vectors_are_each_rows_pose_vector_and_name_bad_rows(robot):
    rng = np.random.default_rng(9)
    qs = np.array([random_state(robot, rng)[0] for _ in range(40)])
    np.testing.assert_array_equal(robot.pose_vectors(qs), np.array([robot.pose_vector(q) for q in qs]))
    assert robot.pose_vectors(qs[:0]).shape == (0, robot.nv)
    with pytest.raises(ShapeError, match="qs"):
        robot.pose_vectors(qs[:, :-1])
    bad = qs.copy()
    bad[3, 0] = np.inf
    with pytest.raises(NonFiniteError, match="qs"):
        robot.pose_vectors(bad)
    bad = qs.copy()
    bad[5, 3:7] *= 1.1
    with pytest.raises(QuaternionNormError, match=r"qs\[5"):
        robot.pose_vectors(bad)
