"""The direct Python API: a stack built in Python runs exactly as the same scenario written in TOML (every
dataset of the run file equal), Event errors, WholeBodyController.for_robot, add by task object, solve_stack
against hand-solved answers, the task constructors' common argument order and their default names."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from _cli_process import run_cli

import uvms_wbc
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.tasks import (
    FrameOrientationTask,
    FramePositionTask,
    JointLimitsTask,
    NormalForceTask,
    PostureTask,
    VehicleAttitudeTask,
)

DATA = Path(__file__).parent / "data"
URDF, PARAMS = DATA / "box_arm.urdf", DATA / "box_arm.toml"


@pytest.fixture(scope="module")
def box():
    return uvms_wbc.load_uvms(URDF, PARAMS)


def _reach_stack(robot):
    """box_arm_reach.toml's tasks and events, built in Python."""
    limits = JointLimitsTask(robot, name="limits")
    attitude = VehicleAttitudeTask(weight=100.0, name="attitude")
    posture = PostureTask([0.0, 0.5, 1.0], gain=0.5, name="posture")
    reach = FramePositionTask(robot.ee_frame, [1.3, 0.25, 5.0], max_rate=0.2, weight=10.0, name="reach")
    events = [
        uvms_wbc.Event(at=1.0, task=reach, duration=1.0),
        uvms_wbc.Event(at=3.0, action="swap", tasks=[reach, posture], duration=1.0),
        uvms_wbc.Event(at=5.0, action="remove", task="posture", duration=0.5),
    ]
    return [limits, attitude, posture], events


def _datasets(path):
    with h5py.File(path) as f:
        out = {}
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
    return out


@pytest.mark.parametrize("controller", ["cwbc", "owbc"])
def test_a_stack_built_in_python_gives_the_toml_scenarios_run_file(tmp_path, box, controller):
    duration = 5.5  # past the last event (5 s)
    toml = uvms_wbc.load_scenario(DATA / "box_arm_reach.toml")
    by_file = uvms_wbc.Simulation(toml, controller=controller, duration=duration).run(tmp_path / "toml")
    tasks, events = _reach_stack(box)
    sim = uvms_wbc.Simulation.from_tasks(
        box,
        tasks,
        tasks,
        events,
        initial={"position": [0.0, 0.0, 5.0], "rpy_deg": [0.0, 0.0, 0.0], "joints": [0.0, 0.5, 1.0]},
        duration=duration,
        controller=controller,
        seed=toml.seed,
    )
    by_python = sim.run(tmp_path / "python")
    a, b = _datasets(tmp_path / "toml" / "run.h5"), _datasets(tmp_path / "python" / "run.h5")
    assert sorted(a) == sorted(b) and len(a) > 10
    for name in a:
        assert a[name].shape == b[name].shape, name
        assert np.array_equal(a[name], b[name], equal_nan=a[name].dtype.kind == "f"), name
    for key in ("tasks", "levels", "events"):
        assert by_file.metrics[key] == by_python.metrics[key] or str(by_file.metrics[key]) == str(
            by_python.metrics[key]
        ), key  # (str: NaN entries compare equal as text)
    assert (tmp_path / "python" / "metrics.json").is_file()
    # the run is not trivial: the reach task came in and moved the end-effector most of the way
    assert by_python.metrics["tasks"]["reach"]["final_error"] < 0.05
    assert "Simulation.from_tasks" in sim.scenario.source_text


