"""Where a vision set-up sits in the world: the convention its vectors are written in (``[world] frame``,
NED or ENU), and a start that keeps the scenario's ``[initial]`` position (the wall moved, not the vehicle)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import uvms_wbc
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model import load_uvms
from uvms_wbc.scene import DEFAULT_DEPTH, Scene
from uvms_wbc.sim.components import load_robot
from uvms_wbc.vision import VisionConfigError, default_config_path, load_vision_config
from uvms_wbc.vision.config import NED_ENU

TEXT = default_config_path().read_text()


def _enu_text() -> str:
    """The shipped (NED) file written again in ENU: its two vectors in I turned by hand."""
    text = TEXT.replace('frame = "NED"', 'frame = "ENU"', 1)
    text = text.replace("normal = [1.0, 0.0, 0.0]", "normal = [0.0, 1.0, 0.0]", 1)       # north: x_NED = y_ENU
    return text.replace("x_axis_hint = [0.0, 0.0, 1.0]", "x_axis_hint = [0.0, 0.0, -1.0]", 1)  # down


def test_the_change_of_convention_is_a_proper_rotation_and_its_own_inverse():
    np.testing.assert_allclose(NED_ENU @ NED_ENU, np.eye(3), atol=0)
    assert np.linalg.det(NED_ENU) == pytest.approx(1.0)
    # north, east, down in NED are north, east, down in ENU: (0, 1, 0), (1, 0, 0), (0, 0, -1)
    np.testing.assert_array_equal(NED_ENU @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(NED_ENU @ [0.0, 0.0, 1.0], [0.0, 0.0, -1.0])


def test_a_file_written_in_enu_is_the_ned_file_converted(tmp_path: Path):
    ned = load_vision_config()
    path = tmp_path / "vision_enu.toml"
    path.write_text(_enu_text())
    enu = load_vision_config(path)
    assert (ned.world_frame, enu.world_frame) == ("NED", "ENU")
    converted = ned.in_world("ENU")
    np.testing.assert_array_equal(converted.wall_normal_I, enu.wall_normal_I)
    np.testing.assert_array_equal(converted.target_x_axis_hint_I, enu.target_x_axis_hint_I)
    assert converted.wall_x_e == enu.wall_x_e
    np.testing.assert_array_equal(converted.mount.l_c_E, ned.mount.l_c_E)       # in E: moves with the robot
    back = enu.in_world("NED")
    np.testing.assert_array_equal(back.wall_normal_I, ned.wall_normal_I)
    assert ned.in_world("NED") is ned


def test_a_file_without_world_is_ned_and_a_bad_frame_is_named(tmp_path: Path):
    start = TEXT.index("[world]")
    path = tmp_path / "old.toml"
    path.write_text(TEXT[:start] + TEXT[TEXT.index("[camera]"):])
    assert load_vision_config(path).world_frame == "NED"
    path.write_text(TEXT.replace('frame = "NED"', 'frame = "SEU"', 1))
    with pytest.raises(VisionConfigError, match="frame"):
        load_vision_config(path)
    with pytest.raises(ParameterError, match="world_frame"):
        load_vision_config().in_world("up")


@pytest.fixture(scope="module")
def falcon():
    """The Falcon + Bravo 7, an ENU robot (z up)."""
    return load_robot(uvms_wbc.load_scenario("falcon-bravo7"))


def test_an_enu_robot_in_the_papers_placement_starts_below_the_surface(falcon):
    vision = uvms_wbc.package_data.model_file("falcon_bravo7_vision.toml")
    scene = Scene.default(falcon, vision=vision, initial_features=[0.0, 0.0, 0.4],
                          initial_joints=[-1.5708, 0.5, 2.5, 0.0, 1.5, 0.0],
                          initial_rpy=np.deg2rad([0.0, 0.0, 90.0]))     # the bow (-y of B) toward the wall
    q = scene.initial_configuration()
    assert falcon.params.world_frame == "ENU"
    assert q[2] == pytest.approx(-DEFAULT_DEPTH)                 # 2 m down is z = -2 when z is up
    np.testing.assert_allclose(q[1], 0.0, atol=1e-12)             # moved only along the wall's normal, +x
    np.testing.assert_allclose(scene.features(q), [0.0, 0.0, 0.4], atol=1e-9)


@pytest.mark.parametrize("robot_name", ["paper", "falcon"])
def test_a_given_position_is_kept_and_the_wall_placed_in_front_of_the_camera(robot_name, falcon):
    robot = load_uvms() if robot_name == "paper" else falcon
    joints = np.deg2rad([0.0, -60.0, -60.0, 0.0, 0.0, 0.0]) if robot_name == "paper" else \
        np.array([-1.5708, 0.5, 2.5, 0.0, 1.5, 0.0])
    vision = None if robot_name == "paper" else uvms_wbc.package_data.model_file("falcon_bravo7_vision.toml")
    position, rpy, s0 = np.array([3.0, -1.0, -4.0]), np.deg2rad([0.0, 0.0, 90.0]), np.array([0.05, -0.03, 0.45])
    if robot_name == "paper":
        rpy = np.zeros(3)
    scene = Scene.default(robot, vision=vision, initial_features=s0, initial_joints=joints,
                          initial_position=position, initial_rpy=rpy)
    q = scene.initial_configuration()
    np.testing.assert_array_equal(q[:3], position)
    np.testing.assert_allclose(pin.rpy.matrixToRpy(pin.Quaternion(q[6], *q[3:6]).toRotationMatrix()), rpy,
                               atol=1e-12)
    np.testing.assert_allclose(robot.joint_angles(q), joints, atol=1e-12)
    p_C = scene.camera_pose(q).translation
    n = scene.setup.wall_normal_I
    assert scene.setup.wall_x_e - n @ p_C == pytest.approx(s0[2], abs=1e-12)    # the wall a_n ahead
    np.testing.assert_allclose(scene.features(q), s0, atol=1e-9)                  # seen as given


def test_the_falcon_contact_scenario_starts_where_its_file_says():
    sc = uvms_wbc.load_scenario("falcon-bravo7-contact")
    assert sc.needs_vision and sc.model.vision.name == "falcon_bravo7_vision.toml"
    sim = uvms_wbc.Simulation(sc)
    q0 = sim.plant.q
    np.testing.assert_array_equal(q0[:3], sc.initial.position)
    np.testing.assert_allclose(sim.scene.features(q0), sc.initial.features, atol=1e-9)
