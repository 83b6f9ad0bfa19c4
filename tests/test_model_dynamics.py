"""Mass matrix, restoring forces and energy of the UVMS, against independent computations; its forward
dynamics against the Python oracle (tests/_python_dynamics.py); and the one implementation of the dynamics,
the compiled one, kept so."""

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _python_dynamics import python_dynamics, python_forward_dynamics
from _python_integrators import rk4_step
from conftest import random_state, rounding_scales

import uvms_wbc
from uvms_wbc.exceptions import NonFiniteError
from uvms_wbc.model.robot import UVMS

SEEDS = range(6)


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_is_spd_and_added_mass_only_adds(robot, seed):
    q, _ = random_state(robot, np.random.default_rng(seed))
    M = robot.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0.0
    rigid = pin.crba(robot.model, robot.model.createData(), q)
    rigid = np.triu(rigid) + np.triu(rigid, 1).T
    assert np.linalg.eigvalsh(M - rigid).min() > -1e-9
    # the vehicle's own added mass shows on the base block when the arm is folded away
    assert np.trace(M - rigid) > robot.params.vehicle.added_mass.sum()


@pytest.mark.parametrize("seed", SEEDS)
def test_kinetic_energy_is_the_sum_over_bodies(robot, seed):
    """v^T M v / 2 = rigid-body energy + sum over elements of nu_e^T M_A,e nu_e / 2, element twists
    computed from Pinocchio's joint velocities and the element placements (no Jacobians)."""
    q, v = random_state(robot, np.random.default_rng(seed))
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    rigid = pin.computeKineticEnergy(robot.model, data, q, v)
    added = 0.0
    for j, placement, m_a in zip(
        robot.hydro.joint, robot.hydro.placement, robot.hydro.added_mass, strict=True
    ):
        nu = placement.actInv(data.v[int(j)]).vector
        added += 0.5 * nu @ m_a @ nu
    assert robot.kinetic_energy(q, v) == pytest.approx(rigid + added, rel=1e-12)


