"""The loader is not tied to our URDF: example-robot-data's Falcon + Bravo 7 UVMS through load_uvms."""

import numpy as np
import pinocchio as pin
import pytest
from _python_integrators import rk4_step
from conftest import random_state
from test_model_kinematics import _fd_world_twist

from uvms_wbc.model import load_uvms, model_dir
from uvms_wbc.model.loader import example_robot_data_dir

URDF = example_robot_data_dir() / "example-robot-data/robots/falcon_description/urdf/falcon_bravo7_no_ee.urdf"


@pytest.fixture(scope="module")
def falcon():
    return load_uvms(URDF, model_dir() / "falcon_bravo7.toml")


def test_falcon_loads_as_a_free_flyer_with_hydrodynamics(falcon):
    assert falcon.nv == 12 and falcon.n_joints == 6
    assert falcon.nq == 7 + 6 + 3           # three continuous joints take (cos, sin) each
    assert falcon.hydro.names[0] == "vehicle"     # [vehicle] stands for the hull, skid and floaters
    assert falcon.hydro.count >= 8          # the vehicle and every moving arm link
    assert np.all(falcon.hydro.volume > 0.0)
    assert falcon.gravity_I[2] < 0.0        # ENU
    assert falcon.thrusters.count == 5 and falcon.thrusters.rank == 4


@pytest.mark.parametrize("seed", range(3))
def test_falcon_mass_matrix_invariants(falcon, seed):
    q, _ = random_state(falcon, np.random.default_rng(seed))
    M = falcon.mass_matrix(q)
    assert np.linalg.eigvalsh(M).min() > 0.0
    rigid = pin.crba(falcon.model, falcon.model.createData(), q)
    rigid = np.triu(rigid) + np.triu(rigid, 1).T
    assert np.linalg.eigvalsh(M - rigid).min() > -1e-9


def test_falcon_ee_jacobian_matches_finite_differences(falcon):
    q, v = random_state(falcon, np.random.default_rng(4))
    fd = _fd_world_twist(falcon, q, v, falcon.ee_placement)
    assert np.linalg.norm(falcon.ee_jacobian(q) @ v - fd) <= 1e-6 * np.linalg.norm(fd)


def test_falcon_restoring_forces_are_the_gradient_of_potential_energy(falcon):
    q, _ = random_state(falcon, np.random.default_rng(5))
    h = 1e-5
    grad = [(falcon.potential_energy(falcon.integrate(q, e, h)) - falcon.potential_energy(falcon.integrate(q, e, -h)))
            / (2 * h) for e in np.eye(falcon.nv)]
    np.testing.assert_allclose(falcon.restoring_forces(q), grad, atol=1e-5)


@pytest.mark.parametrize("steps", [100, pytest.param(300, marks=pytest.mark.slow)])
def test_falcon_energy_conserved_without_dissipation_and_decays_with_it(falcon, steps):
    """0.1 s in the fast subset (a term that does work shows at once), 0.3 s in the full suite."""
    ideal = falcon.with_options(damping=False, friction=False)
    q, v = random_state(ideal, np.random.default_rng(6), speed=0.3)

    def trace(robot):
        qq, vv, out = q.copy(), v.copy(), [robot.kinetic_energy(q, v)]
        for _ in range(steps):
            qq, vv = rk4_step(robot.model, qq, vv,
                              lambda a, b: robot.forward_dynamics(a, b, robot.restoring_forces(a)), 1e-3)
            out.append(robot.kinetic_energy(qq, vv))
        return np.array(out)

    ke = trace(ideal)
    assert np.abs(ke - ke[0]).max() < 1e-8 * ke[0]
    damped = trace(falcon)
    assert np.all(np.diff(damped) <= 1e-12 * damped[0]) and damped[-1] < damped[0]
