"""The shipped URDF: generated from the parameter file, and faithful to the paper's DH table."""

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.model import load_parameters, load_uvms, model_dir, urdf_from_parameters

PARAMS = load_parameters(model_dir() / "uvms.toml")


def dh_transform(a, d, alpha, theta):
    """Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha), written out independently of the URDF builder."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def test_committed_urdf_is_what_the_parameter_file_generates():
    assert (model_dir() / "uvms.urdf").read_text() == urdf_from_parameters(PARAMS)


@pytest.mark.parametrize("seed", range(5))
def test_arm_kinematics_match_the_dh_table(seed):
    robot = load_uvms()
    arm = PARAMS.arm
    rng = np.random.default_rng(seed)
    joints = rng.uniform(-2.0, 2.0, robot.n_joints)
    q = robot.configuration(position=rng.normal(size=3), rpy=rng.uniform(-0.5, 0.5, 3), joints=joints)
    T = np.eye(4)
    for i in range(robot.n_joints):
        T = T @ dh_transform(arm.dh_a[i], arm.dh_d[i], arm.dh_alpha[i], joints[i])
    base = robot.frame_placement(q, "arm_base")
    ee = robot.ee_placement(q)
    rel = (base.inverse() * ee).homogeneous
    np.testing.assert_allclose(rel, T, atol=1e-12)


def test_initial_posture_gives_the_papers_end_effector_quaternion():
    robot = load_uvms()
    q = robot.configuration(joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))
    quat = pin.Quaternion(robot.ee_placement(q).rotation)
    np.testing.assert_allclose([quat.w, quat.x, quat.y, quat.z], [0.5, 0.0, np.sqrt(3) / 2, 0.0], atol=1e-9)
    # the tool axis (E's z) is tilted 30 deg from I's x axis
    z_axis = robot.ee_placement(q).rotation[:, 2]
    assert np.degrees(np.arccos(z_axis[0])) == pytest.approx(30.0, abs=1e-9)
    tip = robot.tool_placement(q).translation - robot.ee_placement(q).translation
    assert np.linalg.norm(tip) == pytest.approx(PARAMS.arm.tool_length)


def test_links_are_table_a2_cylinders():
    robot = load_uvms()
    arm = PARAMS.arm
    for i in range(robot.n_joints):
        inertia = robot.model.inertias[2 + i]
        m, r, length = arm.link_mass[i], arm.link_radius[i], arm.link_length[i]
        assert inertia.mass == pytest.approx(m)
        eig = np.sort(np.linalg.eigvalsh(inertia.inertia))
        trans = m * (3 * r**2 + length**2) / 12.0
        np.testing.assert_allclose(eig, np.sort([0.5 * m * r**2, trans, trans]), rtol=1e-10)
    assert robot.model.inertias[1].mass == pytest.approx(PARAMS.vehicle.mass)


def test_joint_limits_come_from_the_parameter_file():
    robot = load_uvms()
    np.testing.assert_allclose(robot.model.lowerPositionLimit[7:], PARAMS.arm.position_lower)
    np.testing.assert_allclose(robot.model.upperPositionLimit[7:], PARAMS.arm.position_upper)
    np.testing.assert_allclose(robot.model.velocityLimit[6:], PARAMS.arm.velocity_limit)
    np.testing.assert_allclose(robot.model.effortLimit[6:], PARAMS.arm.effort_limit)
    q0 = np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0])
    assert np.all(q0 > robot.bounds.pose_lower[6:]) and np.all(q0 < robot.bounds.pose_upper[6:])


def test_visual_geometry_is_primitive_only():
    robot = load_uvms()
    kinds = {type(g.geometry).__name__ for g in robot.visual_model.geometryObjects}
    assert kinds <= {"Box", "Cylinder", "Sphere"}
    assert len(robot.visual_model.geometryObjects) == 1 + robot.n_joints + 1  # hull, links, tool
