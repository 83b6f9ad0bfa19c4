"""The robot-agnostic tasks on the test robot (tests/data/box_arm.urdf): each Jacobian against finite
differences of its task variable, the registry, a user-written task in the closed loop, the actuation level."""

import ast
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import uvms_wbc
from uvms_wbc.config_reader import Key
from uvms_wbc.control.whole_body import ACTUATION, WholeBodyController
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model import load_uvms
from uvms_wbc.model.thrusters import unactuated_directions
from uvms_wbc.observation import KinematicObserver
from uvms_wbc.sim.scenario import parse_scenario
from uvms_wbc.tasks import (
    TASK_TYPES,
    FrameOrientationTask,
    FramePositionTask,
    JointLimitsTask,
    PostureTask,
    Task,
    VehicleAttitudeTask,
    register_task,
)

DATA = Path(__file__).parent / "data"
PACKAGE = Path(uvms_wbc.__file__).parent


@pytest.fixture(scope="module")
def box():
    return load_uvms(DATA / "box_arm.urdf", DATA / "box_arm.toml")


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    q = robot.configuration(position=[0.3, -0.2, 5.0], rpy=rng.uniform(-0.3, 0.3, 3),
                            joints=rng.uniform(-1.0, 1.0, robot.n_joints))
    return q, rng.normal(size=robot.nv)


def _fd(f, robot, q, v, h=1e-6):
    return (f(robot.integrate(q, v, h)) - f(robot.integrate(q, v, -h))) / (2 * h)


