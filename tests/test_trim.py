"""Trim report against closed forms from the centres of mass and buoyancy (not from the restoring forces)."""

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.cli import main
from uvms_wbc.model import load_uvms, model_dir
from uvms_wbc.model.loader import example_robot_data_dir
from uvms_wbc.model.trim import trim_report

URDF = example_robot_data_dir() / "example-robot-data/robots/falcon_description/urdf/falcon_bravo7_no_ee.urdf"
PARAMS = model_dir() / "falcon_bravo7.toml"
HOME = np.array([-np.pi / 2, 0.5, 2.5, 0.0, 1.5, 0.0])


@pytest.fixture(scope="module")
def falcon():
    return load_uvms(URDF, PARAMS)


def _centres(robot, joints):
    """Total weight W, buoyancy Bu [N] and the centres of mass and buoyancy in I (vehicle at the origin, level)."""
    q = robot.configuration(joints=joints)
    data = robot.model.createData()
    com = pin.centerOfMass(robot.model, data, q)
    pin.forwardKinematics(robot.model, data, q)
    el = robot.hydro
    centres = np.array([(data.oMi[int(j)] * p).act(c) for j, p, c in
                        zip(el.joint, el.placement, el.center_of_buoyancy, strict=True)])
    g = float(np.linalg.norm(robot.gravity_I))
    mass = sum(i.mass for i in robot.model.inertias)
    vol = el.volume
    return mass * g, robot.params.water_density * g * vol.sum(), com, (vol[:, None] * centres).sum(0) / vol.sum()


@pytest.mark.parametrize("joints", [HOME, np.array([-1.0, 1.2, 1.2, 0.5, 2.0, 0.3])])
def test_falcon_trim_matches_the_closed_form(falcon, joints):
    W, Bu, G, C = _centres(falcon, joints)
    up = -falcon.gravity_I / np.linalg.norm(falcon.gravity_I)        # ENU: +z
    assert up[2] == 1.0
    r = trim_report(falcon, joints)
    assert r.net_buoyancy == pytest.approx(Bu - W)
    # vertical forces at level: moment about x = y F_z, about y = -x F_z
    np.testing.assert_allclose(r.moment_at_level, [C[1] * Bu - G[1] * W, -(C[0] * Bu - G[0] * W)], atol=1e-6)
    # second derivative of the potential about a horizontal axis: Bu z_C - W z_G
    np.testing.assert_allclose(r.stiffness, Bu * C[2] - W * G[2], rtol=1e-5)


def test_falcon_is_trimmed_at_home_and_warned_elsewhere(falcon):
    home = trim_report(falcon, HOME)
    assert home.warnings == () and np.all(np.abs(np.rad2deg(home.equilibrium_tilt)) < 0.1)
    assert 0.0 < home.net_buoyancy < 0.02 * home.weight
    assert home.stiffness.min() > 0.0


def test_a_vehicle_with_its_centre_of_buoyancy_below_gravity_is_warned(tmp_path):
    text = PARAMS.read_text().replace("center_of_buoyancy = [-0.007, -0.018, 0.254]",
                                      "center_of_buoyancy = [-0.007, -0.018, -0.254]")
    path = tmp_path / "p.toml"
    path.write_text(text)
    report = trim_report(load_uvms(URDF, path), HOME)
    assert any("no restoring stiffness" in w for w in report.warnings)


def test_info_reports_unactuated_axes_and_trim(capsys, tmp_path):
    joints = ",".join(str(x) for x in HOME)
    assert main(["info", "--urdf", str(URDF), "--params", str(PARAMS), "--duration", "0.1", f"--joints={joints}"]) == 0
    out = capsys.readouterr().out
    assert "thrust map rank 4" in out and "left null space" in out
    assert "roll (about x) 0.03" in out and "pitch (about y) 0.03" in out
    assert "WARNING" not in out
    heavy = tmp_path / "p.toml"
    heavy.write_text(PARAMS.read_text().replace("buoyancy = 668.1", "buoyancy = 568.1"))   # 100 N short
    assert main(["info", "--urdf", str(URDF), "--params", str(heavy), "--duration", "0.1", f"--joints={joints}"]) == 0
    assert "WARNING: net buoyancy -95.0 N" in capsys.readouterr().out
