"""The task base class and its references: the arguments it refuses by name, the reference law and its
feed-forward, the rate cap, the levels it builds (named for the task), and a reference's checks and copies."""

from __future__ import annotations

import numpy as np
import pytest

from uvms_wbc.exceptions import ParameterError, ShapeError, UvmsWbcError
from uvms_wbc.observation import KinematicObservation, KinematicObserver
from uvms_wbc.solvers import Level
from uvms_wbc.tasks import Task
from uvms_wbc.tasks.task import Reference, TaskContext


class Rows(Task):
    """x = the first two joint angles; J their rows; the reference and its rate given."""

    def __init__(self, reference=(0.2, -0.1), rate=None, **kwargs):
        super().__init__(kwargs.pop("name", "rows"), kwargs.pop("gain", 2.0), **kwargs)
        self.reference = Reference(reference, 2, f"{self.name} reference", rate)

    def compute_error(self, obs: KinematicObservation, t: float) -> np.ndarray:
        return self.reference(t) - obs.joint_angles[:2]

    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        J = np.zeros((2, obs.v.size))
        J[0, 6], J[1, 7] = 1.0, 1.0
        return J


class RowsWithRate(Rows):
    def feedforward(self, t: float) -> np.ndarray:
        return self.reference.rate(t)


class Band(Rows):
    """An inequality task whose band moves with t."""

    def bounds(self, obs, t):
        x = obs.joint_angles[:2]
        return -x - t, -x + 2.0 * t


@pytest.fixture(scope="module")
def obs(robot):
    return KinematicObserver(robot).observe(robot.configuration(joints=[0.5, 0.3, 0, 0, 0, 0]), np.zeros(12))


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"name": ""}, "name"), ({"name": 5}, "name"), ({"gain": -1e-9}, "gain"), ({"gain": np.inf}, "gain"),
    ({"gain": np.nan}, "gain"), ({"max_rate": 0.0}, "max_rate"), ({"max_rate": -1.0}, "max_rate"),
    ({"weight": 0.0}, "weight"), ({"weight": -1.0}, "weight"), ({"weight": np.inf}, "weight"),
])
def test_bad_task_arguments_are_refused_by_name(kwargs, words):
    with pytest.raises(ParameterError, match=words):
        Rows(**kwargs)


def test_the_edges_of_the_arguments_are_taken_and_kept_as_floats():
    task = Rows(gain=0, max_rate=np.float32(0.5), weight=np.int64(3), name="edge")
    assert (task.gain, task.max_rate, task.weight, task.name) == (0.0, 0.5, 3.0, "edge")
    assert all(type(x) is float for x in (task.gain, task.max_rate, task.weight))
    assert Rows(max_rate=None).max_rate is None and repr(task) == "Rows(name='edge', gain=0)"


def test_build_hands_the_scenario_keys_to_the_constructor(robot):
    task = Rows.build(TaskContext(robot), name="built", gain=0.7, max_rate=0.3, weight=2.0)
    assert (task.name, task.gain, task.max_rate, task.weight) == ("built", 0.7, 0.3, 2.0)


def test_an_equality_level_is_the_reference_law_named_for_its_task(obs):
    task = Rows(name="L_x")
    level = task.level(obs, 0.0)
    e = np.array([0.2, -0.1]) - obs.joint_angles[:2]
    np.testing.assert_array_equal(level.lower, 2.0 * e)
    np.testing.assert_array_equal(level.upper, 2.0 * e)
    assert level.name == "L_x" and isinstance(level, Level) and level.is_equality
    lower, upper = Task.bounds(task, obs, 0.0)                 # the default bounds: the same law
    np.testing.assert_array_equal(lower, level.lower)
    np.testing.assert_array_equal(upper, level.upper)
    assert np.array_equal(Task.feedforward(task, 0.0), 0.0)