def test_initial_takes_the_initial_tables_keys(box):
    tasks, _ = _reach_stack(box)
    sim = uvms_wbc.Simulation.from_tasks(
        box,
        tasks,
        ["limits"],
        initial={"position": [1.0, 2.0, 3.0], "rpy_deg": [0.0, 0.0, 90.0], "joints_deg": [10.0, 20.0, 30.0]},
        duration=0.5,
    )
    q = sim.plant.q
    np.testing.assert_allclose(q[:3], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(box.joint_angles(q), np.deg2rad([10.0, 20.0, 30.0]))
    np.testing.assert_allclose(np.rad2deg(box.pose_vector(q)[5]), 90.0, atol=1e-9)


def test_event_errors_are_named(box):
    tasks, _ = _reach_stack(box)
    with pytest.raises(ParameterError, match="give `at`"):
        uvms_wbc.Event(action="add", task="reach")
    with pytest.raises(ParameterError, match="unknown action"):
        uvms_wbc.Event(at=1.0, action="insert", task="reach")
    late = uvms_wbc.Event(at=9.0, action="remove", task="posture")
    with pytest.raises(ParameterError, match=r"events\[0\].at: 9 s is after the run's end \(4 s\)"):
        uvms_wbc.Simulation.from_tasks(box, tasks, tasks, [late], duration=4.0)
    with pytest.raises(ParameterError, match=r"plant: unknown key.*nonsense"):
        uvms_wbc.Simulation.from_tasks(box, tasks, tasks, duration=1.0, nonsense=1.0)
    with pytest.raises(ParameterError, match=r"frame_position.*frame 'nowhere' is not in the model"):
        uvms_wbc.Simulation.from_tasks(box, [FramePositionTask("nowhere", [0, 0, 0])], ["frame_position"], duration=1.0)


@pytest.mark.parametrize(
    "event", ["action = 'remove'\ntask = 'posture'", "at = 99.0\naction = 'remove'\ntask = 'posture'"]
)
def test_a_toml_event_without_time_or_after_the_end_is_one_line_and_exit_2(tmp_path, event):
    text = (DATA / "box_arm_reach.toml").read_text()
    text = text.replace('urdf = "box_arm.urdf"', f'urdf = "{URDF}"').replace(
        'params = "box_arm.toml"', f'params = "{PARAMS}"'
    )
    head = text.split("[[stack.events]]")[0]
    (tmp_path / "s.toml").write_text(head + "[[stack.events]]\n" + event + "\n")
    proc = run_cli("run", "s.toml", "--quiet", cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and ("give `at`" in lines[0] or "after the run's end" in lines[0]), proc.stderr


def test_for_robot_takes_n_bounds_and_the_actuation_level_from_the_robot():
    robot = _falcon()
    U = robot.thrusters.unactuated_basis
    assert U.shape[1] > 0  # an under-actuated hull
    posture = PostureTask(np.full(robot.n_joints, 0.2), name="posture")
    start = robot.ee_placement(robot.neutral()).translation
    reach = FramePositionTask(robot.ee_frame, start + np.array([0.3, 0.2, -0.1]))
    wbc = uvms_wbc.WholeBodyController.for_robot(robot, [posture, reach], [reach, posture], "hwbc")
    assert wbc.n == robot.nv and wbc.has_actuation_level
    np.testing.assert_array_equal(wbc.bounds[1], robot.bounds.velocity_upper)
    out = wbc.step(0.0, uvms_wbc.KinematicObserver(robot).observe(robot.neutral(), np.zeros(robot.nv)))
    assert out.active == ("actuation", "frame_position", "posture")
    np.testing.assert_allclose(U.T @ out.zeta[:6], 0.0, atol=1e-8)  # no motion the thrusters cannot make
    with pytest.raises(ParameterError, match="takes actuation from the robot"):
        uvms_wbc.WholeBodyController.for_robot(robot, [posture], ["posture"], actuation=None)


def _falcon():
    from uvms_wbc.sim.components import load_robot

    return load_robot(uvms_wbc.load_scenario("falcon-bravo7"))


def test_add_takes_a_task_object_and_defaults_to_the_bottom(box):
    posture = PostureTask([0.0, 0.5, 1.0])
    attitude = VehicleAttitudeTask()
    limits = JointLimitsTask(box)
    wbc = uvms_wbc.WholeBodyController.for_robot(box, [limits, attitude, posture], [limits], "hwbc")
    wbc.add(posture)
    wbc.add(attitude, 0)
    wbc.step(0.0, uvms_wbc.KinematicObserver(box).observe(box.neutral(), np.zeros(box.nv)))
    assert wbc.active == ("vehicle_attitude", "joint_limits", "posture")
    wbc.remove(limits)
    wbc.step(0.01, uvms_wbc.KinematicObserver(box).observe(box.neutral(), np.zeros(box.nv)))
    assert wbc.active == ("vehicle_attitude", "posture")
    with pytest.raises(ParameterError, match="another task object is named 'posture'"):
        wbc.add(PostureTask([0.0, 0.0, 0.0]))


def test_solve_stack_meets_a_posture_task_exactly_with_no_vehicle_motion(box):
    q = box.configuration(position=[0.0, 0.0, 5.0], joints=[0.0, 0.5, 1.0])
    target = np.array([0.1, 0.45, 1.2])
    out = uvms_wbc.solve_stack(box, q, np.zeros(box.nv), [PostureTask(target, gain=0.5)])
    # one level of joint rows, reachable within the bounds: qdot = lambda (q* - q), and the minimum-norm rest
    np.testing.assert_allclose(out.zeta[6:], 0.5 * (target - [0.0, 0.5, 1.0]), atol=1e-9)
    np.testing.assert_allclose(out.zeta[:6], 0.0, atol=1e-9)
    (report,) = out.diagnostics.levels
    assert report.name == "posture" and report.rows == 3 and report.residual_norm < 1e-9


def test_solve_stack_keeps_the_higher_level_when_two_conflict(box):
    q = box.configuration(position=[0.0, 0.0, 5.0], joints=[0.0, 0.5, 1.0])
    hold = PostureTask([0.0, 0.5, 1.0], name="hold")  # joints still
    p = box.frame_placement(q, box.ee_frame).translation
    reach = FramePositionTask(box.ee_frame, p + np.array([0.1, 0.0, 0.0]), name="reach")
    out = uvms_wbc.solve_stack(box, q, np.zeros(box.nv), [hold, reach])
    np.testing.assert_allclose(out.zeta[6:], 0.0, atol=1e-8)  # the top level is met exactly
    # the reach is then made by the vehicle alone: the end-effector moves at lambda * 0.1 m/s along x of I
    v_ee = box.frame_jacobian(q, box.ee_frame)[:3] @ out.zeta
    np.testing.assert_allclose(v_ee, [0.1, 0.0, 0.0], atol=1e-8)
    assert [r.name for r in out.diagnostics.levels] == ["hold", "reach"]
    with pytest.raises(ParameterError, match="vision/force"):
        uvms_wbc.solve_stack(box, q, np.zeros(box.nv), [NormalForceTask()])


def test_task_constructors_share_one_argument_order(box):
    target = [1.0, 2.0, 3.0]
    positional = FramePositionTask("ee", target, 2.0, 0.3, 4.0, "p")
    keyword = FramePositionTask(frame="ee", target=target, gain=2.0, max_rate=0.3, weight=4.0, name="p")
    for t in (positional, keyword):
        assert (t.frame, t.gain, t.max_rate, t.weight, t.name) == ("ee", 2.0, 0.3, 4.0, "p")
    o = FrameOrientationTask("ee", [1.0, 0.0, 0.0, 0.0], 1.5, 0.2, 3.0, "o")
    assert (o.gain, o.max_rate, o.weight, o.name) == (1.5, 0.2, 3.0, "o")
    limits = JointLimitsTask(box, ["shoulder"], 0.1, 2.0, None, 5.0, "lim")
    assert limits.joints.tolist() == [1] and (limits.buffer, limits.gain, limits.weight, limits.name) == (
        0.1,
        2.0,
        5.0,
        "lim",
    )
    np.testing.assert_array_equal(JointLimitsTask(box.bounds, [1]).joints, limits.joints)
    with pytest.raises(ParameterError, match="weight"):
        PostureTask([0.0], weight=0.0)


def test_default_names_are_readable(box):
    names = [
        JointLimitsTask(box).name,
        PostureTask([0.0]).name,
        VehicleAttitudeTask().name,
        FramePositionTask("ee", [0, 0, 0]).name,
        NormalForceTask().name,
    ]
    assert names == ["joint_limits", "posture", "vehicle_attitude", "frame_position", "normal_force"]


def test_the_paper_scenarios_keep_their_symbols():
    sc = uvms_wbc.load_scenario("transition")
    assert {"L_jl", "L_f"} <= {t.name for t in sc.tasks}
