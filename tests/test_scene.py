"""The assembled set-up: features, J_sa and the contact force on the real UVMS."""

from dataclasses import replace

import numpy as np
import pytest

from uvms_wbc.exceptions import ParameterError, ShapeError
from uvms_wbc.scene import DEFAULT_DEPTH, PAPER_Q0, PAPER_S0, Scene
from uvms_wbc.vision import PinholeCamera, TargetNotVisibleError, features
from uvms_wbc.vision.config import default_config_path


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

    scene = Scene.default(robot)
    tip_I = robot.tool_placement(scene.initial_configuration()).translation
    ee = robot.ee_placement(scene.initial_configuration())
    np.testing.assert_allclose(ee.act(scene.tool_tip_E), tip_I, atol=1e-12)
    path = tmp_path / "vision.toml"
    path.write_text(default_config_path().read_text() + "\n[tool]\ntip = [0.0, 0.0, 0.30]\n")
    with pytest.raises(ParameterError, match=r"unknown key.*tool"):
        Scene.default(robot, vision=path)


# ---------------------------------------------------------------- the start, the defaults, the cached pieces


def _camera_gap(scene, q):
    """Distance [m] of the camera from the wall along its normal, by hand from the wall plane."""
    n = scene.setup.wall_normal_I
    return scene.setup.wall_x_e - float(n @ scene.camera_pose(q).translation)


def test_a_scene_built_without_start_starts_where_the_paper_does(robot, scene):
    own = Scene(robot, scene.setup, scene.target)
    q = own.initial_configuration()
    np.testing.assert_allclose(robot.joint_angles(q), PAPER_Q0, atol=1e-15)
    np.testing.assert_allclose(q[3:7], [0.0, 0.0, 0.0, 1.0], atol=1e-15)          # level (pinocchio x, y, z, w)
    np.testing.assert_allclose(q[1:3], [0.0, DEFAULT_DEPTH], atol=1e-15)          # on the wall's normal (+x_I)
    assert _camera_gap(own, q) == pytest.approx(PAPER_S0[2], abs=1e-12)
    np.testing.assert_allclose(own.features(q), PAPER_S0, atol=1e-12)
    q[0] += 1.0
    assert own.initial_configuration()[0] == pytest.approx(q[0] - 1.0)            # a copy is returned


def test_on_a_tilted_wall_the_vehicle_starts_on_the_walls_normal(robot, scene):
    n = np.array([1.0, 0.3, 0.0]) / np.hypot(1.0, 0.3)
    setup = replace(scene.setup, wall_normal_I=n)
    own = Scene(robot, setup, setup.make_target(setup.wall_x_e * n))
    q = own.initial_configuration()
    moved = q[:3] - [0.0, 0.0, DEFAULT_DEPTH]                  # only along n from (0, 0, depth)
    np.testing.assert_allclose(np.cross(moved, n), 0.0, atol=1e-12)
    assert _camera_gap(own, q) == pytest.approx(PAPER_S0[2], abs=1e-12)


def test_a_given_start_is_the_initial_configuration(robot, scene):
    start = robot.configuration(position=[0.3, -0.2, 1.5], rpy=[0.1, 0.0, 0.2], joints=PAPER_Q0 + 0.05)
    np.testing.assert_array_equal(Scene(robot, scene.setup, scene.target, start=start).initial_configuration(),
                                  start)


def test_the_default_scene_honours_its_features_joints_and_robot(robot):
    s0, joints = np.array([0.80, 0.70, 0.6]), PAPER_Q0 + np.array([0.1, 0.05, -0.05, 0.0, 0.1, 0.0])
    own = Scene.default(robot, initial_features=s0, initial_joints=joints)
    assert own.robot is robot
    q = own.initial_configuration()
    np.testing.assert_allclose(robot.joint_angles(q), joints, atol=1e-15)
    np.testing.assert_allclose(own.features(q), s0, atol=1e-10)
    with pytest.raises(TypeError):
        Scene.default(robot, start_joints=joints)                  # a misspelt keyword is not dropped