def fossen_restoring(W, B, r_g, r_b, roll, pitch):
    """Fossen (2011) eq. (4.6): g(eta) of a vehicle in NED, body frame forward-starboard-down."""
    xg, yg, zg = r_g
    xb, yb, zb = r_b
    cth, sth, cph, sph = np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    return np.array(
        [
            (W - B) * sth,
            -(W - B) * cth * sph,
            -(W - B) * cth * cph,
            -(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph,
            (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph,
            -(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth,
        ]
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_restoring_forces_match_fossen_plus_the_arm(robot, seed):
    rng = np.random.default_rng(seed)
    q, _ = random_state(robot, rng)
    roll, pitch, _ = robot.pose_vector(q)[3:6]
    g = robot.params.gravity
    veh = robot.params.vehicle
    expected = fossen_restoring(veh.mass * g, veh.buoyancy, np.zeros(3), veh.center_of_buoyancy, roll, pitch)
    # the arm: weight at each link's CoM, buoyancy at each cylinder's centre, as forces on the base
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    oMb = data.oMi[1]
    gravity_I = np.array([0.0, 0.0, g])
    for j in range(2, robot.model.njoints):
        com = data.oMi[j].act(robot.model.inertias[j].lever)
        loads = [(com, robot.model.inertias[j].mass * gravity_I)]
        for e in np.flatnonzero(robot.hydro.joint == j):
            centre = (data.oMi[j] * robot.hydro.placement[e]).translation
            loads.append((centre, -robot.params.water_density * robot.hydro.volume[e] * gravity_I))
        for point, force_I in loads:
            f_B = oMb.rotation.T @ force_I
            r_B = oMb.actInv(point)
            expected -= np.concatenate([f_B, np.cross(r_B, f_B)])
    np.testing.assert_allclose(robot.restoring_forces(q)[:6], expected, atol=1e-9)


@pytest.mark.parametrize("seed", SEEDS)
def test_restoring_forces_are_the_gradient_of_potential_energy(robot, seed):
    q, _ = random_state(robot, np.random.default_rng(seed))
    h = 1e-5
    grad = np.empty(robot.nv)
    for k in range(robot.nv):
        e = np.zeros(robot.nv)
        e[k] = h
        grad[k] = (
            robot.potential_energy(robot.integrate(q, e, 1.0))
            - robot.potential_energy(robot.integrate(q, -e, 1.0))
        ) / (2 * h)
    np.testing.assert_allclose(robot.restoring_forces(q), grad, atol=1e-5)


def test_restoring_forces_change_with_attitude(robot):
    joints = np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0])
    level = robot.restoring_forces(robot.configuration(joints=joints))
    rolled = robot.restoring_forces(robot.configuration(rpy=[0.3, 0.0, 0.0], joints=joints))
    # CoB above CoM: a positive roll meets a negative (righting) roll moment ... n holds +g, so positive
    assert rolled[3] - level[3] > 0.0
    veh = robot.params.vehicle
    zb_b = -veh.center_of_buoyancy[2] * veh.buoyancy
    assert rolled[3] - level[3] == pytest.approx(zb_b * np.sin(0.3), rel=0.1)


def _energy_trace(robot, q, v, torque, energy, steps=1000, dt=1e-3):
    def accel(qq, vv):
        return robot.forward_dynamics(qq, vv, torque(qq))

    out = [energy(q, v)]
    for _ in range(steps):
        q, v = rk4_step(robot.model, q, v, accel, dt)
        out.append(energy(q, v))
    return np.array(out)


# the fast subset follows the energy over 0.2 s (a term that does work shows at once), the full suite 1 s
_HORIZON = ["short", pytest.param("full", marks=pytest.mark.slow)]
_STEPS = {"short": 200, "full": 1000}


@pytest.mark.parametrize("length", _HORIZON)
@pytest.mark.parametrize("seed", range(3))
def test_kinetic_energy_is_conserved_without_dissipation(robot, seed, length):
    """tau = g(q) cancels the restoring forces; with no damping or friction only C v remains, which does
    no work iff the added-mass Coriolis terms are right."""
    ideal = robot.with_options(damping=False, friction=False)
    q, v = random_state(ideal, np.random.default_rng(seed), speed=0.5)
    ke = _energy_trace(ideal, q, v, ideal.restoring_forces, ideal.kinetic_energy, steps=_STEPS[length])
    assert np.abs(ke - ke[0]).max() < 1e-9 * ke[0]


@pytest.mark.parametrize("length", _HORIZON)
def test_total_energy_is_conserved_with_restoring_forces(robot, length):
    ideal = robot.with_options(damping=False, friction=False)
    q, v = random_state(ideal, np.random.default_rng(7), speed=0.5)
    total = _energy_trace(
        ideal,
        q,
        v,
        lambda qq: np.zeros(ideal.nv),
        lambda qq, vv: ideal.kinetic_energy(qq, vv) + ideal.potential_energy(qq),
        steps=_STEPS[length],
    )
    assert np.abs(total - total[0]).max() < 1e-8 * ideal.kinetic_energy(q, v)


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)])
def test_damping_and_friction_only_remove_energy(robot, seed):
    q, v = random_state(robot, np.random.default_rng(seed), speed=0.5)
    ke = _energy_trace(robot, q, v, robot.restoring_forces, robot.kinetic_energy, steps=500)
    assert np.all(np.diff(ke) <= 1e-12 * ke[0])
    assert ke[-1] < 0.9 * ke[0]


def test_forward_dynamics_solves_the_equation_of_motion(robot):
    rng = np.random.default_rng(3)
    q, v = random_state(robot, rng)
    tau, f_ee = rng.normal(size=robot.nv) * 10.0, rng.normal(size=6) * 5.0
    a = robot.forward_dynamics(q, v, tau, f_ee)
    M, n = robot.dynamics(q, v)
    np.testing.assert_allclose(M @ a + n, tau + robot.ee_jacobian(q).T @ f_ee, atol=1e-9)


@pytest.mark.parametrize("options", [{}, {"damping": False}, {"friction": False},
                                     {"damping": False, "friction": False}])
@pytest.mark.parametrize("with_force", [False, True])
def test_forward_dynamics_equal_the_python_oracles(robot, options, with_force):
    """``zeta_dot = M^-1 (tau - n + J^T f)``, compiled and Python: the two M and right-hand sides differ by
    rounding (1e-12 of the terms they sum, conftest.rounding_scales), so the accelerations by at most that
    through ``M^-1``: ``(d_rhs + d_M |a|) / lambda_min(M)``."""
    r = robot.with_options(**options)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, v = random_state(r, rng, speed=1.0)
        tau = rng.normal(size=r.nv) * np.concatenate([np.full(6, 50.0), np.full(r.n_joints, 5.0)])
        f_ee = rng.normal(size=6) * 20.0 if with_force else None
        a = r.forward_dynamics(q, v, tau, f_ee)
        expected = python_forward_dynamics(r, q, v, tau, f_ee)
        M, n = python_dynamics(r, q, v)
        scale_M, scale_n = rounding_scales(r, M, n, v)
        if with_force:
            scale_n += np.abs(r.ee_jacobian(q)).max() * np.abs(f_ee).sum() + np.abs(tau).max()
        bound = 1e-12 * (scale_n + scale_M * np.abs(expected).max()) / np.linalg.eigvalsh(M).min()
        np.testing.assert_allclose(a, expected, rtol=0, atol=bound)
        assert np.abs(expected).max() > 1e3 * bound          # the bound is far below the accelerations


