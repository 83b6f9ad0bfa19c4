"""The assembled set-up: features, J_sa and the contact force on the real UVMS."""

import numpy as np
import pytest

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.scene import PAPER_S0, Scene
from uvms_wbc.vision import TargetNotVisibleError


@pytest.fixture(scope="module")
def scene(robot):
    return Scene.default(robot)


def test_initial_configuration_sees_the_papers_initial_features(scene):
    q = scene.initial_configuration()
    np.testing.assert_allclose(scene.features(q), PAPER_S0, atol=1e-12)
    assert scene.contact_force(q, np.zeros(scene.robot.nv)) == 0.0


@pytest.mark.parametrize("seed", range(6))
def test_feature_jacobian_matches_finite_differences(scene, seed):
    rng = np.random.default_rng(seed)
    q = scene.robot.integrate(scene.initial_configuration(), rng.normal(size=12), 0.02)
    v = rng.normal(size=12)
    h = 1e-6
    fd = (scene.features(scene.robot.integrate(q, v, h)) - scene.features(scene.robot.integrate(q, v, -h))) / (2 * h)
    analytic = scene.feature_jacobian(q) @ v
    assert np.linalg.norm(analytic - fd) <= 1e-6 * np.linalg.norm(fd)


def test_observation_agrees_with_the_single_calls(scene):
    rng = np.random.default_rng(1)
    q = scene.robot.integrate(scene.initial_configuration(), rng.normal(size=12), 0.02)
    v = rng.normal(size=12)
    obs = scene.observe(q, v)
    np.testing.assert_allclose(obs.s, scene.features(q), atol=1e-14)
    np.testing.assert_allclose(obs.J_sa, scene.feature_jacobian(q), atol=1e-12)
    np.testing.assert_allclose(obs.J_m_I, scene.robot.ee_jacobian(q), atol=1e-12)
    assert obs.force == scene.contact_force(q, v)
    # image-point Jacobian by finite differences too
    h = 1e-6
    plus = scene.observe(scene.robot.integrate(q, v, h), v).image_xy.reshape(-1)
    minus = scene.observe(scene.robot.integrate(q, v, -h), v).image_xy.reshape(-1)
    np.testing.assert_allclose(obs.J_image @ v, (plus - minus) / (2 * h), rtol=1e-5, atol=1e-7)


def test_moving_the_tool_into_the_wall_gives_the_spring_damper_force(scene):
    robot = scene.robot
    q = scene.initial_configuration()
    tip, _ = scene.tool_state(q, np.zeros(12))
    depth = 0.01
    q_in = q.copy()
    q_in[:3] += (scene.contact.x_e - tip[0] + depth) * np.array([1.0, 0.0, 0.0])
    v = np.zeros(robot.nv)
    v[0] = 0.02          # surge of the level vehicle = tool velocity along +x (the wall's normal)
    expected = scene.contact.stiffness * depth + scene.contact.damping * 0.02
    assert scene.contact_force(q_in, v) == pytest.approx(expected, rel=1e-9)
    wrench = scene.contact_wrench(q_in, v)
    assert wrench[0] == pytest.approx(-expected) and np.allclose(wrench[1:3], 0.0)


def test_losing_the_target_is_reported_by_name(scene):
    q = scene.initial_configuration()
    q_away = scene.robot.configuration(position=q[:3], rpy=[0.0, 0.0, np.pi], joints=scene.robot.joint_angles(q))
    with pytest.raises(TargetNotVisibleError):
        scene.features(q_away)


def test_the_tool_tip_has_one_source_the_urdf(robot, tmp_path):
    """The scene's tool tip is the URDF's tool frame; a vision file that still carries one is refused."""
    from uvms_wbc.vision.config import default_config_path

    scene = Scene.default(robot)
    tip_I = robot.tool_placement(scene.initial_configuration()).translation
    ee = robot.ee_placement(scene.initial_configuration())
    np.testing.assert_allclose(ee.act(scene.tool_tip_E), tip_I, atol=1e-12)
    path = tmp_path / "vision.toml"
    path.write_text(default_config_path().read_text() + "\n[tool]\ntip = [0.0, 0.0, 0.30]\n")
    with pytest.raises(ParameterError, match=r"unknown key.*tool"):
        Scene.default(robot, vision=path)
