import pytest

from uvms_wbc.model import load_uvms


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
