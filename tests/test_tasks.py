"""Each task's Jacobian against finite differences of its task variable, and its reference law."""

import copy
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import ShapeError
from uvms_wbc.scene import Scene
from uvms_wbc.tasks import (
    FieldOfViewTask,
    JointLimitsTask,
    NormalForceTask,
    NormalMomentTask,
    OrientationTask,
    TangentialMomentsTask,
    VehicleAttitudeTask,
    quaternion_error,
)

Q_REF = np.array([np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0])


@pytest.fixture(scope="module")
def scene(robot):
    return Scene.default(robot)


def _state(scene, seed):
    rng = np.random.default_rng(seed)
    q = scene.robot.integrate(scene.initial_configuration(), rng.normal(size=12), 0.03)
    return q, rng.normal(size=12)


def _fd(f, robot, q, v, h=1e-6):
    return (f(robot.integrate(q, v, h)) - f(robot.integrate(q, v, -h))) / (2 * h)


@pytest.mark.parametrize("seed", range(4))
def test_orientation_jacobian_is_the_angular_velocity_in_i(scene, seed):
    q, v = _state(scene, seed)
    obs = scene.observe(q, v)
    J = OrientationTask(Q_REF).compute_jacobian(obs)
    R = lambda qq: scene.robot.ee_placement(qq).rotation  # noqa: E731
    h = 1e-6
    fd = pin.log3(R(scene.robot.integrate(q, v, h)) @ R(scene.robot.integrate(q, v, -h)).T) / (2 * h)
    np.testing.assert_allclose(J @ v, fd, rtol=1e-6, atol=1e-8)


def test_quaternion_error_is_zero_at_the_reference_and_sign_invariant():
    R = pin.Quaternion(Q_REF[0], *Q_REF[1:]).toRotationMatrix()
    np.testing.assert_allclose(quaternion_error(Q_REF, R), 0.0, atol=1e-15)
    np.testing.assert_allclose(quaternion_error(-Q_REF, R), 0.0, atol=1e-15)
    # 30 deg about y away: error 2 sin(15 deg) about y, pointing back to the reference
    R30 = pin.exp3(np.array([0.0, np.radians(30.0), 0.0])) @ R
    np.testing.assert_allclose(quaternion_error(Q_REF, R30), [0.0, -2 * np.sin(np.radians(15)), 0.0], atol=1e-12)
    np.testing.assert_allclose(quaternion_error(-Q_REF, R30), quaternion_error(Q_REF, R30), atol=1e-15)


