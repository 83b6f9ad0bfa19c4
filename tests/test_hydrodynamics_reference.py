"""Hydrodynamics against references written out here: Fossen's added-mass Coriolis matrix C_A(nu) built
from the blocks of M_A (Fossen 2011, eqs. 6.43-6.44), the published cylinder formulas (SIMURV) integrated
numerically along the cylinder, and the published vehicle (Romeo) coefficients."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.model import hydrodynamics as hydro
from uvms_wbc.model.parameters import LinkCoefficients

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


def element_bias(M_A: np.ndarray, nu: np.ndarray) -> np.ndarray:
    return hydro.added_mass_bias(M_A[None], nu[None], np.zeros((1, 6)))[0]


@pytest.mark.parametrize("seed", range(4))
def test_added_mass_coriolis_is_fossens_ca_for_a_full_matrix(seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    M_A = A @ A.T + np.eye(6)             # symmetric positive definite, every block coupled
    nu = rng.normal(size=6)
    np.testing.assert_allclose(element_bias(M_A, nu), fossen_coriolis(M_A, nu) @ nu, rtol=1e-12, atol=1e-12)


def test_added_mass_term_is_linear_in_the_acceleration():
    rng = np.random.default_rng(7)
    M_A = np.diag(rng.uniform(1.0, 5.0, 6))
    a0 = rng.normal(size=6)
    out = hydro.added_mass_bias(M_A[None], np.zeros((1, 6)), a0[None])[0]
    np.testing.assert_allclose(out, M_A @ a0, rtol=1e-12)


def test_vehicle_yaw_munk_moment_at_surge_and_sway(robot):
    """For a diagonal M_A and nu = (u, v, 0, 0, 0, 0), Fossen's C_A nu has one non-zero entry, the yaw
    row: (Y_v - X_u) u v, here (450 - 250) * 1 * 0.5 = +100 N m (the moment the vehicle must supply; the
    water's Munk moment on it is the opposite, turning it broadside)."""
    M_A = robot.hydro.added_mass[robot.hydro.names.index("vehicle")]
    X_u, Y_v = M_A[0, 0], M_A[1, 1]
    nu = np.array([1.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    out = element_bias(M_A, nu)
    expected = np.zeros(6)
    expected[5] = (Y_v - X_u) * 1.0 * 0.5
    np.testing.assert_allclose(out, expected, atol=1e-12)
    assert out[5] == pytest.approx(100.0)


def test_cylinder_yaw_munk_moment_at_surge_and_sway():
    cyl = hydro.Cylinder(pin.SE3.Identity(), radius=0.08, length=0.35, mass=8.0)
    M_A = hydro.cylinder_coefficients(cyl, RHO, LinkCoefficients())[0]
    u, v = 1.0, 0.5
    transverse = RHO * np.pi * 0.08**2 * 0.35
    axial = 0.1 * 8.0
    out = element_bias(M_A, np.array([u, v, 0.0, 0.0, 0.0, 0.0]))
    assert out[5] == pytest.approx((transverse - axial) * u * v, rel=1e-12)
    assert out[5] > 0.0
    np.testing.assert_allclose(out[:5], 0.0, atol=1e-12)
    # and a pitch rate with heave: the pitch row of C_A nu, (X_u - Z_w) u w
    out = element_bias(M_A, np.array([u, 0.0, 0.3, 0.0, 0.0, 0.0]))
    assert out[4] == pytest.approx((axial - transverse) * u * 0.3, rel=1e-12)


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


def test_damping_wrench_is_linear_plus_quadratic_per_axis():
    rng = np.random.default_rng(2)
    lin, quad, nu = rng.uniform(0, 5, (1, 6)), rng.uniform(0, 5, (1, 6)), rng.normal(size=(1, 6))
    out = hydro.damping_wrench(lin, quad, nu)[0]
    for k in range(6):
        assert out[k] == pytest.approx(lin[0, k] * nu[0, k] + quad[0, k] * nu[0, k] * abs(nu[0, k]))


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
