"""The contact wrench the plant applies about E, and the paper's disturbance, against hand computations."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.scene import Scene
from uvms_wbc.sim.disturbance import paper_disturbance


@pytest.fixture(scope="module")
def scene():
    return Scene.default()


def _pressing_state(scene, depth: float, rng):
    """A configuration with the tool tip ``depth`` [m] into the wall (vehicle moved along the normal, joints
    perturbed so E's axis is not along the normal) and a random velocity."""
    r = scene.robot
    q = scene.initial_configuration()
    q = r.integrate(q, np.concatenate([np.zeros(6), rng.uniform(-0.2, 0.2, r.n_joints)]), 1.0)
    n = scene.contact.normal_I
    gap = scene.contact.x_e - float(n @ r.tool_placement(q).translation)
    q[:3] += (gap + depth) * n
    return q, 0.002 * rng.normal(size=r.nv)


def _tip_velocity_fd(robot, q, v, h=1e-7):
    """The tool tip's velocity in I by central differences of its position along q (+) v t."""
    plus = robot.tool_placement(robot.integrate(q, v, h)).translation
    minus = robot.tool_placement(robot.integrate(q, v, -h)).translation
    return (plus - minus) / (2.0 * h)


@pytest.mark.parametrize("seed", range(4))
def test_the_plants_contact_wrench_is_the_tip_force_moved_to_e(scene, seed):
    rng = np.random.default_rng(seed)
    r = scene.robot
    q, v = _pressing_state(scene, 0.004, rng)
    pin.computeJointJacobians(r.model, r.data, q)  # what the plant does before it asks for the wrench
    w = scene.contact_wrench_from_data(r, v)
    # hand computation: law (9) at the tip, force -f n on the robot, moment (p_tip - p_E) x F
    p_tip = r.tool_placement(q).translation
    p_E = r.ee_placement(q).translation
    n = scene.contact.normal_I
    x = float((p_tip - scene.contact.point_I) @ n)
    xdot = float(_tip_velocity_fd(r, q, v) @ n)
    f = max(0.0, scene.contact.damping * xdot + scene.contact.stiffness * x)
    assert x == pytest.approx(0.004, abs=1e-9) and f > 0.5
    F = -f * n
    M = np.cross(p_tip - p_E, F)
    np.testing.assert_allclose(w[:3], F, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(w[3:], M, rtol=1e-6, atol=1e-8)
    assert np.linalg.norm(M) > 1e-2 * f           # the lever is not along the force: a real moment
    # the same wrench from the other path (no data cached) agrees
    np.testing.assert_allclose(scene.contact_wrench(q, v), w, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_the_wrench_about_e_does_the_work_of_the_tip_force(scene, seed):
    """Mapped through E's Jacobian, the wrench about E gives the same generalized force as the tip force
    through the tip's Jacobian (virtual work): J_E^T [F; r x F] = J_tip,lin^T F."""
    rng = np.random.default_rng(10 + seed)
    r = scene.robot
    q, v = _pressing_state(scene, 0.006, rng)
    pin.computeJointJacobians(r.model, r.data, q)
    w = scene.contact_wrench_from_data(r, v)
    J_E = r.frame_jacobian(q, r.ee_frame_id)
    J_tip = r.frame_jacobian(q, r.tool_frame_id)
    np.testing.assert_allclose(J_E.T @ w, J_tip[:3].T @ w[:3], rtol=1e-9, atol=1e-9)


def test_no_contact_no_wrench(scene):
    r = scene.robot
    q = scene.initial_configuration()               # camera 0.5 m from the wall: the tip is out
    v = np.zeros(r.nv)
    pin.computeJointJacobians(r.model, r.data, q)
    np.testing.assert_array_equal(scene.contact_wrench_from_data(r, v), np.zeros(6))


# ---------------------------------------------------------------------- disturbance
def test_the_disturbance_is_the_papers_rotating_force_in_y_and_z():
    """f_d = [0, A sin(w t), A cos(w t), 0, 0, 0]: fitted on one period, y has amplitude A in phase with
    sin(w t), z amplitude A in phase with cos(w t), the rest is zero."""
    A, w = 10.0, 0.6
    t = np.linspace(0.0, 2.0 * np.pi / w, 400, endpoint=False) + 0.37
    f = np.array([paper_disturbance(tk) for tk in t])
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, f, rcond=None)[0]             # (3 basis, 6 channels)
    expected = np.zeros((3, 6))
    expected[0, 1] = A          # y = A sin
    expected[1, 2] = A          # z = A cos
    np.testing.assert_allclose(coef, expected, atol=1e-9)
    np.testing.assert_allclose(paper_disturbance(0.0), [0.0, 0.0, A, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(paper_disturbance(np.pi / (2 * w)), [0.0, A, 0.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_the_disturbance_takes_its_amplitude_and_frequency():
    f = paper_disturbance(1.0, amplitude=3.0, frequency=2.0)
    np.testing.assert_allclose(f, [0.0, 3.0 * np.sin(2.0), 3.0 * np.cos(2.0), 0.0, 0.0, 0.0], atol=1e-12)


def test_the_disturbance_acts_on_e_in_i(scene):
    """The plant maps f_d with E's world-aligned Jacobian: a force along y_I at E moves E's origin along
    y_I, not along a body axis (checked on the forward dynamics from rest, contact off)."""
    r = scene.robot.with_options(damping=False, friction=False)
    q = r.configuration(rpy=[0.0, 0.0, 0.9], joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))
    v = np.zeros(r.nv)
    g = r.restoring_forces(q)
    a = r.forward_dynamics(q, v, g, paper_disturbance(np.pi / (2 * 0.6)))
    J = r.frame_jacobian(q, r.ee_frame_id)
    # at rest with the restoring forces cancelled, the generalized force is J^T f: M a = J^T f, and the push
    # along +y_I accelerates E's origin along +y_I (positive work)
    M = r.mass_matrix(q)
    np.testing.assert_allclose(M @ a, J.T @ np.array([0.0, 10.0, 0.0, 0, 0, 0]), atol=1e-8)
    assert (J @ a)[1] > 0.0


# ---------------------------------------------------------------------- changes and checks
def test_a_contact_change_moves_the_plane_and_sets_both_coefficients():
    from uvms_wbc.contact import ContactChange, ContactPlane

    wall = ContactPlane.paper_wall()
    ContactChange(12.0, x_e=1.12, stiffness=600.0, damping=250.0).apply(wall)
    assert (wall.x_e, wall.stiffness, wall.damping) == pytest.approx((1.12, 600.0, 250.0))
    # law (9) with the new numbers: 5 mm past the new plane, moving in at 0.01 m/s
    assert wall.normal_force([1.125, 0.3, 2.0], [0.01, 0.0, 0.0]) == pytest.approx(600 * 0.005 + 250 * 0.01)


def test_a_plane_given_by_a_point_and_a_normal():
    from uvms_wbc.contact import ContactPlane

    wall = ContactPlane.paper_wall()
    wall.set_parameters(point_I=[0.0, 0.0, 3.0], normal_I=[0.0, 0.0, 2.0])      # the floor z = 3 (NED: below)
    np.testing.assert_allclose(wall.normal_I, [0.0, 0.0, 1.0])
    assert wall.penetration([5.0, -1.0, 3.02]) == pytest.approx(0.02)
    assert wall.x_e == pytest.approx(3.0)
    wall.set_parameters(x_e=3.5)                                                 # moved along its normal
    assert wall.penetration([0.0, 0.0, 3.52]) == pytest.approx(0.02)


def test_bad_contact_arguments_are_named():
    from uvms_wbc.contact import ContactPlane
    from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError

    wall = ContactPlane.paper_wall()
    with pytest.raises(ParameterError, match="x_e or point_I"):
        wall.set_parameters(x_e=1.0, point_I=[1.0, 0.0, 0.0])
    with pytest.raises(NonFiniteError, match="x_e"):
        wall.set_parameters(x_e=np.nan)
    with pytest.raises(ParameterError, match="stiffness"):
        wall.set_parameters(stiffness=-1.0)
    with pytest.raises(ParameterError, match="damping"):
        wall.set_parameters(damping=-1.0)
    with pytest.raises(ShapeError, match="point_I"):
        wall.set_parameters(point_I=[1.0, 0.0])
    assert (wall.x_e, wall.stiffness, wall.damping) == pytest.approx((1.14, 1000.0, 300.0))   # nothing applied


def test_in_contact_means_strictly_past_the_plane():
    from uvms_wbc.contact import ContactPlane

    wall = ContactPlane.paper_wall()
    assert wall.in_contact([1.1401, 0.0, 0.0]) and not wall.in_contact([1.14, 0.0, 0.0])
    assert not wall.in_contact([1.0, 5.0, -2.0])


@pytest.mark.parametrize("seed", range(3))
def test_the_wrench_about_a_point_is_r_cross_f_for_an_oblique_wall(seed):
    from uvms_wbc.contact import ContactPlane

    rng = np.random.default_rng(seed)
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    wall = ContactPlane(rng.normal(size=3), n, 800.0, 200.0)
    p_tip = wall.point_I + 0.01 * n + 0.3 * np.cross(n, rng.normal(size=3))   # 1 cm in, off the point
    v_tip = 0.02 * n
    p_ref = p_tip + rng.normal(size=3)
    w = wall.wrench_on_robot_about(p_tip, v_tip, p_ref)
    F = -(800.0 * 0.01 + 200.0 * 0.02) * n
    np.testing.assert_allclose(w[:3], F, rtol=1e-12)
    np.testing.assert_allclose(w[3:], np.cross(p_tip - p_ref, F), rtol=1e-12, atol=1e-14)


def test_bad_points_are_named():
    from uvms_wbc.contact import ContactPlane
    from uvms_wbc.exceptions import ParameterError, ShapeError

    with pytest.raises(ShapeError, match="point_I"):
        ContactPlane([1.0, 0.0], [1.0, 0.0, 0.0], 1.0, 1.0)
    with pytest.raises(ParameterError, match="damping"):
        ContactPlane([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.0, -1.0)
    wall = ContactPlane.paper_wall()
    with pytest.raises(ShapeError, match="p_tip_I"):
        wall.wrench_on_robot_about([1.0, 0.0], np.zeros(3), np.zeros(3))
    with pytest.raises(ShapeError, match="p_ref_I"):
        wall.wrench_on_robot_about(np.zeros(3), np.zeros(3), [0.0])


def test_bad_velocities_and_normals_are_named():
    from uvms_wbc.contact import ContactPlane
    from uvms_wbc.exceptions import NonFiniteError, ParameterError, ShapeError

    wall = ContactPlane.paper_wall()
    with pytest.raises(ShapeError, match="v_tip_I"):
        wall.normal_force([1.2, 0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ShapeError, match="p_tip_I"):
        wall.penetration([1.2, 0.0])
    with pytest.raises(ShapeError, match="normal_I"):
        ContactPlane([1.0, 0.0, 0.0], [1.0, 0.0], 1.0, 1.0)
    with pytest.raises(ParameterError, match="normal_I"):
        ContactPlane([1.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0, 1.0)
    with pytest.raises(NonFiniteError, match="stiffness"):
        ContactPlane([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], np.nan, 1.0)
    with pytest.raises(ParameterError, match="stiffness"):
        ContactPlane([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], -2.0, 1.0)
