import numpy as np
import pytest

from uvms_wbc.model import UVMS, load_uvms


@pytest.fixture(scope="session")
def robot():
    """The default UVMS (shared: tests must not change its options; use ``with_options`` for that)."""
    return load_uvms()


def random_state(robot, rng, speed=0.3):
    """A random configuration (attitude within 0.6 rad, joints within 2 rad) and velocity."""
    q = robot.configuration(
        position=rng.normal(size=3),
        rpy=rng.uniform(-0.6, 0.6, 3),
        joints=rng.uniform(-2.0, 2.0, robot.n_joints),
    )
    return q, speed * rng.normal(size=robot.nv)


def rounding_scales(robot: UVMS, M: np.ndarray, n: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """The size of the terms ``M`` and ``n`` are sums of, so two evaluations that add them in different orders
    (compiled and Python) agree to ~1e-14 of these (about a hundred terms of relative rounding 2.2e-16 each):
    for ``M`` [kg, kg m, kg m^2] its largest diagonal entry (every contribution, rigid or added mass, is positive
    semidefinite, so no entry of any of them exceeds it); for ``n`` [N, N m] the weight plus the buoyancy (the
    restoring terms, which cancel to the net buoyancy), ``max M_ii |v|^2`` (the velocity products) and ``|n|``
    itself (damping and friction are part of it)."""
    g = float(np.linalg.norm(robot.gravity_I))
    weight = sum(inertia.mass for inertia in robot.model.inertias) * g
    buoyancy = robot.params.water_density * float(robot.hydro.volume.sum()) * g
    diag = float(np.abs(np.diag(M)).max())
    return diag, weight + buoyancy + diag * float(np.abs(v).max()) ** 2 + float(np.abs(n).max())
