"""Contact plane: law (9) with a no-pull clamp, wrenches, parameter change during a run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uvms_wbc.contact import ContactPlane
from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError


def test_paper_wall_values() -> None:
    wall = ContactPlane.paper_wall()
    assert wall.x_e == 1.14
    assert (wall.stiffness, wall.damping) == (1000.0, 300.0)
    np.testing.assert_array_equal(wall.normal_I, [1.0, 0.0, 0.0])


@pytest.mark.parametrize("x", [0.5, 1.0, 1.139, 1.14])
def test_no_force_when_apart_or_touching(x: float) -> None:
    wall = ContactPlane.paper_wall()
    assert wall.normal_force([x, 0.2, -0.3], [0.5, 0.0, 0.0]) == 0.0
    np.testing.assert_array_equal(wall.wrench_on_robot([x, 0.2, -0.3], [0.5, 0.0, 0.0]), np.zeros(6))


def test_spring_damper_when_in() -> None:
    wall = ContactPlane.paper_wall()
    p, v = np.array([1.15, 0.1, 0.0]), np.array([0.02, 0.3, -0.1])  # 0.01 m in, 0.02 m/s deeper
    assert wall.penetration(p) == pytest.approx(0.01)
    assert wall.normal_force(p, v) == pytest.approx(300.0 * 0.02 + 1000.0 * 0.01)  # 16 N
    # tangential velocity plays no part
    assert wall.normal_force(p, [0.02, 0.0, 0.0]) == pytest.approx(16.0)


def test_clamped_at_zero_when_withdrawing_fast() -> None:
    wall = ContactPlane.paper_wall()
    p = [1.15, 0.0, 0.0]  # k x = 10 N
    assert wall.normal_force(p, [-0.02, 0, 0]) == pytest.approx(4.0)  # 10 - 6
    assert wall.normal_force(p, [-0.1, 0, 0]) == 0.0  # 10 - 30 < 0: no pull


@settings(max_examples=200, deadline=None)
@given(
    p=st.tuples(*[st.floats(-3.0, 3.0)] * 3),
    v=st.tuples(*[st.floats(-5.0, 5.0)] * 3),
    n=st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda t: np.linalg.norm(t) > 0.1),
)
def test_force_is_never_negative_and_only_inside(p: tuple, v: tuple, n: tuple) -> None:
    wall = ContactPlane([0.3, -0.1, 0.2], n, 800.0, 200.0)
    f = wall.normal_force(p, v)
    assert f >= 0.0
    if wall.penetration(p) <= 0.0:
        assert f == 0.0
    F = wall.force_on_robot(p, v)
    assert float(F @ wall.normal_I) <= 0.0  # pushes out of the wall, never in


def test_wrench_on_robot_and_about_another_point() -> None:
    n = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    wall = ContactPlane([1.0, 0.0, 0.0], n, 1000.0, 0.0)
    p_tip = np.array([1.0, 0.0, 0.0]) + 0.01 * n + np.array([0.0, 0.0, 0.3])
    w_tip = wall.wrench_on_robot(p_tip, np.zeros(3))
    np.testing.assert_allclose(w_tip, np.concatenate((-10.0 * n, np.zeros(3))), atol=1e-12)
    p_E = p_tip - np.array([0.2, -0.1, 0.36])
    w_E = wall.wrench_on_robot_about(p_tip, np.zeros(3), p_E)
    np.testing.assert_allclose(w_E[:3], w_tip[:3])
    np.testing.assert_allclose(w_E[3:], np.cross(p_tip - p_E, -10.0 * n), atol=1e-12)
    # moment about the tip itself is zero
    np.testing.assert_allclose(wall.wrench_on_robot_about(p_tip, np.zeros(3), p_tip)[3:], 0.0)


def test_parameter_change_mid_run_acts_at_once() -> None:
    wall = ContactPlane.paper_wall()
    p, v = [1.145, 0.0, 0.0], [0.0, 0.0, 0.0]
    forces = []
    for step in range(4):
        if step == 2:  # Sec. 5.2 at about 12 s
            wall.set_parameters(x_e=1.12, stiffness=600.0)
        forces.append(wall.normal_force(p, v))
    assert forces[:2] == pytest.approx([5.0, 5.0])  # 1000 * 0.005
    assert forces[2:] == pytest.approx([15.0, 15.0])  # 600 * 0.025
    assert wall.x_e == pytest.approx(1.12)
    assert wall.damping == 300.0  # untouched


def test_set_parameters_moves_plane_along_new_normal() -> None:
    wall = ContactPlane([1.0, 2.0, 3.0], [1, 0, 0], 10.0, 1.0)
    wall.set_parameters(normal_I=[0, 0, 2], x_e=0.5)
    np.testing.assert_allclose(wall.normal_I, [0, 0, 1])
    assert wall.x_e == pytest.approx(0.5)
    assert wall.penetration([0.0, 0.0, 0.6]) == pytest.approx(0.1)


def test_bad_parameters_are_refused_and_nothing_changes() -> None:
    wall = ContactPlane.paper_wall()
    with pytest.raises(ParameterError):
        wall.set_parameters(x_e=1.0, point_I=[1.0, 0, 0])
    with pytest.raises(ParameterError):
        wall.set_parameters(x_e=1.12, stiffness=-1.0)
    assert (wall.x_e, wall.stiffness) == (1.14, 1000.0)
    with pytest.raises(NonFiniteError):
        wall.set_parameters(damping=math.nan)
    with pytest.raises(ParameterError):
        ContactPlane([0, 0, 0], [0, 0, 0], 1.0, 1.0)
    with pytest.raises(ParameterError):
        ContactPlane([0, 0, 0], [1, 0, 0], 1.0, -2.0)


def test_bad_arrays() -> None:
    wall = ContactPlane.paper_wall()
    with pytest.raises(NonFiniteError):
        wall.normal_force([math.nan, 0, 0], [0, 0, 0])
    with pytest.raises(NonFiniteError):
        wall.normal_force([1.2, 0, 0], [math.inf, 0, 0])
    with pytest.raises(ShapeError):
        wall.normal_force([1.2, 0], [0, 0, 0])
    with pytest.raises(ShapeError):
        wall.wrench_on_robot_about([1.2, 0, 0], [0, 0, 0], [0, 0, 0, 0])


def test_a_scheduled_contact_change_applies_at_once() -> None:
    from uvms_wbc.contact import ContactChange

    wall = ContactPlane([1.14, 0.0, 0.0], [1.0, 0.0, 0.0], 1000.0, 300.0)
    p = [1.13, 0.0, 0.0]  # 1 cm beyond the changed wall, outside the first one
    assert wall.normal_force(p, np.zeros(3)) == 0.0
    ContactChange(12.0, 1.12, 600.0, 300.0).apply(wall)
    assert wall.normal_force(p, np.zeros(3)) == pytest.approx(600.0 * 0.01)