def test_forward_dynamics_names_an_overflowing_state(robot):
    """As ``dynamics`` does (the shapes are test_model_errors.py's): a named error, not a NaN acceleration."""
    with pytest.raises(NonFiniteError, match="overflows"):
        robot.forward_dynamics(robot.neutral(), np.full(robot.nv, 1e200), np.zeros(robot.nv))


def test_each_robot_has_its_own_compiled_dynamics_with_its_options(robot):
    """Built on first use, one per robot: ``with_options`` and ``copy`` give new robots and new instances, each
    with its own damping and friction (the friction shows in n's joint rows, the damping in all)."""
    fresh = UVMS(robot.model, robot.visual_model, robot.hydro, robot.params, robot.urdf_text)
    assert fresh._compiled is None
    q, v = robot.configuration(rpy=[0.1, 0.2, -0.3]), np.full(robot.nv, 0.3)
    n = fresh.nonlinear_effects(q, v)
    core = fresh._compiled
    assert core is not None and fresh.mass_matrix(q) is not None and fresh._compiled is core
    variants = {"copy": fresh.copy(), "no friction": fresh.with_options(friction=False),
                "no damping": fresh.with_options(damping=False)}
    for r in variants.values():
        r.dynamics(q, v)
        assert r._compiled is not None and r._compiled is not core
    np.testing.assert_array_equal(variants["copy"].nonlinear_effects(q, v), n)
    friction = n - variants["no friction"].nonlinear_effects(q, v)
    np.testing.assert_allclose(friction[6:], robot.joint_friction * v[6:], rtol=1e-12)
    np.testing.assert_allclose(friction[:6], 0.0, atol=1e-9)
    assert np.abs(n - variants["no damping"].nonlinear_effects(q, v))[:6].max() > 1.0


def test_the_python_dynamics_stays_out_of_the_package():
    """One implementation of M and n, the compiled one: no Python formulation of them in uvms_wbc (the former
    one is the oracle in tests/_python_dynamics.py), nor a Python integrator of the plant."""
    assert not hasattr(UVMS, "_dynamics")
    pattern = re.compile(r"\b(crba|nonLinearEffects|computeGeneralizedGravity|rnea|aba|added_mass_bias|"
                         r"damping_wrench|cross_force_matrix|rk4_step|semi_implicit_euler_step)\b")
    package = Path(uvms_wbc.__file__).parent
    found = [f"{path.relative_to(package)}:{k + 1}: {line.strip()}"
             for path in sorted(package.rglob("*.py"))
             for k, line in enumerate(path.read_text().splitlines()) if pattern.search(line)]
    assert found == []
    assert not (package / "model" / "integrators.py").exists()


def test_a_force_on_the_end_effector_moves_it_along_the_force(robot):
    """From rest, E's initial acceleration has a positive component along an applied force."""
    ideal = robot.with_options(damping=False, friction=False)
    q = ideal.configuration(joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))
    v = np.zeros(ideal.nv)
    g = ideal.restoring_forces(q)
    J = ideal.ee_jacobian(q)
    for axis in range(3):
        f = np.zeros(6)
        f[axis] = 10.0
        acc = J @ ideal.forward_dynamics(q, v, g, f)
        assert acc[axis] > 0.0


def test_net_buoyancy_is_small_and_positive(robot):
    """The parameter file trims the vehicle so the whole UVMS floats up gently (10 N)."""
    assert robot.net_buoyancy() == pytest.approx(10.0, abs=0.5)
    q = robot.configuration(joints=np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]))
    # level vehicle: the vertical restoring force (NED, on the left-hand side) is +net buoyancy
    assert robot.restoring_forces(q)[2] == pytest.approx(robot.net_buoyancy(), rel=1e-9)
