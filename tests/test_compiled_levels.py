"""The shipped tasks' compiled levels (:mod:`uvms_wbc.tasks.compiled_levels`, one call per stack step) against
each task's own Python :meth:`~uvms_wbc.tasks.Task.level`: the same bits for J, the bounds and the error on
random states, with and without a rate cap and a feed-forward; the Python path kept wherever the kernel does not
apply (a plugin, a subclass that changes the law, a non-finite row, a reference that fails)."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc import _sim
from uvms_wbc.exceptions import NonFiniteError, ParameterError
from uvms_wbc.scene import Scene
from uvms_wbc.solvers import Level
from uvms_wbc.tasks import (
    FieldOfViewTask,
    FrameOrientationTask,
    FramePositionTask,
    JointLimitsTask,
    NormalForceTask,
    NormalMomentTask,
    OrientationTask,
    PostureTask,
    TangentialMomentsTask,
    Task,
    VehicleAttitudeTask,
)
from uvms_wbc.tasks.compiled_levels import KERNELS, LevelKernels, has_kernel
from uvms_wbc.tasks.tangential_moments_task import circle


@pytest.fixture(scope="module")
def scene(robot):
    return Scene.default(robot)


INEQUALITIES = ("fov", "limits", "limits_tight", "limits_crossed")


def _tasks(scene, cap: float | None) -> dict:
    """One task of every kernel (two of some: the force task on both rows, an orientation of another frame),
    each with the rate cap ``cap``."""
    value, rate = circle([0.01, -0.02], 0.03, 0.4, 0.3)
    robot = scene.robot
    arm_link = next(f.name for i, f in enumerate(robot.model.frames)
                    if f.parentJoint > 3 and i not in (robot.ee_frame_id, robot.tool_frame_id))
    tasks = [
        FieldOfViewTask(scene.camera, buffer=0.15, gain=0.8, name="fov"),
        NormalForceTask(10.0, gain=0.004, max_rate=cap, name="force_a_n"),
        NormalForceTask(lambda t: 8.0 + t, gain=0.004, max_rate=cap, name="force_tool", row="tool"),
        OrientationTask([0.9, 0.1, -0.3, 0.2], gain=1.5, max_rate=cap, name="orientation"),
        FrameOrientationTask(scene.robot.model.frames[scene.robot.tool_frame_id].name, [0.0, 1.0, 0.0, 0.0],
                             gain=0.7, max_rate=cap, name="tool_orientation"),
        NormalMomentTask(0.4, gain=0.7, max_rate=cap, name="a_n"),
        TangentialMomentsTask(value, gain=1.5, max_rate=cap, name="tangential"),
        TangentialMomentsTask(value, gain=1.5, max_rate=cap, rate=rate, name="tangential_ff"),
        VehicleAttitudeTask((0.05, -0.1), gain=1.0, max_rate=cap, name="attitude"),
        FramePositionTask(scene.robot.model.frames[scene.robot.ee_frame_id].name, lambda t: [0.1 * t, 0.2, -0.3],
                          gain=0.9, max_rate=cap, name="ee_position"),
        FramePositionTask(arm_link, [0.5, 0.1, 0.0], gain=0.9, max_rate=cap, name="link_position"),
        PostureTask(np.linspace(-0.5, 0.5, scene.robot.n_joints), gain=0.6, max_rate=cap, name="posture"),
        JointLimitsTask(scene.robot, name="limits"),
        # wide buffers: rows that push back, some at the rate limits, and (buffer 3 beyond half the range) rows
        # whose two bounds cross and are swapped
        JointLimitsTask(scene.robot, joints=[0, 2, 5], buffer=2.0, gain=0.5, name="limits_tight"),
        JointLimitsTask(scene.robot, joints=[1, 4], buffer=3.0, gain=0.5, name="limits_crossed"),
    ]
    return {task.name: task for task in tasks}


def _states(scene, count: int, seed: int):
    """Observations near the paper's start, the target in view, with a measured force."""
    rng = np.random.default_rng(seed)
    robot = scene.robot
    q0 = scene.initial_configuration()
    observer = scene._observer
    for _ in range(count):
        q = robot.integrate(q0, 0.05 * rng.normal(size=robot.nv), 1.0)
        yield scene.extend(observer.observe(q, rng.normal(size=robot.nv)), float(rng.uniform(0.0, 20.0)))


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b) and bool(
        (np.signbit(a) == np.signbit(b)).all())


