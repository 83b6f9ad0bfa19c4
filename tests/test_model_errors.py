"""Bad input to the model gets a named exception that says what was wrong."""

import numpy as np
import pytest

from uvms_wbc import exceptions as ex
from uvms_wbc.model import load_parameters, load_uvms, model_dir


def _params_with(tmp_path, old, new):
    text = (model_dir() / "uvms.toml").read_text()
    assert old in text
    path = tmp_path / "p.toml"
    path.write_text(text.replace(old, new, 1))
    return path


def test_missing_files_are_named(tmp_path):
    with pytest.raises(ex.ModelFileError, match=r"nothere\.urdf"):
        load_uvms(tmp_path / "nothere.urdf")
    with pytest.raises(ex.ModelFileError, match=r"nothere\.toml"):
        load_parameters(tmp_path / "nothere.toml")


def test_malformed_urdf_is_refused(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ex.ModelFileError, match=r"bad\.urdf"):
        load_uvms(bad)


def test_malformed_toml_is_refused(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[environment\nwater_density = 1")
    with pytest.raises(ex.ModelFileError, match="malformed TOML"):
        load_parameters(bad)


def test_unknown_and_missing_keys_are_named(tmp_path):
    with pytest.raises(ex.ParameterError, match=r"unknown key\(s\) 'mas' \(is 'mas' a misspelling of 'mass'"):
        load_parameters(_params_with(tmp_path, "mass = 450.0", "mas = 450.0"))
    with pytest.raises(ex.ParameterError, match=r"unknown key.*'colour'"):
        load_parameters(_params_with(tmp_path, "mass = 450.0", "mass = 450.0\ncolour = 1"))
    with pytest.raises(ex.ParameterError, match=r"vehicle: give mass and inertia together"):
        load_parameters(_params_with(tmp_path, "mass = 450.0", "# no mass"))


def test_bad_values_are_named(tmp_path):
    with pytest.raises(ex.ParameterError, match="water_density: must be > 0"):
        load_parameters(_params_with(tmp_path, "water_density = 1025.0", "water_density = -1.0"))
    with pytest.raises(ex.ParameterError, match="added_mass: expected 6 numbers"):
        load_parameters(_params_with(tmp_path, "added_mass = [250.0, 450.0, 550.0, 53.0, 38.0, 33.0]",
                                     "added_mass = [250.0, 450.0]"))
    with pytest.raises(ex.ParameterError, match="not a unit vector"):
        load_parameters(_params_with(tmp_path, "    [1.0, 0.0, 0.0],", "    [2.0, 0.0, 0.0],"))
    with pytest.raises(ex.ParameterError, match=r"frame"):
        load_parameters(_params_with(tmp_path, 'frame = "NED"', 'frame = "XYZ"'))


def test_wrong_shapes_nan_and_bad_quaternions(robot):
    q, v, tau = robot.neutral(), np.zeros(robot.nv), np.zeros(robot.nv)
    with pytest.raises(ex.ShapeError, match=r"q must have shape \(13,\)"):
        robot.mass_matrix(q[:-1])
    with pytest.raises(ex.ShapeError, match="tau"):
        robot.forward_dynamics(q, v, tau[:6])
    with pytest.raises(ex.ShapeError, match="f_ee"):
        robot.forward_dynamics(q, v, tau, np.zeros(3))
    bad = v.copy()
    bad[4] = np.nan
    with pytest.raises(ex.NonFiniteError, match="v holds NaN at index 4"):
        robot.nonlinear_effects(q, bad)
    bad_tau = tau.copy()
    bad_tau[0] = np.inf
    with pytest.raises(ex.NonFiniteError, match="tau holds Inf"):
        robot.forward_dynamics(q, v, bad_tau)
    q_bad = q.copy()
    q_bad[3:7] = [0.0, 0.0, 0.0, 2.0]
    with pytest.raises(ex.QuaternionNormError, match="norm 2"):
        robot.ee_placement(q_bad)
    with pytest.raises(ex.QuaternionNormError):
        robot.configuration(quaternion=[1.0, 1.0, 0.0, 0.0])


def test_unknown_frame_and_bad_thrust_request(robot):
    with pytest.raises(ex.ParameterError, match="frame 'nope' is not in the model"):
        robot.frame_placement(robot.neutral(), "nope")
    with pytest.raises(ex.ShapeError, match="wrench"):
        robot.thrusters.allocate(np.zeros(5))
    with pytest.raises(ex.NonFiniteError, match="wrench"):
        robot.thrusters.allocate(np.full(6, np.nan))


def test_every_error_is_a_uvms_wbc_error():
    for name in ("ModelFileError", "ParameterError", "ShapeError", "NonFiniteError", "QuaternionNormError",
                 "ThrusterAllocationError"):
        assert issubclass(getattr(ex, name), ex.UvmsWbcError)