def test_the_feed_forward_is_added_at_the_steps_time(obs):
    task = RowsWithRate(reference=lambda t: np.array([0.1 * t, 0.0]), rate=lambda t: np.array([0.1, t]),
                        name="ff")
    level = task.level(obs, 3.0)
    e = np.array([0.3, 0.0]) - obs.joint_angles[:2]
    np.testing.assert_allclose(level.lower, 2.0 * e + [0.1, 3.0], rtol=0, atol=1e-15)
    assert level.name == "ff"


def test_an_inequality_level_takes_its_bounds_at_the_steps_time(obs):
    level = Band(name="band").level(obs, 0.5)
    x = obs.joint_angles[:2]
    np.testing.assert_array_equal(level.lower, -x - 0.5)
    np.testing.assert_array_equal(level.upper, -x + 1.0)
    assert level.name == "band" and not level.is_equality


def test_the_rate_cap_keeps_the_direction_and_leaves_a_shorter_rate_alone():
    task = Rows(max_rate=0.5)
    long = np.array([3.0, 4.0])
    np.testing.assert_allclose(task.saturate(long), [0.3, 0.4], rtol=1e-15)
    exact = np.array([0.3, 0.4])
    assert task.saturate(exact) is exact                       # on the cap: unchanged
    short = np.array([0.1, 0.0])
    assert task.saturate(short) is short
    assert Rows().saturate(long) is long                       # no cap


def test_a_subclass_that_skips_the_base_constructor_still_gets_its_error():
    class Bare(Rows):
        def __init__(self):          # sets what the base would, without calling it
            self.name, self.gain, self.max_rate, self.weight = "bare", 1.0, None, 1.0
            self.reference = Reference((0.0, 0.0), 2, "bare reference")

    class Obs:
        joint_angles = np.array([0.1, 0.2])

    task, seen = Bare(), Obs()
    np.testing.assert_array_equal(task.error(seen, 0.0), [-0.1, -0.2])
    assert task.error(seen, 0.0) is task.error(seen, 0.0)          # kept for the same observation and time


def test_a_constant_reference_is_checked_for_its_size_and_kept():
    with pytest.raises(ShapeError, match="ref"):
        Reference([1.0, 2.0, 3.0], 2, "ref")
    ref = Reference([1, 2], 2, "ref")
    assert ref(0.0) is ref(5.0) and ref(0.0).dtype == np.float64
    zeros = ref.rate(0.0)
    np.testing.assert_array_equal(zeros, [0.0, 0.0])
    assert not zeros.flags.writeable
    with pytest.raises(ParameterError, match="rate must be a function"):
        Reference([1.0, 2.0], 2, "ref", rate=[0.0, 0.0])


def test_a_reference_function_is_copied_as_floats_and_its_size_and_rate_checked():
    ref = Reference(lambda t: np.array([1, 2]), 2, "ints")
    value = ref(0.0)
    assert value.dtype == np.float64 and not value.flags.writeable
    with pytest.raises(UvmsWbcError, match="bad"):
        Reference(lambda t: np.array([1.0, 2.0, 3.0]), 2, "bad")(0.0)
    rated = Reference(lambda t: np.array([t, t]), 2, "r", rate=lambda t: np.array([2.0 * t, 1.0]))
    np.testing.assert_array_equal(rated.rate(1.5), [3.0, 1.0])
    with pytest.raises(UvmsWbcError, match="d/dt r"):
        Reference(lambda t: np.zeros(2), 2, "r", rate=lambda t: np.zeros(3)).rate(0.0)
    with pytest.raises(ShapeError, match="d/dt r"):
        Reference(lambda t: np.zeros(2), 2, "r", rate=lambda t: [7.0]).rate(0.0)


def test_the_default_bounds_add_the_feed_forward_at_the_steps_time(obs):
    task = RowsWithRate(reference=lambda t: np.array([0.1 * t, 0.0]), rate=lambda t: np.array([0.1, t]))
    lower, upper = Task.bounds(task, obs, 3.0)
    expected = 2.0 * (np.array([0.3, 0.0]) - obs.joint_angles[:2]) + [0.1, 3.0]
    np.testing.assert_allclose(lower, expected, rtol=0, atol=1e-15)
    assert lower is upper