@pytest.mark.parametrize("seed", range(3))
def test_frame_position_jacobian_is_the_frames_velocity_in_i(box, seed):
    q, v = _state(box, seed)
    task = FramePositionTask("link2", [1.0, 0.0, 5.0])
    obs = KinematicObserver(box).observe(q, v)
    fd = _fd(lambda qq: box.frame_placement(qq, "link2").translation, box, q, v)
    np.testing.assert_allclose(task.compute_jacobian(obs) @ v, fd, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(task.compute_error(obs, 0.0), [1.0, 0.0, 5.0] - obs.position("link2"))


@pytest.mark.parametrize("seed", range(3))
def test_frame_orientation_jacobian_is_the_frames_angular_velocity_in_i(box, seed):
    q, v = _state(box, seed)
    task = FrameOrientationTask("ee", [1.0, 0.0, 0.0, 0.0])
    obs = KinematicObserver(box).observe(q, v)
    R = lambda qq: box.frame_placement(qq, "ee").rotation  # noqa: E731
    h = 1e-6
    fd = pin.log3(R(box.integrate(q, v, h)) @ R(box.integrate(q, v, -h)).T) / (2 * h)
    np.testing.assert_allclose(task.compute_jacobian(obs) @ v, fd, rtol=1e-6, atol=1e-8)
    # the error is the rotation vector back to the reference, to first order: small rotation about z_I
    ref = pin.Quaternion(R(q))
    turned = pin.Quaternion(pin.exp3(np.array([0.0, 0.0, 1e-4])) @ R(q))
    err = FrameOrientationTask("ee", [turned.w, turned.x, turned.y, turned.z]).compute_error(obs, 0.0)
    np.testing.assert_allclose(err, [0.0, 0.0, 1e-4], atol=1e-9)
    assert np.linalg.norm(FrameOrientationTask("ee", [ref.w, ref.x, ref.y, ref.z]).compute_error(obs, 0)) < 1e-12


@pytest.mark.parametrize("seed", range(3))
def test_posture_and_attitude_jacobians_are_the_rates_of_their_angles(box, seed):
    q, v = _state(box, seed)
    obs = KinematicObserver(box).observe(q, v)
    posture = PostureTask(np.zeros(3))
    np.testing.assert_allclose(posture.compute_jacobian(obs) @ v, _fd(box.joint_angles, box, q, v), atol=1e-7)
    attitude = VehicleAttitudeTask()
    fd = _fd(lambda qq: box.pose_vector(qq)[3:5], box, q, v)
    np.testing.assert_allclose(attitude.compute_jacobian(obs) @ v, fd, rtol=1e-6, atol=1e-8)


def test_joint_limits_on_named_joints_only(box):
    q = box.configuration(position=[0, 0, 5.0], joints=[0.0, 1.48, 0.0])      # shoulder 2 cm inside its limit
    obs = KinematicObserver(box).observe(q, np.zeros(box.nv))
    task = JointLimitsTask.build(uvms_wbc.tasks.TaskContext(box), joints=["shoulder"], buffer=0.05, name="jl",
                                 gain=1.0, max_rate=None)
    J = task.compute_jacobian(obs)
    v = np.random.default_rng(0).normal(size=box.nv)
    np.testing.assert_allclose(J @ v, _fd(lambda qq: box.joint_angles(qq)[1:2], box, q, v), atol=1e-7)
    _, upper = task.bounds(obs, 0.0)
    assert upper[0] == pytest.approx(1.5 - 0.05 - 1.48) and upper[0] < 0.0      # past the buffer: move back
    with pytest.raises(ParameterError, match=r"no one-DOF joint 'wrist'.*yaw, shoulder, elbow"):
        JointLimitsTask.build(uvms_wbc.tasks.TaskContext(box), joints=["wrist"], buffer=0.05, name="jl", gain=1.0,
                              max_rate=None)


def test_every_shipped_type_is_registered_with_its_keys():
    expected = {"frame_position", "frame_orientation", "posture", "joint_limits", "vehicle_attitude",
                "field_of_view", "normal_force", "ee_orientation", "normal_moment", "tangential_moments"}
    assert expected <= set(TASK_TYPES)
    for name, cls in TASK_TYPES.items():
        assert cls.type_name == name and all(isinstance(k, Key) and k.doc for k in cls.keys)


def test_a_user_written_task_runs_in_the_closed_loop_like_a_shipped_one():
    @register_task("hull_depth")
    class HullDepthTask(Task):
        """The hull's depth z_I [m] to a reference."""

        keys = (Key("depth", "number", doc="reference depth [m]"),)

        def __init__(self, depth, gain=1.0, max_rate=None, name="depth"):
            super().__init__(name, gain, max_rate)
            self.depth = depth

        def compute_error(self, obs, t):
            return np.array([self.depth - obs.position("hull")[2]])

        def compute_jacobian(self, obs):
            return obs.jacobian("hull")[2:3]

    text = (DATA / "box_arm_reach.toml").read_text()
    text = text.replace('name = "box-arm-reach"', 'name = "dive"').replace("duration = 8.0", "duration = 4.0")
    text = text[: text.index("[stack]")] + ('[[tasks]]\nname = "dive"\ntype = "hull_depth"\ndepth = 5.3\n'
                                            'max_rate = 0.3\n\n[stack]\ninitial = ["limits", "attitude", "dive"]\n')
    sc = parse_scenario(text, DATA / "dive.toml")
    result = uvms_wbc.Simulation(sc, controller="hwbc").run()
    z = result.arrays["q"][:, 2]
    assert z[0] == 5.0 and abs(z[-1] - 5.3) < 0.02 and result.metrics["task_error_final"]["dive"] < 0.02
    assert result.metrics["max_residual"]["dive"] < 1e-6
    del TASK_TYPES["hull_depth"]


def test_an_under_actuated_vehicle_gets_a_top_actuation_level(box):
    """Thrusters that cannot roll or pitch (the verticals removed): U^T zeta[:6] = 0 at the top of every
    controller, while a reach task that would use roll and pitch still moves the end-effector."""
    B = box.thrusters.matrix[:, :3]                    # surge, sway, yaw only: rank 3
    U = unactuated_directions(B)
    assert U.shape == (6, 3)
    q, v = _state(box, 7)
    obs = KinematicObserver(box).observe(q, v)
    target = obs.position("ee") + np.array([0.1, 0.1, 0.1])
    for mode in ("hwbc", "cwbc", "owbc"):
        task = FramePositionTask("ee", target, name="reach")
        wbc = WholeBodyController([task], ["reach"], mode, n=box.nv, weights={"reach": 1.0}, actuation=U)
        assert wbc.active[0] == ACTUATION
        out = wbc.step(0.0, obs)
        assert np.abs(U.T @ out.zeta[:6]).max() < (1e-9 if mode != "owbc" else 1e-4)
        assert np.linalg.norm(task.compute_jacobian(obs) @ out.zeta - 1.0 * (target - obs.position("ee"))) < 1e-3
    full = WholeBodyController([FramePositionTask("ee", target, name="reach")], ["reach"], "hwbc", n=box.nv,
                               actuation=box.thrusters.unactuated_basis)
    assert not full.has_actuation_level and full.active == ("reach",)      # fully actuated: no level added


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            node.body = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_tasks_do_not_import_the_scene_vision_contact_or_sensor_and_sim_does_not_import_viz():
    banned = ("uvms_wbc.scene", "uvms_wbc.vision", "uvms_wbc.contact", "uvms_wbc.force_sensor")
    for path in [*sorted((PACKAGE / "tasks").glob("*.py")), PACKAGE / "observation.py"]:
        bad = [m for m in _imports(path) if m.startswith(banned)]
        assert not bad, f"{path.name} imports {bad}"
    for path in sorted((PACKAGE / "sim").glob("*.py")):
        assert not [m for m in _imports(path) if m.startswith("uvms_wbc.viz")], path.name