@pytest.mark.parametrize("cap", [None, 0.05, 10.0])
def test_every_kernel_gives_the_python_levels_bits_on_random_states(scene, cap):
    """J, lower, upper and the error bit for bit (the sign of a zero too), read-only, each task through its own
    kernel; a cap of 0.05 binds on most of the states, one of 10 on none."""
    tasks = _tasks(scene, cap)
    kernels = LevelKernels(tasks)
    assert all(has_kernel(type(t)) for t in tasks.values())
    capped = 0
    for k, obs in enumerate(_states(scene, 60, seed=3)):
        t = 0.37 * k
        got = kernels.levels(obs, t, scene.robot.nv)
        assert set(got) == set(tasks), k
        errors = {name: task.error(obs, t) for name, task in tasks.items() if name not in INEQUALITIES}
        # the errors are the kernel's (read-only views of its buffer), kept for this observation and time: the
        # record and the events read them without computing them again
        assert not any(e.flags.writeable for e in errors.values())
        for name, task in tasks.items():
            task._last_error = None                     # the Python path computes the error again
            want = task.level(obs, t)
            level = got[name]
            assert level.name == name
            for part in ("J", "lower", "upper"):
                x, y = getattr(level, part), getattr(want, part)
                assert _same(x, y), (k, name, part, x - y)
                assert not x.flags.writeable and x.flags.c_contiguous, (name, part)
            assert (level.lower is level.upper) == (name not in INEQUALITIES)
            if name not in INEQUALITIES:
                assert _same(errors[name], task.error(obs, t)), (k, name)
                capped += cap is not None and np.linalg.norm(want.lower) >= 0.999 * cap
    assert (capped > 0) == (cap == 0.05)


def test_a_task_the_kernel_cannot_take_goes_its_own_way(scene, robot):
    """A subclass that changes its error, a task type without a kernel (duck-typed), a non-finite gain, a
    reference function that fails: none of them is in the kernels' answer; their own path builds the level or
    raises its error."""

    class Shifted(NormalMomentTask):
        def compute_error(self, obs, t):
            return super().compute_error(obs, t) + 0.01

    class Renamed(NormalMomentTask):       # a subclass that changes nothing keeps the kernel
        pass

    class Plugin(Task):                     # a task type of its own: no kernel
        def compute_jacobian(self, obs):
            return np.ones((1, obs.v.size))

        def compute_error(self, obs, t):
            return np.full(1, 0.5)

    def failing(t):
        raise ParameterError("no reference at this time")

    nan_gain = NormalMomentTask(0.4, name="nan_gain")
    nan_gain.gain = float("nan")
    # the ones left out first: a good one after them is still built
    tasks = {"failing": TangentialMomentsTask(failing, name="failing"), "nan_gain": nan_gain,
             "shifted": Shifted(0.4, name="shifted"), "plugin": Plugin("plugin", gain=2.0),
             "renamed": Renamed(0.4, name="renamed")}
    assert not has_kernel(Shifted) and has_kernel(Renamed) and not has_kernel(Plugin)
    obs = next(_states(scene, 1, seed=5))
    got = LevelKernels(tasks).levels(obs, 0.0, robot.nv)
    assert set(got) == {"renamed"}
    assert tasks["plugin"].level(obs, 0.0).lower[0] == 1.0
    shifted = tasks["shifted"].level(obs, 0.0)
    assert shifted.lower[0] == pytest.approx(got["renamed"].lower[0] + 0.7 * 0.01)
    with pytest.raises(NonFiniteError):
        nan_gain.level(obs, 0.0)
    with pytest.raises(ParameterError, match="no reference"):
        tasks["failing"].level(obs, 0.0)


def test_a_vision_task_on_a_kinematic_observation_is_left_to_its_own_path(scene):
    """Without the camera's quantities the vision kernels are not called (the attitude one still is)."""
    tasks = {"a_n": NormalMomentTask(0.4, name="a_n"), "attitude": VehicleAttitudeTask(name="attitude")}
    q = scene.initial_configuration()
    obs = scene._observer.observe(q, np.zeros(scene.robot.nv))
    assert set(LevelKernels(tasks).levels(obs, 0.0, scene.robot.nv)) == {"attitude"}