@pytest.mark.parametrize("seed", range(3))
def test_attitude_jacobian_matches_euler_rates(scene, seed):
    q, v = _state(scene, seed)
    q = scene.robot.configuration(position=q[:3], rpy=[0.1, -0.15, 0.05], joints=scene.robot.joint_angles(q))
    obs = scene.observe(q, v)
    J = VehicleAttitudeTask().compute_jacobian(obs)
    fd = _fd(lambda qq: scene.robot.pose_vector(qq)[3:5], scene.robot, q, v)
    np.testing.assert_allclose(J @ v, fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_moment_and_force_tasks_use_the_rows_of_j_sa(scene, seed):
    q, v = _state(scene, seed)
    obs = scene.observe(q, v)
    fd = _fd(scene.features, scene.robot, q, v)
    np.testing.assert_allclose(TangentialMomentsTask([0.86, 0.74]).compute_jacobian(obs) @ v, fd[:2], rtol=1e-6)
    np.testing.assert_allclose(NormalMomentTask(0.3516).compute_jacobian(obs) @ v, fd[2:], rtol=1e-6)
    np.testing.assert_allclose(NormalForceTask(10.0).compute_jacobian(obs) @ v, fd[2:], rtol=1e-6)


def _tip_depth(scene, q):
    """How far the tool tip is past the wall plane along its normal [m] (independent of the task code)."""
    r = scene.robot
    pin.framesForwardKinematics(r.model, r.data, q)
    return float(scene.contact.normal_I @ r.data.oMf[r.tool_frame_id].translation - scene.contact.x_e)


@pytest.mark.parametrize("seed", range(3))
def test_tool_force_row_is_minus_the_tip_rate_into_the_wall(scene, seed):
    q, v = _state(scene, seed)
    obs = scene.observe(q, v)
    fd = _fd(lambda qq: _tip_depth(scene, qq), scene.robot, q, v)
    J = NormalForceTask(10.0, row="tool").compute_jacobian(obs)
    assert J.shape == (1, 12)
    np.testing.assert_allclose(J @ v, [-fd], rtol=1e-6)


def test_the_two_force_rows_agree_for_a_translation_and_differ_for_a_rotation(scene):
    """Facing the wall, moving the vehicle along the normal changes a_n and the tip depth alike; turning E
    about the camera's centre leaves a_n alone but swings the tip (the camera sits beside the tool)."""
    q = scene.initial_configuration()
    obs = scene.observe(q, np.zeros(12))
    paper, tool = (NormalForceTask(10.0, row=r).compute_jacobian(obs) for r in ("a_n", "tool"))
    R_I_B = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    along_normal = np.concatenate([R_I_B.T @ scene.contact.normal_I, np.zeros(9)])   # B's linear velocity
    np.testing.assert_allclose(paper @ along_normal, tool @ along_normal, rtol=1e-3)
    T_I_C = obs.T_I_C
    w_I = np.cross(scene.contact.normal_I, T_I_C.translation - obs.T_I_E.translation)
    w_I /= np.linalg.norm(w_I)
    # the E twist (in I, about E's origin) of a rotation w_I about the camera centre
    twist = np.concatenate([np.cross(w_I, obs.T_I_E.translation - T_I_C.translation), w_I])
    zeta = np.linalg.lstsq(obs.J_m_I, twist, rcond=None)[0]
    np.testing.assert_allclose(obs.J_m_I @ zeta, twist, atol=1e-9)
    assert abs(paper @ zeta) < 1e-9 < 1e-2 < abs(tool @ zeta)


def test_an_unknown_force_row_is_named():
    with pytest.raises(ValueError, match="unknown force row 'tip'"):
        NormalForceTask(10.0, row="tip")


def test_fov_jacobian_matches_finite_differences_of_the_image_points(scene):
    q, v = _state(scene, 5)
    task = FieldOfViewTask(scene.camera)
    fd = _fd(lambda qq: scene.observe(qq, v).image_xy.reshape(-1), scene.robot, q, v)
    np.testing.assert_allclose(task.compute_jacobian(scene.observe(q, v)) @ v, fd, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("make", [
    lambda sc: OrientationTask(Q_REF),
    lambda sc: TangentialMomentsTask([0.86, 0.74]),
    lambda sc: NormalMomentTask(0.3516),
    lambda sc: VehicleAttitudeTask((0.1, -0.1)),
])
def test_following_the_reference_law_reduces_the_error(scene, make):
    """zeta solving J zeta = lambda e (least norm) for a short time shrinks ||e|| at rate ~ lambda."""
    task = make(scene)
    q = scene.initial_configuration()
    obs = scene.observe(q, np.zeros(12))
    e0 = np.linalg.norm(task.compute_error(obs, 0.0))
    dt = 0.01
    for _ in range(10):
        level = task.level(obs, 0.0)
        zeta = np.linalg.pinv(level.J) @ level.lower
        q = scene.robot.integrate(q, zeta, dt)
        obs = scene.observe(q, np.zeros(12))
    e1 = np.linalg.norm(task.compute_error(obs, 0.0))
    assert e1 == pytest.approx(e0 * np.exp(-task.gain * 0.1), rel=0.05)


def test_force_task_presses_when_the_force_is_too_low(scene):
    q = scene.initial_configuration()
    task = NormalForceTask(10.0)
    low, _ = task.bounds(scene.observe(q, np.zeros(12), force=4.0), 0.0)
    high, _ = task.bounds(scene.observe(q, np.zeros(12), force=13.0), 0.0)
    assert low[0] == pytest.approx(-0.0036 * 6.0)       # a_n must fall: move towards the wall
    assert high[0] == pytest.approx(0.0036 * 3.0)


def test_fov_bounds_hold_points_inside_the_buffer(scene):
    task = FieldOfViewTask(scene.camera, buffer=0.1)
    obs = scene.observe(scene.initial_configuration(), np.zeros(12))
    lower, upper = task.bounds(obs, 0.0)
    assert np.all(lower < 0.0) and np.all(upper > 0.0)          # inside: the rows do not bind at zeta = 0
    x_lo = scene.camera.normalized_bounds[0]
    fake = copy.copy(obs)
    fake.image_xy = np.array([[x_lo + 0.05, 0.0]] * 4)
    lower, _ = task.bounds(fake, 0.0)
    assert lower[0] == pytest.approx(0.05)                       # in the buffer: pushed back inwards


def test_joint_limit_bounds_tighten_near_a_limit(scene):
    robot = scene.robot
    task = JointLimitsTask(robot.bounds)
    joints = robot.joint_angles(scene.initial_configuration())
    joints[1] = robot.bounds.pose_upper[7] - 0.02
    obs = SimpleNamespace(joint_angles=joints, v=np.zeros(12))   # only what it reads
    lower, upper = task.bounds(obs, 0.0)
    np.testing.assert_array_equal(task.compute_jacobian(obs)[:, 6:], np.eye(6))
    assert upper[1] < 0.0 and lower[1] <= upper[1]                # past the buffer: must move back
    # far from its limits, joint 1 keeps its rate limit as the parameter file gives it
    import tomllib
    from pathlib import Path

    arm = tomllib.loads((Path(__file__).parents[1] / "models" / "uvms.toml").read_text())["arm"]
    assert upper[0] == pytest.approx(arm["velocity_limit"][0]) and lower[0] == pytest.approx(-arm["velocity_limit"][0])


def test_time_varying_reference_with_a_wrong_size_is_refused(scene):
    obs = scene.observe(scene.initial_configuration(), np.zeros(12))
    task = TangentialMomentsTask(lambda t: [0.86, 0.74, 0.0])
    with pytest.raises(ShapeError, match="tangential_moments reference"):
        task.level(obs, 1.0)
