"""Thrusters read from URDF frames, checked against the URDF's own joint origins."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from uvms_wbc import exceptions as ex
from uvms_wbc.model import load_uvms, model_dir
from uvms_wbc.model.loader import example_robot_data_dir
from uvms_wbc.model.thruster_frames import axis_vector

URDF = example_robot_data_dir() / "example-robot-data/robots/falcon_description/urdf/falcon_bravo7_no_ee.urdf"
PARAMS = model_dir() / "falcon_bravo7.toml"


@pytest.fixture(scope="module")
def falcon():
    return load_uvms(URDF, PARAMS)


def _urdf_origin(child: str) -> tuple[np.ndarray, np.ndarray]:
    """xyz and the rotation matrix of the fixed joint whose child is ``child`` (URDF rpy: fixed x-y-z)."""
    for joint in ET.parse(URDF).getroot().iter("joint"):
        if joint.find("child").get("link") == child:
            origin = joint.find("origin")
            xyz = np.array([float(x) for x in origin.get("xyz").split()])
            rpy = [float(x) for x in origin.get("rpy").split()]
            return xyz, Rotation.from_euler("xyz", rpy).as_matrix()
    raise AssertionError(child)


def test_thrusters_are_the_propeller_frames_x_axes(falcon):
    t = falcon.thrusters
    assert t.count == 5
    for k, name in enumerate(t.names):
        xyz, R = _urdf_origin(name)
        np.testing.assert_allclose(t.layout.positions[k], xyz, atol=1e-12)
        np.testing.assert_allclose(t.layout.directions[k], R[:, 0], atol=1e-12)
        np.testing.assert_allclose(t.wrench(np.eye(5)[k]), np.concatenate([R[:, 0], np.cross(xyz, R[:, 0])]),
                                   atol=1e-12)


def test_falcon_has_rank_four_with_roll_and_pitch_unactuated(falcon):
    t = falcon.thrusters
    assert t.rank == 4 and t.unactuated_basis.shape == (6, 2)
    P = t.actuated_projector()
    # four horizontal thrusters in one plane give sway, surge and yaw; their roll and pitch moments are tied
    # to the forces by the plane's height, so only the vertical thruster adds an axis: heave
    assert np.all(np.diag(P)[[0, 1, 2, 5]] > 0.95) and np.all(np.diag(P)[[3, 4]] < 0.05)
    assert falcon.thrusters.layout.min_thrust.tolist() == [-127.0] * 5


def test_axis_signs():
    np.testing.assert_array_equal(axis_vector("-y"), [0.0, -1.0, 0.0])
    np.testing.assert_array_equal(axis_vector("z"), [0.0, 0.0, 1.0])


def _with_thrusters(tmp_path, block: str):
    text = PARAMS.read_text()
    start, end = text.index("[thrusters]"), text.index("[bounds]")
    path = tmp_path / "p.toml"
    path.write_text(text[:start] + block + "\n" + text[end:])
    return path


@pytest.mark.parametrize(("keys", "error", "message"), [
    ('frames = ["nozzle"]', ex.FrameNotFoundError, "'nozzle' is not a frame"),
    ('frames = ["link3"]', ex.ParameterError, "'link3' moves with joint 'joint2'"),
    ('frames = ["falcon"]\nnames = ["a"]', ex.ParameterError, "either frames"),
    ('frames = ["falcon"]\naxis = "w"', ex.ParameterError, "axis: must be one of"),
])
def test_thruster_frame_errors_are_named(tmp_path, keys, error, message):
    with pytest.raises(error, match=message):
        load_uvms(URDF, _with_thrusters(tmp_path, f"[thrusters]\n{keys}\nmax_thrust = 1.0\nmin_thrust = -1.0\n"))