def test_the_default_scene_follows_the_files_target_axis_hint(robot, tmp_path):
    text = default_config_path().read_text()
    assert "x_axis_hint = [0.0, 0.0, 1.0]" in text
    path = tmp_path / "vision.toml"
    path.write_text(text.replace("x_axis_hint = [0.0, 0.0, 1.0]", "x_axis_hint = [0.0, 1.0, 1.0]"))
    own = Scene.default(robot, vision=path)
    np.testing.assert_allclose(own.features(own.initial_configuration()), PAPER_S0, atol=1e-10)


def _fresh(robot):
    own = Scene.default(robot)
    return own, own.initial_configuration(), np.zeros(robot.nv)


def test_observation_without_offset_drops_exactly_the_offset(robot):
    own, q, v = _fresh(robot)
    offset = np.array(own.offset, float)
    own.offset = None                                 # before the first observation
    np.testing.assert_allclose(own.observe(q, v).s, PAPER_S0 - [offset[0], offset[1], 0.0], atol=1e-10)
    own.offset = offset                               # and back
    np.testing.assert_allclose(own.observe(q, v).s, PAPER_S0, atol=1e-10)
    own.offset = None                                 # and off again, after an observation with it
    np.testing.assert_allclose(own.observe(q, v).s, PAPER_S0 - [offset[0], offset[1], 0.0], atol=1e-10)


def test_bad_offset_and_references_are_refused_by_name(robot):
    own, q, v = _fresh(robot)
    own.offset = [0.1, 0.2, 0.3]
    with pytest.raises(ShapeError, match="offset"):
        own.observe(q, v)
    own, q, v = _fresh(robot)
    own.a_star = -1.0
    with pytest.raises(ParameterError, match="a_star"):
        own.observe(q, v)
    own, q, v = _fresh(robot)
    own.z_star = 0.0
    with pytest.raises(ParameterError, match="z_star"):
        own.observe(q, v)


def test_replacing_the_target_or_the_camera_changes_the_observation(robot):
    own, q, v = _fresh(robot)
    own.observe(q, v)                                 # the compiled observation of the first target is made
    shifted = own.target.centroid_I + np.array([0.0, 0.03, -0.02])        # in the wall plane x = x_e
    own.target = own.setup.make_target(shifted)
    expected = features(own.camera_pose(q), own.target, own.camera, own.a_star, own.z_star, own.offset)
    assert np.max(np.abs(expected - PAPER_S0)) > 0.01
    np.testing.assert_allclose(own.observe(q, v).s, expected, atol=1e-10)
    narrow = PinholeCamera.from_fov(np.radians(2.0), np.radians(2.0), 64, 64, own.camera.z_min)
    own.camera = narrow                               # the target is now outside the field of view
    with pytest.raises(TargetNotVisibleError):
        own.observe(q, v)


def test_a_lost_target_is_named_by_the_compiled_observer_as_by_features(scene):
    """The compiled observation's refusal names the points, in the words of uvms_wbc.vision.features."""
    q = scene.initial_configuration()
    q_away = scene.robot.configuration(position=q[:3], rpy=[0.0, 0.0, np.pi], joints=scene.robot.joint_angles(q))
    base = scene._observer.observe(q_away, np.zeros(scene.robot.nv))
    with pytest.raises(TargetNotVisibleError) as err:
        scene.extend(base, force=0.0)
    with pytest.raises(TargetNotVisibleError) as numpy_err:
        scene.features(q_away)
    assert str(err.value) == str(numpy_err.value) and "behind" in str(err.value)
    assert (err.value.behind, err.value.outside) == (numpy_err.value.behind, numpy_err.value.outside)


def test_a_replaced_a_star_or_z_star_is_used_by_the_next_observation(robot):
    own, q, v = _fresh(robot)
    before = own.observe(q, v).s                      # the scales checked and kept for this observation
    own.a_star = own.a_star * 4.0                     # a_n = z* sqrt(a* / a): doubled
    np.testing.assert_allclose(own.observe(q, v).s[2], 2.0 * before[2], rtol=1e-12)
    own.z_star = own.z_star * 0.5                     # and halved again; x_n, y_n scale with a_n
    np.testing.assert_allclose(own.observe(q, v).s, before, rtol=1e-12, atol=1e-15)
    own.z_star = -1.0
    with pytest.raises(ParameterError, match="z_star"):
        own.observe(q, v)
