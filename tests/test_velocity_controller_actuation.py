"""The velocity controller on any thrust map: no wind-up on unactuated axes, and a closed loop on the Falcon
whose roll and pitch are held by the restoring moments alone."""

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.control.velocity_controller import VelocityController
from uvms_wbc.model import load_uvms, model_dir
from uvms_wbc.model.loader import example_robot_data_dir
from uvms_wbc.model.trim import trim_report
from uvms_wbc.sim.plant import Plant

URDF = example_robot_data_dir() / "example-robot-data/robots/falcon_description/urdf/falcon_bravo7_no_ee.urdf"
HOME = np.array([-np.pi / 2, 0.5, 2.5, 0.0, 1.5, 0.0])       # the trim posture of models/falcon_bravo7.toml


@pytest.fixture(scope="module")
def falcon():
    return load_uvms(URDF, model_dir() / "falcon_bravo7.toml")


def test_integral_does_not_wind_up_on_unactuated_axes(falcon):
    ctrl = VelocityController(falcon)
    q = falcon.configuration(position=[0, 0, -5], joints=HOME)
    ref = np.zeros(falcon.nv)
    ref[:6] = [0.005, 0.01, -0.005, 0.03, -0.02, 0.01]  # small (no saturation); roll and pitch rates included
    dt = 1e-3
    for _ in range(200):
        assert not ctrl.step(q, np.zeros(falcon.nv), ref, dt).allocation.any_saturated
    # no integral action along U: U^T M_vv integral = 0 (M_vv: the vehicle block of the controller's model)
    U = falcon.thrusters.unactuated_basis
    M = falcon.with_options(friction=False).mass_matrix(q)[:6, :6]
    np.testing.assert_allclose(U.T @ M @ ctrl.integral[:6], 0.0, atol=1e-12)
    # the rest integrates as on a fully actuated vehicle: 200 steps of the error less its unactuated part,
    # the oblique projection I - M^-1 U U^T M written out here
    keep = np.eye(6) - np.linalg.solve(M, U) @ U.T @ M
    np.testing.assert_allclose(ctrl.integral[:6], 200 * dt * (keep @ ref[:6]), rtol=1e-9, atol=1e-12)
    assert np.linalg.norm(ctrl.integral[:6]) > 0.5 * 200 * dt * np.linalg.norm(ref[:6])


def test_fully_actuated_vehicle_keeps_the_unprojected_integral(robot):
    ctrl = VelocityController(robot)
    ref = np.zeros(robot.nv)
    ref[:6] = [0.005, 0.01, -0.005, 0.003, -0.002, 0.001]
    out = ctrl.step(robot.configuration(joints=np.zeros(6)), np.zeros(robot.nv), ref, 1e-3)
    assert not out.allocation.any_saturated
    np.testing.assert_array_equal(ctrl.integral[:6], ref[:6] * 1e-3)


@pytest.mark.slow
def test_falcon_closed_loop_holds_roll_and_pitch_by_the_restoring_moments(falcon):
    """Station keeping in position and yaw while the arm moves to a new posture, from 8 deg of roll and
    -6 deg of pitch: the attitude settles where the static trim (restoring moment over stiffness) puts it."""
    goal = np.array([-np.pi / 2, 1.2, 1.2, 0.5, 2.0, 0.3])
    q0 = falcon.configuration(position=[0.0, 0.0, -5.0], rpy=np.deg2rad([8.0, -6.0, 0.0]), joints=HOME)
    plant = Plant(falcon, q0, np.zeros(falcon.nv), thruster_lag=0.05)
    ctrl = VelocityController(falcon)
    dt, steps = 2e-3, 7500
    attitude = []
    for _ in range(steps):
        q, v = plant.q, plant.v
        eta = falcon.pose_vector(q)
        R = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        ref = np.zeros(falcon.nv)
        ref[:3] = -0.5 * R.T @ (q[:3] - q0[:3])          # position hold, in B
        ref[5] = -0.5 * eta[5]                           # yaw hold
        ref[6:] = np.clip(goal - eta[6:], -0.3, 0.3)      # the arm to its goal
        out = ctrl.step(q, v, ref, dt)
        plant.step(out.tau, lambda robot, vel: np.zeros(6), dt)
        attitude.append(eta[3:5])
    attitude = np.rad2deg(np.array(attitude))
    eta = falcon.pose_vector(plant.q)
    np.testing.assert_allclose(eta[6:], goal, atol=1e-3)
    assert np.linalg.norm(plant.q[:3] - q0[:3]) < 0.02
    assert np.abs(attitude).max() <= 8.0 + 1e-6           # never beyond the start
    last = attitude[-1500:]                                # the last 3 s
    predicted = np.rad2deg(trim_report(falcon, goal).equilibrium_tilt)
    np.testing.assert_allclose(last.mean(axis=0), predicted, atol=0.5)
    assert np.all(np.ptp(last, axis=0) < 1.5)
    U = falcon.thrusters.unactuated_basis
    M = falcon.with_options(friction=False).mass_matrix(plant.q)[:6, :6]    # the last step's model
    np.testing.assert_allclose(U.T @ M @ ctrl.integral[:6], 0.0, atol=1e-9)