def test_the_kernel_refuses_inputs_not_of_its_form_and_names_a_bad_width():
    """A wrong kind, a wrong shape or dtype, a short tuple, a non-finite row: None for that task, the others
    built; nv < 1 is named."""
    nv = 12
    J = np.arange(3.0 * nv).reshape(3, nv)
    s = np.array([0.1, 0.2, 0.3])
    good = (KERNELS["normal_moment"], 0.7, float("nan"), np.array([0.4]), s, J)
    bad = [
        (99, 0.7, float("nan"), np.array([0.4]), s, J),
        (KERNELS["normal_moment"], 0.7, float("nan"), np.array([0.4, 0.5]), s, J),
        (KERNELS["normal_moment"], 0.7, float("nan"), np.array([0.4]), s, J.astype(np.float32)),
        (KERNELS["normal_moment"], 0.7, float("nan"), np.array([0.4]), s, J[:, :5]),
        (KERNELS["normal_moment"], 0.7),
        (KERNELS["normal_moment"], 0.7, float("nan"), np.array([np.inf]), s, J),
        "not a tuple",
    ]
    data, shapes = _sim.task_levels([good, *bad, good], nv)
    assert shapes == [(1, 1, True), *[None] * len(bad), (1, 1, True)]
    values = np.frombuffer(data)
    assert values.size == 2 * (nv + 2)
    np.testing.assert_array_equal(values[:nv], J[2])
    assert values[nv] == 0.7 * (0.4 - 0.3) and values[nv + 1] == 0.4 - 0.3
    with pytest.raises(ParameterError, match="nv"):
        _sim.task_levels([good], 0)


def test_the_controller_solves_the_kernels_levels(scene):
    """A whole-body step reads the compiled levels: its levels are those of the tasks' Python path, and its
    zeta that of a controller whose tasks take that path (a subclass of each, which has no kernel)."""
    from uvms_wbc.control.whole_body import WholeBodyController

    def python_copy(task):
        cls = type(task)
        slow = type(f"Python{cls.__name__}", (cls,), {"compute_jacobian": lambda self, obs: cls.compute_jacobian(
            self, obs)})
        copy = object.__new__(slow)
        copy.__dict__.update(task.__dict__)
        return copy

    tasks = _tasks(scene, None)
    stack = ["fov", "force_tool", "orientation", "a_n", "tangential", "attitude"]
    fast = WholeBodyController.for_robot(scene.robot, tasks, stack, mode="hwbc")
    slow_tasks = {name: python_copy(task) for name, task in tasks.items()}
    assert not any(has_kernel(type(t)) for t in slow_tasks.values())
    slow = WholeBodyController.for_robot(scene.robot, slow_tasks, stack, mode="hwbc")
    for k, obs in enumerate(_states(scene, 10, seed=11)):
        a, b = fast.step(0.1 * k, obs), slow.step(0.1 * k, obs)
        # the same levels' values; the cascade's vectorised kernels may round a last bit differently on arrays at
        # other addresses (why the simulator quantizes zeta*)
        np.testing.assert_allclose(a.zeta, b.zeta, rtol=0, atol=1e-13)
        for name in stack:
            assert isinstance(a.levels[name], Level)
            np.testing.assert_array_equal(a.levels[name].J, b.levels[name].J)


def test_a_run_of_the_paper_stack_builds_no_level_in_python(monkeypatch):
    """The closed loop takes the compiled levels for every shipped task of the Sec. 5.2 stack: a run with
    ``Task.level`` (the Python path) made to fail completes, with the same run file as without."""
    from uvms_wbc.sim.scenario import load_scenario
    from uvms_wbc.sim.simulator import Simulation

    scenario = load_scenario("moving-contact")
    want = Simulation(scenario, "cwbc", duration=0.5).run().arrays

    def python_path(self, obs, t):
        raise AssertionError(f"{self.name}: built in Python")

    monkeypatch.setattr(Task, "level", python_path)
    got = Simulation(scenario, "cwbc", duration=0.5).run()
    assert got.complete
    for name, rows in want.items():
        np.testing.assert_array_equal(got.arrays[name], rows, err_msg=name)
