"""The controller's model error and the velocity controller."""

import numpy as np
import pytest

from uvms_wbc.control import VelocityController, perturbed_model
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.sim.plant import Plant


def test_model_error_is_exactly_ten_percent_and_seeded(robot):
    a, b, c = perturbed_model(robot, 0.1, seed=3), perturbed_model(robot, 0.1, seed=3), perturbed_model(robot, 0.1, 4)
    for j in range(1, robot.model.njoints):
        ratio = a.model.inertias[j].mass / robot.model.inertias[j].mass
        assert ratio == pytest.approx(0.9) or ratio == pytest.approx(1.1)
        np.testing.assert_allclose(a.model.inertias[j].lever, robot.model.inertias[j].lever)   # geometry exact
    damping_ratio = a.hydro.quadratic_damping[robot.hydro.quadratic_damping > 0] / \
        robot.hydro.quadratic_damping[robot.hydro.quadratic_damping > 0]
    assert np.all(np.isclose(damping_ratio, 0.9) | np.isclose(damping_ratio, 1.1))
    np.testing.assert_allclose(np.abs(a.joint_friction / robot.joint_friction - 1.0), 0.1)
    # weight and buoyancy of a body move together: its net buoyancy is 10 % off, not hundreds of newtons
    assert abs(a.net_buoyancy() - robot.net_buoyancy()) < 0.2 * sum(
        abs(robot.params.water_density * 9.81 * v) for v in robot.hydro.volume) * 0.1
    np.testing.assert_array_equal(a.hydro.added_mass, b.hydro.added_mass)
    assert not np.array_equal(a.hydro.added_mass, c.hydro.added_mass)
    M = a.mass_matrix(robot.neutral())
    assert np.linalg.eigvalsh(M).min() > 0
    with pytest.raises(ParameterError):
        perturbed_model(robot, 1.5)


@pytest.mark.parametrize("error", [0.0, 0.1])
def test_velocity_controller_tracks_a_constant_reference(robot, error):
    """With the exact model the PI loop converges; with 10 % error the integral still removes the offset."""
    model = perturbed_model(robot, error, seed=1)
    ctrl = VelocityController(model)
    q = robot.configuration(joints=np.deg2rad([0, -60, -60, 0, 0, 0]))
    plant = Plant(robot, q, np.zeros(robot.nv))
    ref = np.array([0.1, 0.0, -0.05, 0.0, 0.0, 0.05, 0.1, -0.1, 0.05, 0.2, -0.1, 0.1])
    dt = 1e-3
    for _ in range(3000):
        out = ctrl.step(plant.q, plant.v, ref, dt)
        plant.step(out.tau, lambda qq, vv: np.zeros(6), dt)
    np.testing.assert_allclose(plant.v, ref, atol=2e-3)
    assert not out.saturated.any()


def test_velocity_controller_saturates_and_stops_integrating(robot):
    ctrl = VelocityController(robot)
    q = robot.configuration(joints=np.deg2rad([0, -60, -60, 0, 0, 0]))
    ref = np.zeros(robot.nv)
    ref[0] = 5.0                                                  # far beyond what the thrusters can do
    out = ctrl.step(q, np.zeros(robot.nv), ref, 1e-3)
    assert out.allocation.any_saturated and out.saturated[:6].all()
    assert np.all(ctrl.integral[:6] == 0.0)
    assert np.all(np.abs(out.thrust) <= robot.thrusters.max_thrust + 1e-9)
