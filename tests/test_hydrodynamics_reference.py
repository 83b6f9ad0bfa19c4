"""Hydrodynamics against references written out here: Fossen's added-mass Coriolis matrix C_A(nu) built
from the blocks of M_A (Fossen 2011, eqs. 6.43-6.44), a rigid body's own dynamics (Pinocchio's) for an
added-mass matrix that is one, the damping law axis by axis, the published cylinder formulas (SIMURV)
integrated numerically along the cylinder, and the published vehicle (Romeo) coefficients. The element terms
are read through the public dynamics (``UVMS.nonlinear_effects``, ``UVMS.mass_matrix``: the compiled ones) of a
robot whose one hydrodynamic element, the vehicle's at B's origin, carries the coefficients under test."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_state, rounding_scales

from uvms_wbc.model import hydrodynamics as hydro
from uvms_wbc.model.parameters import LinkCoefficients
from uvms_wbc.model.robot import UVMS

RHO = 1025.0


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def fossen_coriolis(M_A: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Fossen's C_A(nu) (6, 6) for a symmetric added-mass matrix, nu = [linear; angular]:
    [[0, -S(A11 nu1 + A12 nu2)], [-S(A11 nu1 + A12 nu2), -S(A21 nu1 + A22 nu2)]]."""
    p1 = M_A[:3, :3] @ nu[:3] + M_A[:3, 3:] @ nu[3:]
    p2 = M_A[3:, :3] @ nu[:3] + M_A[3:, 3:] @ nu[3:]
    C = np.zeros((6, 6))
    C[:3, 3:] = -skew(p1)
    C[3:, :3] = -skew(p1)
    C[3:, 3:] = -skew(p2)
    return C


def one_element(robot: UVMS, added_mass: np.ndarray | None = None, linear: np.ndarray | None = None,
                quadratic: np.ndarray | None = None) -> UVMS:
    """``robot`` with every hydrodynamic coefficient zero but the vehicle element's (at B's origin, axes along
    B's) given ones; damping on iff damping coefficients are given, no joint friction."""
    el = robot.hydro
    assert el.names[0] == "vehicle" and int(el.joint[0]) == 1 and el.placement[0].isIdentity()

    def only_vehicle(shape: tuple[int, ...], value: np.ndarray | None) -> np.ndarray:
        out = np.zeros((el.count, *shape))
        if value is not None:
            out[0] = value
        return out

    elements = replace(el, added_mass=only_vehicle((6, 6), added_mass), linear_damping=only_vehicle((6,), linear),
                       quadratic_damping=only_vehicle((6,), quadratic))
    damped = linear is not None or quadratic is not None
    return UVMS(robot.model, robot.visual_model, elements, robot.params, robot.urdf_text, damping=damped,
                friction=False)


def element_wrench(robot: UVMS, nu: np.ndarray, **coefficients: np.ndarray) -> np.ndarray:
    """The (6,) wrench at B the vehicle element's coefficients add to ``n`` at the body twist ``nu`` (vehicle
    level at the origin, joints still): ``n`` with them minus ``n`` without, which cancels every rigid-body and
    restoring term. Checks that nothing reaches the joints (the element's Jacobian is B's)."""
    with_it, without = one_element(robot, **coefficients), one_element(robot)
    q, v = robot.neutral(), np.concatenate([nu, np.zeros(robot.n_joints)])
    n_with, n_without = with_it.nonlinear_effects(q, v), without.nonlinear_effects(q, v)
    tol = 1e-12 * rounding_scales(without, without.mass_matrix(q), n_without, v)[1]
    np.testing.assert_allclose(n_with[6:], n_without[6:], rtol=0, atol=tol)
    return n_with[:6] - n_without[:6]


@pytest.fixture(scope="module")
def element_bias(robot):
    """``(M_A, nu) -> nu x* (M_A nu)`` [N, N m]: the added-mass Coriolis wrench of the vehicle element at B (its
    acceleration at zero joint acceleration is zero: the free flyer's bias acceleration is)."""
    def bias(M_A: np.ndarray, nu: np.ndarray) -> np.ndarray:
        return element_wrench(robot, nu, added_mass=M_A)
    return bias


def _tolerance(robot: UVMS, nu: np.ndarray) -> float:
    """1e-12 of the terms ``n`` sums at the twist ``nu`` (see conftest.rounding_scales)."""
    q, v = robot.neutral(), np.concatenate([nu, np.zeros(robot.n_joints)])
    M, n = robot.dynamics(q, v)
    return 1e-12 * rounding_scales(robot, M, n, v)[1]


