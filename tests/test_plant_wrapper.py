"""The plant's wrapper: no external wrench is a zero wrench; forces and wrenches given as integers act as the
same floats; what the Python stage function of an ``rk4`` step is handed; the state setters."""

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
