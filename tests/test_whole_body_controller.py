"""The whole-body controller on tasks with known answers: the three modes, stack changes, the actuation level,
the velocity cost (a change of variables that keeps every level's optimum) and the bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvms_wbc.control.whole_body import ACTUATION, ACTUATION_WEIGHT_FACTOR, WholeBodyController
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.solvers import Level, solve_hierarchy


class _Fixed:
    """A task whose level is ``J zeta = target`` (or ``lower <= J zeta <= upper``), whatever the observation;
    it records the times it is asked at."""

    def __init__(self, name, J, lower, upper=None):
        self.name = name
        J = np.atleast_2d(np.asarray(J, float))
        self._level = Level(J, lower, lower if upper is None else upper, name)
        self.times: list[float] = []

    def level(self, obs, t):
        self.times.append(t)
        return self._level


N = 7   # six vehicle velocities and one joint


def _e(i, n=N):
    v = np.zeros(n)
    v[i] = 1.0
    return v


def _tasks():
    a = _Fixed("a", np.eye(N)[:2], [1.0, 2.0])                        # zeta_0 = 1, zeta_1 = 2
    b = _Fixed("b", [_e(0) + _e(6)], [3.0])                           # zeta_0 + zeta_6 = 3
    c = _Fixed("c", [_e(0)], [-1.0])                                  # zeta_0 = -1: against a
    return {"a": a, "b": b, "c": c}


@pytest.mark.parametrize("mode", ["hwbc", "cwbc"])
def test_the_strict_modes_solve_the_stack_in_order(mode):
    tasks = _tasks()
    wbc = WholeBodyController(tasks, ["a", "b", "c"], mode, n=N)
    out = wbc.step(0.25, None)
    want = solve_hierarchy([t._level for t in tasks.values()])
    np.testing.assert_allclose(out.zeta, want, atol=1e-9)
    assert out.zeta[0] == pytest.approx(1.0) and out.zeta[6] == pytest.approx(2.0)
    assert out.active == ("a", "b", "c") and out.phase == "steady" and math.isnan(out.alpha)
    assert set(out.levels) == {"a", "b", "c"} and tasks["a"].times == [0.25]


def test_owbc_weighs_the_conflict():
    tasks = _tasks()
    wbc = WholeBodyController(tasks, ["a", "c"], "owbc", n=N, weights={"a": 3.0, "b": 1.0, "c": 1.0},
                              regularization=0.0)
    out = wbc.step(0.0, None)
    # min 3 (z0 - 1)^2 + (z0 + 1)^2: z0 = (3 - 1) / 4; z1 = 2 from a alone
    assert out.zeta[0] == pytest.approx(0.5, abs=1e-9) and out.zeta[1] == pytest.approx(2.0, abs=1e-9)
    assert out.active == ("a", "c") and out.phase == "steady" and math.isnan(out.alpha)
    wbc.swap("a", "c", t=0.0)                  # the order is only a list in OWBC: the answer stays
    assert wbc.active == ("a", "c")            # a request takes effect at the next step, as in HWBC
    np.testing.assert_allclose(wbc.step(0.1, None).zeta, out.zeta, atol=1e-12)
    assert wbc.active == ("c", "a")


def test_owbc_needs_a_weight_for_every_task():
    with pytest.raises(ParameterError, match="'b'"):
        WholeBodyController(_tasks(), ["a"], "owbc", n=N, weights={"a": 1.0, "c": 1.0})


def test_hwbc_applies_a_change_at_once_and_cwbc_over_the_duration():
    for mode, steps in (("hwbc", 1), ("cwbc", 11)):
        tasks = _tasks()
        wbc = WholeBodyController(tasks, ["a", "b"], mode, n=N, transition_duration=0.5, activation="linear")
        wbc.step(0.0, None)
        wbc.add("c", 0, t=0.1)
        t, outs = 0.1, []
        while True:
            outs.append(wbc.step(t, None))
            if wbc.active[0] == "c":
                break
            t = round(t + 0.05, 10)
            assert t < 2.0
        assert len(outs) == steps
        assert outs[-1].zeta[0] == pytest.approx(-1.0, abs=1e-9)
        if mode == "cwbc":
            assert [o.alpha for o in outs] == pytest.approx(np.linspace(0.0, 1.0, 11))
            assert outs[5].phase == "insert" and outs[5].zeta[0] == pytest.approx(0.0, abs=1e-6)
        else:
            assert outs[0].phase == "direct" and outs[0].alpha == 1.0


def test_a_change_of_its_own_duration_and_removal_and_swap_in_every_mode():
    for mode in ("hwbc", "cwbc", "owbc"):
        tasks = _tasks()
        wbc = WholeBodyController(tasks, ["a", "b", "c"], mode, n=N, weights={"a": 1.0, "b": 1.0, "c": 1.0},
                                  transition_duration=10.0, activation="linear")
        wbc.step(0.0, None)
        wbc.remove("b", t=0.0, duration=0.2)
        wbc.swap("a", "c", t=0.0, duration=0.2)
        for t in np.arange(0.0, 1.0, 0.1):
            wbc.step(float(t), None)
        assert wbc.active == ("c", "a")
        with pytest.raises(ParameterError, match="unknown task 'z'"):
            wbc.add("z", 0, t=1.0)
        with pytest.raises(ParameterError, match="unknown task 'z'"):
            wbc.swap("a", "z", t=1.0)
        with pytest.raises(ParameterError, match="unknown task 'z'"):
            wbc.remove("z", t=1.0)
    hw = WholeBodyController(_tasks(), ["a"], "hwbc", n=N)
    hw.add("b", 1, t=0.0)
    hw.step(0.0, None)
    assert hw.active == ("a", "b")


def test_the_stack_must_name_known_tasks_and_not_the_actuation_level():
    with pytest.raises(ParameterError, match="'q'"):
        WholeBodyController(_tasks(), ["a", "q"], "hwbc", n=N)
    own = _Fixed(ACTUATION, [_e(0)], [0.0])
    with pytest.raises(ParameterError, match=ACTUATION):
        WholeBodyController([own], [ACTUATION], "hwbc", n=N)
    wbc = WholeBodyController(list(_tasks().values()), ["a"], "hwbc", n=N)   # a sequence of tasks works too
    assert wbc.active == ("a",) and set(wbc.tasks) == {"a", "b", "c"}


# ---------------------------------------------------------------------- actuation level
def test_the_actuation_level_blocks_the_unactuated_vehicle_directions():
    U = np.zeros((6, 2))
    U[3, 0] = U[4, 1] = 1.0                                            # roll and pitch cannot be driven
    want = _Fixed("all", np.eye(N), np.ones(N))
    for mode in ("hwbc", "cwbc"):
        wbc = WholeBodyController([want], ["all"], mode, n=N, actuation=U)
        assert wbc.has_actuation_level and wbc.active == (ACTUATION, "all")
        out = wbc.step(0.0, None)
        np.testing.assert_allclose(out.zeta, [1, 1, 1, 0, 0, 1, 1], atol=1e-9)
        assert ACTUATION in out.levels
    # OWBC: the actuation rows weigh ACTUATION_WEIGHT_FACTOR times the largest task weight
    wbc = WholeBodyController([want], ["all"], "owbc", n=N, weights={"all": 2.0}, actuation=U, regularization=0.0)
    z = wbc.step(0.0, None).zeta
    np.testing.assert_allclose(z[[3, 4]], 1.0 / (1.0 + ACTUATION_WEIGHT_FACTOR), rtol=1e-9)
    np.testing.assert_allclose(z[[0, 1, 2, 5, 6]], 1.0, atol=1e-12)
    none = WholeBodyController([want], ["all"], "hwbc", n=N, actuation=np.zeros((6, 0)))
    assert not none.has_actuation_level and none.active == ("all",)
    np.testing.assert_allclose(none.step(0.0, None).zeta, np.ones(N), atol=1e-9)


def test_task_indices_count_below_the_actuation_level():
    U = np.zeros((6, 1))
    U[3, 0] = 1.0
    tasks = _tasks()
    for mode in ("hwbc", "owbc"):
        wbc = WholeBodyController(tasks, ["a"], mode, n=N, actuation=U, weights={"a": 1.0, "b": 1.0, "c": 1.0})
        wbc.add("c", 0, t=0.0)
        wbc.step(0.0, None)
        assert wbc.active == (ACTUATION, "c", "a")


def test_an_actuation_basis_must_have_six_rows():
    with pytest.raises(ParameterError, match="actuation"):
        WholeBodyController(_tasks(), ["a"], "hwbc", n=N, actuation=np.zeros((5, 1)))


# ---------------------------------------------------------------------- velocity cost and bounds
@pytest.mark.parametrize("mode", ["hwbc", "cwbc", "owbc"])
def test_the_velocity_cost_chooses_among_the_free_directions(mode):
    # z_0 + z_6 = 3 leaves one direction free; min c_0 z_0^2 + c_6 z_6^2 on it: z_i = 3 (1/c_i) / sum(1/c)
    cost = np.ones(N)
    cost[0], cost[6] = 1.0, 4.0
    b = _Fixed("b", [_e(0) + _e(6)], [3.0])
    wbc = WholeBodyController([b], ["b"], mode, n=N, velocity_cost=cost, weights={"b": 1.0},
                              **({"regularization": 1e-9} if mode == "owbc" else {}))
    out = wbc.step(0.0, None)
    np.testing.assert_allclose(out.zeta[[0, 6]], [2.4, 0.6], atol=1e-6)
    np.testing.assert_allclose(out.zeta[1:6], 0.0, atol=1e-9)
    assert out.levels["b"] is b._level            # the levels are reported in the task's own variables


def test_bounds_apply_to_zeta_itself_under_a_velocity_cost():
    cost = np.full(N, 4.0)
    big = _Fixed("big", np.eye(N), np.full(N, 5.0))
    bounds = (np.full(N, -2.0), np.full(N, 2.0))
    for mode in ("hwbc", "cwbc", "owbc"):
        wbc = WholeBodyController([big], ["big"], mode, n=N, bounds=bounds, velocity_cost=cost,
                                  weights={"big": 1.0})
        np.testing.assert_allclose(wbc.step(0.0, None).zeta, 2.0, atol=1e-6)
        plain = WholeBodyController([big], ["big"], mode, n=N, bounds=bounds, weights={"big": 1.0})
        np.testing.assert_allclose(plain.step(0.0, None).zeta, 2.0, atol=1e-6)


@pytest.mark.parametrize("cost", [np.zeros(N), -np.ones(N), np.full(N, np.nan), np.ones(N - 1)])
def test_a_velocity_cost_must_be_n_positive_numbers(cost):
    with pytest.raises(ParameterError, match="velocity_cost"):
        WholeBodyController(_tasks(), ["a"], "hwbc", n=N, velocity_cost=cost)


def test_solver_options_reach_the_solver():
    from uvms_wbc.solvers.exceptions import SolverOptionError
    for mode in ("hwbc", "cwbc", "owbc"):
        with pytest.raises(SolverOptionError, match="eps_abs"):
            WholeBodyController(_tasks(), ["a"], mode, n=N, weights={"a": 1.0, "b": 1.0, "c": 1.0}, eps_abs=-1.0)


# ---------------------------------------------------------------------- times, durations and what is passed on
class _FromObservation:
    """A task whose target is read from the observation: ``zeta_0 = obs["x"]``."""

    name = "obs"

    def level(self, obs, t):
        return Level.equality([_e(0)], [obs["x"]], self.name)


def test_the_observation_reaches_the_tasks_and_the_output_carries_the_diagnostics():
    for mode in ("hwbc", "cwbc", "owbc"):
        wbc = WholeBodyController([_FromObservation()], ["obs"], mode, n=N, weights={"obs": 1.0})
        out = wbc.step(0.0, {"x": 0.7})
        assert out.zeta[0] == pytest.approx(0.7, abs=1e-6)
        assert out.diagnostics.levels[0].name == "obs"


def test_changes_wait_for_their_time_and_take_their_duration():
    for change in ("add", "remove", "swap"):
        tasks = _tasks()
        wbc = WholeBodyController(tasks, ["a", "b"], "cwbc", n=N, transition_duration=10.0, activation="linear")
        if change == "add":
            wbc.add("c", 0, t=1.0, duration=0.5)
        elif change == "remove":
            wbc.remove("b", t=1.0, duration=0.5)
        else:
            wbc.swap("a", "b", t=1.0, duration=0.5)
        for t in (0.0, 0.5, 0.9):
            assert wbc.step(t, None).phase == "steady"
        assert wbc.step(1.0, None).alpha == 0.0
        assert wbc.step(1.25, None).alpha == pytest.approx(0.5)
        wbc.step(1.5, None)
        assert wbc.active == {"add": ("c", "a", "b"), "remove": ("a",), "swap": ("b", "a")}[change]


def test_the_default_transition_lasts_one_second():
    wbc = WholeBodyController(_tasks(), ["a", "b"], "cwbc", n=N, activation="linear")
    wbc.step(0.0, None)
    wbc.add("c", 0, t=0.0)
    assert wbc.step(0.0, None).alpha == 0.0
    assert wbc.step(0.5, None).alpha == pytest.approx(0.5)
    wbc.step(1.0, None)
    assert wbc.active == ("c", "a", "b")


def test_owbc_inserts_below_the_actuation_level_at_the_given_index():
    U = np.zeros((6, 1))
    U[3, 0] = 1.0
    wbc = WholeBodyController(_tasks(), ["a", "b"], "owbc", n=N, actuation=U, weights={"a": 1.0, "b": 1.0, "c": 1.0})
    wbc.add("c", 1, t=0.0)
    out = wbc.step(0.0, None)
    assert wbc.active == out.active == (ACTUATION, "a", "c", "b")
    assert out.diagnostics.names == (ACTUATION, "a", "c", "b")


def test_a_lower_bound_applies_to_zeta_under_a_velocity_cost():
    small = _Fixed("small", np.eye(N), np.full(N, -5.0))
    bounds = (np.full(N, -2.0), np.full(N, 3.0))
    for mode in ("hwbc", "owbc"):
        wbc = WholeBodyController([small], ["small"], mode, n=N, bounds=bounds, velocity_cost=np.full(N, 9.0),
                                  weights={"small": 1.0})
        np.testing.assert_allclose(wbc.step(0.0, None).zeta, -2.0, atol=1e-6)


# ---------------------------------------------------------------- a robot's controller
def _falcon():
    from uvms_wbc.sim.components import load_robot
    from uvms_wbc.sim.scenario import load_scenario

    return load_robot(load_scenario("falcon-bravo7"))


def test_for_robot_takes_the_robots_bounds_and_actuation_and_the_tasks_weights(robot):
    from uvms_wbc.observation import KinematicObserver
    from uvms_wbc.tasks import PostureTask, VehicleAttitudeTask

    falcon = _falcon()
    posture = PostureTask(np.full(falcon.n_joints, 0.2), weight=3.0, name="posture")
    attitude = VehicleAttitudeTask(weight=0.5, name="attitude")
    by_list = WholeBodyController.for_robot(falcon, [posture, attitude], [attitude, "posture"], "owbc",
                                            transition_duration=0.4)
    by_map = WholeBodyController.for_robot(falcon, {"posture": posture, "attitude": attitude},
                                           ["attitude", posture], "owbc")
    for wbc in (by_list, by_map):
        assert wbc.tasks == {"posture": posture, "attitude": attitude} and wbc.n == falcon.nv
        np.testing.assert_array_equal(wbc.bounds[0], falcon.bounds.velocity_lower)
        np.testing.assert_array_equal(wbc.bounds[1], falcon.bounds.velocity_upper)
        assert wbc.has_actuation_level and wbc.active == (ACTUATION, "attitude", "posture")
        assert wbc.weights == {"posture": 3.0, "attitude": 0.5, ACTUATION: ACTUATION_WEIGHT_FACTOR * 3.0}
    assert by_list.transition_duration == 0.4 and by_map.transition_duration == 1.0
    given = WholeBodyController.for_robot(falcon, [posture, attitude], ["posture"], "owbc",
                                          weights={"posture": 1.0, "attitude": 2.0})
    assert given.weights["attitude"] == 2.0 and given.weights[ACTUATION] == ACTUATION_WEIGHT_FACTOR * 2.0
    # a hull whose thrusters span the six axes (the paper's vehicle): no actuation level
    paper = WholeBodyController.for_robot(robot, [PostureTask(np.zeros(6))], ["posture"], "hwbc")
    assert not paper.has_actuation_level and paper.active == ("posture",)
    out = by_list.step(0.0, KinematicObserver(falcon).observe(falcon.neutral(), np.zeros(falcon.nv)))
    assert out.levels[ACTUATION].name == ACTUATION
    U = falcon.thrusters.unactuated_basis
    np.testing.assert_allclose(U.T @ out.zeta[:6], 0.0, atol=1e-5)     # OWBC: the actuation level's weight


def test_a_blended_insertion_names_its_level_and_the_stack_it_goes_to():
    tasks = _tasks()
    wbc = WholeBodyController(tasks, ["a"], "cwbc", n=N, velocity_cost=np.full(N, 4.0))
    wbc.add("b", duration=0.5, t=0.0)
    wbc.step(0.0, None)                           # the transition's first step (alpha 0)
    out = wbc.step(0.25, None)
    assert out.blending == ("b",) and out.blend_stack == ("a", "b") and 0.0 < out.alpha < 1.0
    assert [report.name for report in out.diagnostics.levels] == list(out.diagnostics.names)
    assert set(out.diagnostics.names) <= {"a", "b"} and "a" in out.diagnostics.names
    after = wbc.step(0.7, None)
    assert after.blending == () and after.blend_stack == () and after.active == ("a", "b")
    with pytest.raises(ParameterError, match="duration"):
        wbc.remove("b", duration=-0.1)
    wbc.remove("b", duration=0.0, t=0.8)          # a zero duration is a switch at once
    assert wbc.step(0.8, None).active == ("a",)


def test_add_defaults_to_the_bottom_after_the_queued_requests_and_refuses_a_stranger():
    tasks = _tasks()
    wbc = WholeBodyController(tasks, [], "hwbc", n=N, actuation=np.eye(6)[:, :1])
    wbc.add("a", t=0.0)
    wbc.add("b", t=0.0)
    assert wbc.step(0.0, None).active == (ACTUATION, "a", "b")
    from uvms_wbc.tasks import PostureTask

    stranger = PostureTask(np.zeros(1), name="a")      # a task, but not the controller's "a"
    with pytest.raises(ParameterError, match="another task object"):
        wbc.add(stranger)