@pytest.mark.parametrize("seed", range(4))
def test_added_mass_coriolis_is_fossens_ca_for_a_full_matrix(robot, element_bias, seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    M_A = A @ A.T + np.eye(6)             # symmetric positive definite, every block coupled
    nu = rng.normal(size=6)
    np.testing.assert_allclose(element_bias(M_A, nu), fossen_coriolis(M_A, nu) @ nu, rtol=0,
                               atol=_tolerance(robot, nu))
    # and the mass matrix gains M_A on the vehicle's block, nothing elsewhere
    q = robot.neutral()
    gain = one_element(robot, added_mass=M_A).mass_matrix(q) - one_element(robot).mass_matrix(q)
    expected = np.zeros((robot.nv, robot.nv))
    expected[:6, :6] = M_A
    np.testing.assert_allclose(gain, expected, rtol=0, atol=1e-12 * np.abs(np.diag(robot.mass_matrix(q))).max())


def _spatial_inertia(rng: np.random.Generator) -> pin.Inertia:
    """A random rigid body: mass [kg], centre of mass [m] and rotational inertia [kg m^2] about it."""
    A = rng.normal(size=(3, 3))
    return pin.Inertia(float(rng.uniform(1.0, 5.0)), rng.normal(scale=0.1, size=3), 0.1 * (A @ A.T + np.eye(3)))


@pytest.mark.parametrize("element", ["link2_0", "link4_0", "link6_0"])
def test_an_added_mass_that_is_a_rigid_bodys_inertia_acts_as_that_body(robot, element):
    """``M_A a0 + nu x* (M_A nu)`` is the rigid-body bias wrench when M_A is a rigid body's spatial inertia:
    the element then moves exactly as that body fixed to its link would, which Pinocchio's rigid-body
    algorithms compute. Compared: M, and n(q, v) - n(q, 0) (the body's weight, absent from the added mass,
    cancels), on a moving arm (the element's acceleration a0 at zero joint acceleration is not zero)."""
    rng = np.random.default_rng(len(element))
    e = robot.hydro.names.index(element)
    j = int(robot.hydro.joint[e])
    body = _spatial_inertia(rng)                           # in the element frame, about its origin
    el = robot.hydro
    added = np.zeros_like(el.added_mass)
    added[e] = body.matrix()
    quiet = replace(el, added_mass=np.zeros_like(el.added_mass))
    as_added = UVMS(robot.model, robot.visual_model, replace(el, added_mass=added), robot.params, robot.urdf_text,
                    damping=False, friction=False)
    model = robot.model.copy()
    model.inertias[j] = model.inertias[j] + el.placement[e].act(body)
    as_rigid = UVMS(model, robot.visual_model, quiet, robot.params, robot.urdf_text, damping=False, friction=False)
    for _ in range(3):
        q, v = random_state(robot, rng, speed=1.0)
        M, n = as_rigid.dynamics(q, v)
        scale_M, scale_n = rounding_scales(as_rigid, M, n, v)
        np.testing.assert_allclose(as_added.mass_matrix(q), M, rtol=0, atol=1e-12 * scale_M)
        bias_added = as_added.nonlinear_effects(q, v) - as_added.restoring_forces(q)
        bias_rigid = n - as_rigid.restoring_forces(q)
        assert np.abs(bias_rigid).max() > 1e-3 * scale_n         # the velocity terms are really there
        np.testing.assert_allclose(bias_added, bias_rigid, rtol=0, atol=1e-12 * scale_n)


def test_vehicle_yaw_munk_moment_at_surge_and_sway(robot, element_bias):
    """For a diagonal M_A and nu = (u, v, 0, 0, 0, 0), Fossen's C_A nu has one non-zero entry, the yaw
    row: (Y_v - X_u) u v, here (450 - 250) * 1 * 0.5 = +100 N m (the moment the vehicle must supply; the
    water's Munk moment on it is the opposite, turning it broadside)."""
    M_A = robot.hydro.added_mass[robot.hydro.names.index("vehicle")]
    X_u, Y_v = M_A[0, 0], M_A[1, 1]
    nu = np.array([1.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    out = element_bias(M_A, nu)
    expected = np.zeros(6)
    expected[5] = (Y_v - X_u) * 1.0 * 0.5
    np.testing.assert_allclose(out, expected, rtol=0, atol=_tolerance(robot, nu))
    assert out[5] == pytest.approx(100.0)


def test_cylinder_yaw_munk_moment_at_surge_and_sway(robot, element_bias):
    cyl = hydro.Cylinder(pin.SE3.Identity(), radius=0.08, length=0.35, mass=8.0)
    M_A = hydro.cylinder_coefficients(cyl, RHO, LinkCoefficients())[0]
    u, v = 1.0, 0.5
    transverse = RHO * np.pi * 0.08**2 * 0.35
    axial = 0.1 * 8.0
    nu = np.array([u, v, 0.0, 0.0, 0.0, 0.0])
    out, tol = element_bias(M_A, nu), _tolerance(robot, nu)
    assert out[5] == pytest.approx((transverse - axial) * u * v, rel=0, abs=tol)
    assert out[5] > 0.0
    np.testing.assert_allclose(out[:5], 0.0, rtol=0, atol=tol)
    # and a pitch rate with heave: the pitch row of C_A nu, (X_u - Z_w) u w
    nu = np.array([u, 0.0, 0.3, 0.0, 0.0, 0.0])
    out = element_bias(M_A, nu)
    assert out[4] == pytest.approx((axial - transverse) * u * 0.3, rel=0, abs=_tolerance(robot, nu))


def test_the_uvms_adds_every_elements_munk_moment_to_the_vehicle(robot):
    """A pure translation of the whole UVMS (joints still): the rigid-body Coriolis terms vanish, so
    n(q, v) - n(q, 0) without damping is the sum over the elements of Fossen's C_A(nu_e) nu_e, each moved
    from its element frame to B with the element's placement (computed here from the joint placements)."""
    r = robot.with_options(damping=False, friction=False)
    q = r.configuration(joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))   # B = I
    v = np.zeros(r.nv)
    v[:3] = [1.0, 0.5, 0.2]
    got = r.nonlinear_effects(q, v) - r.nonlinear_effects(q, np.zeros(r.nv))
    data = r.model.createData()
    pin.forwardKinematics(r.model, data, q)
    expected = np.zeros(6)
    for e in range(r.hydro.count):
        T_B_e = data.oMi[int(r.hydro.joint[e])] * r.hydro.placement[e]     # element frame in B (= I here)
        R, p = T_B_e.rotation, T_B_e.translation
        nu_e = np.concatenate([R.T @ v[:3], np.zeros(3)])
        w_e = fossen_coriolis(r.hydro.added_mass[e], nu_e) @ nu_e
        f, m = R @ w_e[:3], R @ w_e[3:]
        expected += np.concatenate([f, m + np.cross(p, f)])
    np.testing.assert_allclose(got[:6], expected, rtol=1e-9, atol=1e-9)
    # the vehicle's own share at this speed: (Y_v - X_u) u v = 200 * 0.5 = 100 N m in yaw, the links more
    assert got[5] > 100.0


# ---------------------------------------------------------------------- published coefficients
def _quad(f, a: float, b: float, k: int = 20001) -> float:
    x = np.linspace(a, b, k)
    return float(np.trapezoid(f(x), x))


@pytest.mark.parametrize(("radius", "length", "mass"), [(0.08, 0.35, 8.0), (0.05, 0.25, 3.0), (0.06, 0.1, 4.0)])
def test_cylinder_coefficients_are_simurvs_term_by_term(radius, length, mass):
    coeffs = LinkCoefficients(axial_added_mass_ratio=0.1, skin_friction=0.4, drag_coefficient=0.6)
    M_A, D_l, D_q, V = hydro.cylinder_coefficients(hydro.Cylinder(pin.SE3.Identity(), radius, length, mass),
                                                   RHO, coeffs)
    area = np.pi * radius**2
    half = length / 2.0
    # strip theory along the axis x in [-L/2, L/2]: each slice dx has transverse added mass rho pi r^2 dx
    strip_mass = _quad(lambda x: RHO * area * np.ones_like(x), -half, half)
    strip_inertia = _quad(lambda x: RHO * area * x**2, -half, half)
    # cross-flow drag of a slice at lever x turning at rate w: (rho Cd / 2) (2 r dx) (w x)|w x|, moment x dF
    strip_drag = _quad(lambda x: 0.5 * RHO * 0.6 * 2.0 * radius * np.abs(x) ** 3, -half, half)
    np.testing.assert_allclose(np.diag(M_A), [0.1 * mass, strip_mass, strip_mass, 0.0, strip_inertia,
                                              strip_inertia], rtol=1e-6)
    np.testing.assert_array_equal(M_A, np.diag(np.diag(M_A)))
    side_area = 2.0 * np.pi * radius * length
    np.testing.assert_allclose(D_l, [0.4 * side_area] * 3 + [0.0] * 3, rtol=1e-12)
    np.testing.assert_allclose(D_q, [0.5 * RHO * 0.6 * area, 0.5 * RHO * 0.6 * 2 * radius * length,
                                     0.5 * RHO * 0.6 * 2 * radius * length, 0.0, strip_drag, strip_drag],
                               rtol=1e-6)
    assert V == pytest.approx(area * length)


def test_vehicle_coefficients_are_romeos(robot):
    """Romeo (Caccia et al. 2000): rigid + added mass diag(700, 900, 1000) kg with m = 450 kg and rigid +
    added inertia 93 kg m^2; damping as published; displaced volume B / (rho g)."""
    vp = robot.params.vehicle
    M_A, D_l, D_q, V, r_b = hydro.vehicle_coefficients(vp, RHO, 9.81)
    np.testing.assert_allclose(np.diag(M_A)[:3] + 450.0, [700.0, 900.0, 1000.0])
    np.testing.assert_allclose(np.diag(M_A)[3:] + np.asarray(vp.inertia), [93.0, 93.0, 93.0])
    np.testing.assert_allclose(D_l, [50.0, 150.0, 115.0, 24.0, 24.0, 24.0])
    np.testing.assert_allclose(D_q, [320.0, 360.0, 430.0, 31.0, 31.0, 31.0])
    assert V * RHO * 9.81 == pytest.approx(vp.buoyancy)
    np.testing.assert_allclose(r_b, [0.0, 0.0, -0.1])


def test_damping_wrench_is_linear_plus_quadratic_per_axis(robot):
    rng = np.random.default_rng(2)
    lin, quad, nu = rng.uniform(0, 5, 6), rng.uniform(0, 5, 6), rng.normal(size=6)
    out = element_wrench(robot, nu, linear=lin, quadratic=quad)
    tol = _tolerance(robot, nu)
    for k in range(6):
        assert out[k] == pytest.approx(lin[k] * nu[k] + quad[k] * nu[k] * abs(nu[k]), rel=0, abs=tol)
    assert nu @ out > 0.0                  # it resists: positive power drawn from the motion


def test_the_cylinder_filling_a_box_lies_along_its_longest_side():
    centre, axis, radius, length = hydro.box_to_cylinder(np.array([-1.0, 0.0, 2.0]), np.array([3.0, 1.0, 2.5]))
    np.testing.assert_allclose(centre, [1.0, 0.5, 2.25])
    np.testing.assert_allclose(axis, [1.0, 0.0, 0.0])
    assert radius == pytest.approx(0.5 * (1.0 + 0.5) / 2.0)       # half the mean of the two other sides
    assert length == pytest.approx(4.0)
    _, axis, _, length = hydro.box_to_cylinder([0.0, 0.0, -3.0], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(axis, [0.0, 0.0, 1.0])
    assert length == pytest.approx(6.0)


@pytest.mark.parametrize("axis", [[3.0, 0, 0], [0, 0, -2.0], [0, 0.5, 0], [1.0, -2.0, 0.5], [0.1, 0.2, 4.0]])
def test_axis_to_x_is_a_rotation_whose_x_column_is_the_axis(axis):
    """Any orthonormal completion is right for a cylinder (its two transverse coefficients are equal)."""
    R = hydro.axis_to_x(np.array(axis))
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 0], np.array(axis) / np.linalg.norm(axis), atol=1e-12)


def test_the_displaced_water_model_is_each_bodys_water_at_its_centre_of_buoyancy(robot):
    """Built here from the elements: each joint's body of water has mass rho * (sum of its volumes) at the
    volume-weighted mean of its elements' centres of buoyancy (in the joint frame); no rotational inertia."""
    el = robot.hydro
    water = hydro.displaced_water_model(robot.model, el, RHO)
    for j in range(robot.model.njoints):
        idx = [e for e in range(el.count) if int(el.joint[e]) == j]
        if not idx:
            assert water.inertias[j].mass == 0.0
            continue
        vol = np.array([el.volume[e] for e in idx])
        centres = np.array([el.placement[e].rotation @ el.center_of_buoyancy[e] + el.placement[e].translation
                            for e in idx])
        assert water.inertias[j].mass == pytest.approx(RHO * vol.sum())
        np.testing.assert_allclose(water.inertias[j].lever, (vol @ centres) / vol.sum(), atol=1e-12)
        np.testing.assert_allclose(water.inertias[j].inertia, np.zeros((3, 3)), atol=1e-12)


def test_element_action_matrices_map_joint_twists_into_the_element_frame(robot):
    X = robot.hydro.action_stack()
    assert X.shape == (robot.hydro.count, 6, 6)
    rng = np.random.default_rng(3)
    for e in range(robot.hydro.count):
        T = robot.hydro.placement[e]                       # joint -> element
        v, w = rng.normal(size=3), rng.normal(size=3)      # joint-frame twist at the joint origin
        w_e = T.rotation.T @ w
        v_e = T.rotation.T @ (v + np.cross(w, T.translation))
        np.testing.assert_allclose(X[e] @ np.concatenate([v, w]), np.concatenate([v_e, w_e]), atol=1e-12)
