"""The plant's wrapper: no external wrench is a zero wrench; forces and wrenches given as integers act as the
same floats; a robot without a tool frame; a Python wrench held over the step by both integrators, against the
Python oracle that holds it (tests/_python_plant.py), and what the hold costs next to re-evaluating it at every
RK4 stage."""

import numpy as np
import pytest

from uvms_wbc.sim.plant import Plant


def _start(robot):
    q = robot.configuration(position=[0.1, -0.2, 2.0], rpy=[0.1, 0.0, 0.3])
    v = 0.05 * np.arange(robot.nv, dtype=float)
    return q, v


@pytest.mark.parametrize("method", ["semi-implicit-euler", "rk4"])
def test_no_external_wrench_is_a_zero_wrench(robot, method):
    q, v = _start(robot)
    tau = np.linspace(-20.0, 20.0, robot.nv)
    a, b = Plant(robot, q, v, method=method), Plant(robot, q, v, method=method)
    for _ in range(5):
        a.step(tau, None, 1e-3)
        b.step(tau, lambda r, vv: np.zeros(6), 1e-3)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.v, b.v, rtol=0, atol=1e-12)
    assert not np.allclose(a.v, v)          # it moved


def test_integer_forces_and_wrenches_act_as_floats(robot):
    q, v = _start(robot)
    tau = np.arange(-6, robot.nv - 6)                   # integers [N, N m]
    wrench = np.array([3, -2, 1, 0, 1, 0])
    a, b = Plant(robot, q, v), Plant(robot, q, v)
    for _ in range(3):
        a.step(tau, lambda r, vv: wrench, 1e-3)
        b.step(tau.astype(float), lambda r, vv: wrench.astype(float), 1e-3)
    np.testing.assert_array_equal(a.v, b.v)
    np.testing.assert_array_equal(a.q, b.q)


def test_a_robot_without_a_tool_frame_moves_as_with_one(tmp_path):
    """The tool frame is only the contact point: without one (``tool = ""``) the plant steps exactly as the same
    robot with its tool at E does, with no contact."""
    from pathlib import Path

    from uvms_wbc.model import load_uvms

    data = Path(__file__).parent / "data"
    text = (data / "box_arm.toml").read_text()
    assert 'tool = "ee"' in text
    (tmp_path / "no_tool.toml").write_text(text.replace('tool = "ee"', 'tool = ""'))
    bare = load_uvms(data / "box_arm.urdf", tmp_path / "no_tool.toml")
    tooled = load_uvms(data / "box_arm.urdf", data / "box_arm.toml")
    assert bare.tool_frame_id is None and tooled.tool_frame_id is not None
    q, v = _start(tooled)
    tau = np.linspace(-5.0, 5.0, tooled.nv)
    a, b = Plant(bare, q, v), Plant(tooled, q, v)
    for _ in range(5):
        a.step(tau, None, 1e-3)
        b.step(tau, None, 1e-3)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.v, b.v)


def _spring_on_e(anchor: np.ndarray, stiffness: float = 400.0, damping: float = 40.0):
    """A Python wrench on E [N]: a spring-damper pulling E's origin to ``anchor`` (in I), read from the frames
    the plant's robot holds, so it changes with the state within a step."""
    def external(r, vv):
        placement, J = r.frame_state(r.ee_frame_id)
        f = -stiffness * (placement.translation - anchor) - damping * (J[:3] @ vv)
        return np.concatenate([f, np.zeros(3)])
    return external


@pytest.mark.parametrize("method", ["semi-implicit-euler", "rk4"])
def test_a_python_wrench_is_held_over_the_step(robot, method):
    """The wrench is evaluated once per step, at the start state, and held (a zero-order hold): the compiled
    step equals the Python oracle that holds it, to 1e-12 of the O(1) state, with one call per step."""
    from _python_plant import PythonPlant

    q, v = _start(robot)
    anchor = robot.ee_placement(q).translation + np.array([0.05, -0.03, 0.02])
    tau = robot.restoring_forces(q)
    spring, calls = _spring_on_e(anchor), []

    def external(r, vv):
        calls.append(1)
        return spring(r, vv)

    plant = Plant(robot, q, v, method=method, thruster_lag=0.05)
    oracle = PythonPlant(robot, q, v, method, thruster_lag=0.05, hold=True)
    free = Plant(robot, q, v, method=method, thruster_lag=0.05)
    for k in range(50):
        plant.step(tau, external, 1e-3)
        oracle.step(tau, spring, 1e-3)
        free.step(tau, None, 1e-3)
        assert len(calls) == k + 1
        np.testing.assert_allclose(plant.q, oracle.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(plant.v, oracle.v, rtol=0, atol=1e-12)
    assert np.linalg.norm(plant.v - free.v) > 1e-3      # the spring acted


def test_holding_the_wrench_differs_from_re_evaluating_it_by_first_order_in_dt(robot):
    """RK4 with the wrench held against RK4 with it re-evaluated at every stage (the Python oracle): over
    0.1 s the gap halves with dt (first order: the wrench's change within a step), and it is small next to
    what the wrench does."""
    from _python_plant import PythonPlant

    q, v = _start(robot)
    anchor = robot.ee_placement(q).translation + np.array([0.05, -0.03, 0.02])
    tau = robot.restoring_forces(q)

    def run(plant, dt, external):
        for _ in range(round(0.1 / dt)):
            plant.step(tau, external, dt)
        return plant.v

    spring = _spring_on_e(anchor)
    held = {dt: run(Plant(robot, q, v, method="rk4"), dt, spring) for dt in (1e-3, 5e-4)}
    gaps = [np.linalg.norm(held[dt] - run(PythonPlant(robot, q, v, "rk4"), dt, spring)) for dt in (1e-3, 5e-4)]
    assert gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.2)
    effect = np.linalg.norm(held[5e-4] - run(Plant(robot, q, v, method="rk4"), 5e-4, None))
    assert gaps[1] < 1e-2 * effect
