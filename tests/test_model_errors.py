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
    with pytest.raises(ex.ParameterError, match=r"unknown key\(s\) 'mas' \(did you mean 'mass'\?\)"):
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


_BOX_ARM = """<robot name="t">
  <link name="hull"><inertial><mass value="50"/><inertia ixx="2" iyy="3" izz="4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="1 0.6 0.4"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="hull"/><child link="upper"/><axis xyz="0 0 1"/>{limit}
    <origin xyz="0.5 0 0"/></joint>
  <link name="upper">{inertial}</link>
  <joint name="tip_joint" type="fixed"><parent link="upper"/><child link="E"/><origin xyz="0.3 0 0"/></joint>
  <link name="E"/>
</robot>"""
_LIMIT = '<limit lower="-1" upper="1" effort="10" velocity="1"/>'
_INERTIAL = ('<inertial><origin xyz="0.15 0 0"/><mass value="2"/>'
             '<inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>')


def _urdf(tmp_path, limit=_LIMIT, inertial=_INERTIAL):
    path = tmp_path / "t.urdf"
    path.write_text(_BOX_ARM.format(limit=limit, inertial=inertial))
    return path


def test_the_small_robot_loads(tmp_path):
    robot = load_uvms(_urdf(tmp_path), _frames_params(tmp_path))
    assert robot.n_joints == 1


def _frames_params(tmp_path):
    path = tmp_path / "frames.toml"
    path.write_text('[environment]\nwater_density = 1025.0\ngravity = 9.81\n[frames]\nee = "E"\ntool = ""\n')
    return path


def test_missing_end_effector_frame_says_to_set_frames_ee():
    from uvms_wbc.model.loader import example_robot_data_dir

    falcon = example_robot_data_dir() / "example-robot-data/robots/falcon_description/urdf/falcon_bravo7_no_ee.urdf"
    with pytest.raises(ex.FrameNotFoundError, match=r"end-effector frame 'E' .*set \[frames\] ee"):
        load_uvms(falcon)


def test_revolute_joint_without_limit_is_named(tmp_path):
    with pytest.raises(ex.MissingJointLimitError, match=r"joint 'shoulder' \(revolute\) has no <limit>"):
        load_uvms(_urdf(tmp_path, limit=""), _frames_params(tmp_path))


def test_massless_leaf_link_is_named_not_a_linalg_error(tmp_path):
    with pytest.raises(ex.MasslessBodyError, match=r"joint 'shoulder' moves no mass.*upper"):
        load_uvms(_urdf(tmp_path, inertial=""), _frames_params(tmp_path))


def test_vehicle_mass_and_inertia_replace_the_urdf_vehicle_body(tmp_path):
    params = tmp_path / "v.toml"
    params.write_text(
        '[environment]\nwater_density = 1025.0\ngravity = 9.81\n[frames]\nee = "E"\ntool = ""\n'
        "[vehicle]\nmass = 80.0\ninertia = [4.0, 5.0, 6.0]\ncenter_of_mass = [0.0, 0.0, 0.05]\n"
        "added_mass = [1, 1, 1, 1, 1, 1]\nlinear_damping = [1, 1, 1, 1, 1, 1]\n"
        "quadratic_damping = [1, 1, 1, 1, 1, 1]\ncenter_of_buoyancy = [0, 0, 0]\nbuoyancy = 800.0\n")
    robot = load_uvms(_urdf(tmp_path), params)
    body = robot.model.inertias[1]
    assert body.mass == 80.0
    np.testing.assert_allclose(body.lever, [0.0, 0.0, 0.05])
    np.testing.assert_allclose(body.inertia, np.diag([4.0, 5.0, 6.0]))
    # the mass matrix's translational block is the total mass plus the given added mass
    M = robot.mass_matrix(robot.neutral())
    assert M[0, 0] == pytest.approx(80.0 + 2.0 + 1.0)
    without = tmp_path / "w.toml"
    without.write_text(params.read_text().replace("mass = 80.0\ninertia = [4.0, 5.0, 6.0]\n", "")
                       .replace("center_of_mass = [0.0, 0.0, 0.05]\n", ""))
    assert load_uvms(_urdf(tmp_path), without).model.inertias[1].mass == 50.0     # the URDF's
    only_mass = tmp_path / "m.toml"
    only_mass.write_text(params.read_text().replace("inertia = [4.0, 5.0, 6.0]\n", ""))
    with pytest.raises(ex.ParameterError, match="give mass and inertia together"):
        load_uvms(_urdf(tmp_path), only_mass)
