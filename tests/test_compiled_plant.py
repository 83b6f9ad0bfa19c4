"""The compiled dynamics and plant step (uvms_wbc._sim) against the Python they replaced: M and n, from the
compiled object and from ``UVMS.dynamics``, equal to the oracle (tests/_python_dynamics.py) to 1e-12 of the
terms they sum on random states of three robots (and a perturbed controller model), and 2000-step
trajectories of the plant (contact, disturbance, thruster lag) equal to 1e-12 to the Python step in
tests/_python_plant.py: per RK4 stage for the compiled contact, held over the step for a Python wrench."""

from pathlib import Path

import numpy as np
import pytest
from _python_dynamics import python_dynamics
from _python_plant import PythonPlant
from conftest import random_state, rounding_scales

from uvms_wbc.control import perturbed_model
from uvms_wbc.model import load_uvms, model_dir
from uvms_wbc.model.loader import example_robot_data_dir
from uvms_wbc.scene import Scene
from uvms_wbc.sim.compiled import compiled_dynamics
from uvms_wbc.sim.disturbance import paper_disturbance
from uvms_wbc.sim.plant import Plant

DATA = Path(__file__).parent / "data"
FALCON = example_robot_data_dir() / "example-robot-data/robots/falcon_description/urdf/falcon_bravo7_no_ee.urdf"


@pytest.fixture(scope="module")
def robots(robot):
    return {"paper": robot, "falcon": load_uvms(FALCON, model_dir() / "falcon_bravo7.toml"),
            "box_arm": load_uvms(DATA / "box_arm.urdf", DATA / "box_arm.toml"),
            "paper-perturbed": perturbed_model(robot, 0.1, seed=7)}


@pytest.mark.parametrize("name", ["paper", "falcon", "box_arm", "paper-perturbed"])
@pytest.mark.parametrize("options", [{}, {"friction": False}, {"damping": False},
                                     {"damping": False, "friction": False}])
def test_compiled_dynamics_equal_the_python_model(robots, name, options):
    robot = robots[name].with_options(**options)
    dyn = compiled_dynamics(robot)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v = random_state(robot, rng, speed=1.5)
        M, n = python_dynamics(robot, q, v)
        scale_M, scale_n = rounding_scales(robot, M, n, v)
        for Mc, nc in (dyn.compute(q, v), robot.dynamics(q, v)):
            np.testing.assert_allclose(Mc, M, rtol=0, atol=1e-12 * scale_M)
            np.testing.assert_allclose(nc, n, rtol=0, atol=1e-12 * scale_n)
            np.testing.assert_allclose(Mc, Mc.T, rtol=0, atol=1e-13 * scale_M)


def test_compiled_frame_is_pinocchio_s(robots):
    robot = robots["falcon"]
    q, _ = random_state(robot, np.random.default_rng(0))
    p, J = compiled_dynamics(robot).frame(q, robot.ee_frame_id)
    np.testing.assert_allclose(p, robot.ee_placement(q).translation, atol=1e-14)
    np.testing.assert_allclose(J, robot.ee_jacobian(q), atol=1e-13)


@pytest.mark.parametrize("name", ["paper", "falcon", "box_arm"])
def test_compiled_pose_is_the_python_pose_vector(robots, name):
    robot = robots[name]
    dyn = compiled_dynamics(robot)
    rng = np.random.default_rng(4)
    for _ in range(20):
        q, _ = random_state(robot, rng)
        q[7:] = robot.configuration(joints=rng.uniform(-3.1, 3.1, robot.n_joints))[7:]
        np.testing.assert_allclose(dyn.pose(q), robot.pose_vector(q), rtol=0, atol=1e-14)


def _drive(k: int, robot, rng_tau: np.ndarray) -> np.ndarray:
    """A rich, slowly varying command (N, N m) that pushes the tool into the wall."""
    return rng_tau * np.cos(3e-3 * k) + np.concatenate([[100.0], np.zeros(robot.nv - 1)])


@pytest.mark.parametrize("lag", [0.0, 0.05])
@pytest.mark.parametrize("method", ["semi-implicit-euler", "rk4"])
@pytest.mark.parametrize("length", ["short", pytest.param("full", marks=pytest.mark.slow)])
def test_plant_trajectory_with_contact_and_disturbance_equals_the_python_step(robot, lag, method, length):
    """The fast subset runs 1/10 of the trajectory (a wrong term shows in its first steps); the full suite
    the whole 2 s (1 s with RK4), through the slow build-up of the disturbance and the lag."""
    scene = Scene.default(robot)
    c = scene.contact
    q0 = scene.initial_configuration()
    tip = robot.frame_placement(q0, robot.tool_frame_id).translation
    q0[:3] += (0.005 - c.penetration(tip)) * c.normal_I          # start with the tool 5 mm into the wall
    tau0 = np.random.default_rng(1).normal(size=robot.nv) * np.concatenate([np.full(6, 50.0), np.full(6, 2.0)])
    per_stage = PythonPlant(robot, q0, np.zeros(robot.nv), method, thruster_lag=lag)
    held = PythonPlant(robot, q0, np.zeros(robot.nv), method, thruster_lag=lag, hold=True)
    wrapped = Plant(robot, q0, np.zeros(robot.nv), method, thruster_lag=lag)    # Python `external`, held
    inner = Plant(robot, q0, np.zeros(robot.nv), method, thruster_lag=lag)      # the compiled contact
    inner.core.set_contact(True, c.point_I, c.normal_I, c.stiffness, c.damping)
    steps = (2000 if method == "semi-implicit-euler" else 1000) // (10 if length == "short" else 1)
    in_contact = 0
    for k in range(steps):
        tau, f_d = _drive(k, robot, tau0), paper_disturbance(k * 1e-3, 10.0, 0.6)

        def external(r, vv, f_d=f_d):
            return scene.contact_wrench_from_data(r, vv) + f_d

        per_stage.step(tau, external, 1e-3)
        held.step(tau, external, 1e-3)
        wrapped.step(tau, external, 1e-3)
        inner.core.step(tau, f_d, 1e-3)
        in_contact += scene.contact_force(per_stage.q, per_stage.v) > 1.0
        for plant, oracle in ((wrapped, held), (inner, per_stage)):
            np.testing.assert_allclose(plant.q, oracle.q, rtol=0, atol=1e-12)
            np.testing.assert_allclose(plant.v, oracle.v, rtol=0, atol=1e-12)
            np.testing.assert_allclose(plant.tau_v, oracle.tau_v, rtol=0, atol=1e-12)
    assert in_contact > steps // 2           # the contact wrench was exercised
    if method == "rk4":                      # the two ways of taking the contact are not the same step
        assert np.abs(held.v - per_stage.v).max() > 1e-8   # far above the 1e-12 agreement
    f = inner.core.contact_force()
    assert f == pytest.approx(scene.contact_force(per_stage.q, per_stage.v), rel=1e-12)


def test_plant_keeps_its_checks(robot):
    q = robot.configuration()
    with pytest.raises(Exception, match="integrator"):
        Plant(robot, q, np.zeros(robot.nv), "euler")
    plant = Plant(robot, q, np.zeros(robot.nv))
    with pytest.raises(Exception, match="norm"):
        plant.q = np.zeros(robot.nq)
