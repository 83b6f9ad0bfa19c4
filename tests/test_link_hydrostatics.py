"""``[links.<link>]`` in a parameter file: a link's own volume, centre of buoyancy, added mass and damping
replace the geometry estimate of each; checked against closed forms (the buoyancy's moment about a joint, the
added mass's share of the mass matrix through the link's Jacobian) and shown with its source by ``info``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from _cli_process import run_cli

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model import load_uvms

DATA = Path(__file__).parent / "data"
URDF, PARAMS = DATA / "box_arm.urdf", DATA / "box_arm.toml"
RHO, G = 1025.0, 9.81


def _robot(tmp_path, table: str, name: str = "p.toml", urdf: Path = URDF, params: Path = PARAMS):
    path = tmp_path / name
    path.write_text(params.read_text() + "\n" + table)
    return load_uvms(urdf, path)


def test_the_links_numbers_replace_its_cylinders_estimate(tmp_path):
    plain = load_uvms(URDF, PARAMS)
    robot = _robot(
        tmp_path,
        "[links.link2]\nvolume = 0.01\ncenter_of_buoyancy = [0.1, 0.0, 0.0]\n"
        "added_mass = [1, 2, 3, 0.1, 0.2, 0.3]\ndamping = [4, 5, 6, 0.4, 0.5, 0.6]\n",
    )
    h, p = robot.hydro, plain.hydro
    k = h.names.index("link2 [links.link2]")
    np.testing.assert_array_equal(np.diag(h.added_mass[k]), [1, 2, 3, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(h.linear_damping[k], [4, 5, 6, 0.4, 0.5, 0.6])
    np.testing.assert_array_equal(h.quadratic_damping[k], 0.0)  # not given: the cylinder keeps its own
    c = h.names.index("link2_0")
    assert h.volume[c] == 0.0 and not h.added_mass[c].any() and not h.linear_damping[c].any()
    np.testing.assert_array_equal(h.quadratic_damping[c], p.quadratic_damping[p.names.index("link2_0")])
    # the other links untouched; the total volume: hull box's cylinder, link1's and link3's, and the table's
    hull = math.pi * (0.25 * (0.6 + 0.4)) ** 2 * 0.8  # the 0.8 x 0.6 x 0.4 m box's cylinder
    volume = hull + math.pi * 0.04**2 * 0.3 + 0.01 + math.pi * 0.03**2 * 0.2
    assert h.volume.sum() == pytest.approx(volume, rel=1e-9)
    weight = sum(i.mass for i in robot.model.inertias) * G
    assert robot.net_buoyancy() == pytest.approx(RHO * G * volume - weight, rel=1e-9)


def test_the_centre_of_buoyancy_moves_the_moment_about_the_joint_and_the_vehicle(tmp_path):
    table = "[links.link2]\nvolume = 0.01\ncenter_of_buoyancy = [{x}, 0.0, 0.0]\n"
    near, far = (_robot(tmp_path, table.format(x=x), f"{x}.toml") for x in (0.1, 0.2))
    q = near.configuration(position=[0.0, 0.0, 5.0], joints=np.zeros(3))
    moment = -(far.restoring_forces(q) - near.restoring_forces(q))  # the restoring moment is -g(q)
    # the same upward force rho g V moved 0.1 m along x (the link lies along B's x): 0.1 rho g V more moment about
    # y at the shoulder and at the vehicle, nothing about the yaw joint, the elbow or the other axes
    arm = 0.1 * RHO * G * 0.01
    np.testing.assert_allclose(moment[[4, 7]], arm, rtol=1e-9)
    np.testing.assert_allclose(moment[[0, 1, 2, 3, 5, 6, 8]], 0.0, atol=1e-9)


def test_the_added_mass_enters_through_the_links_jacobian(tmp_path):
    table = "[links.link2]\nadded_mass = [{a}, 2.0, 3.0, 0.1, 0.2, 0.3]\n"
    small, large = (_robot(tmp_path, table.format(a=a), f"{a}.toml") for a in (1.0, 6.0))
    q = small.configuration(joints=[0.3, -0.4, 0.5])
    J = small.frame_jacobian(q, "link2", world_aligned=False)  # the link frame's twist, in itself
    np.testing.assert_allclose(large.mass_matrix(q) - small.mass_matrix(q), 5.0 * np.outer(J[0], J[0]), atol=1e-9)


@pytest.mark.parametrize(
    "table, says",
    [
        ("[links.forearm]\nvolume = 0.01\n", "no link 'forearm' in the URDF"),
        ("[links.link2]\n", "give at least one of volume"),
        ("[links.link2]\nvolume = -1.0\n", "volume"),
        ("[links.link2]\ndamping = [1, 2]\n", "damping"),
        ("[links.ee]\ncenter_of_buoyancy = [0.0, 0.0, 0.0]\n", "no collision geometry"),
    ],
)
def test_a_bad_table_is_named(tmp_path, table, says):
    with pytest.raises(ParameterError, match=says):
        _robot(tmp_path, table)


def test_the_vehicle_body_takes_its_numbers_from_vehicle(tmp_path):
    from uvms_wbc.model.loader import model_dir

    with pytest.raises(ParameterError, match=r"part of the vehicle body.*\[vehicle\]"):
        _robot(
            tmp_path,
            "[links.base_link]\nvolume = 0.5\n",
            urdf=model_dir() / "uvms.urdf",
            params=model_dir() / "uvms.toml",
        )


def test_info_shows_where_each_number_came_from(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text(PARAMS.read_text() + "\n[links.link2]\nvolume = 0.01\ndamping = [4, 5, 6, 0.4, 0.5, 0.6]\n")
    proc = run_cli("info", "--urdf", str(URDF), "--params", str(path), "--duration", "0.1", cwd=tmp_path, timeout=180)
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.strip().startswith("shoulder"))
    assert "0.01000 m^3" in line and "([links.link2] volume)" in line
    assert "damping [links.link2]; the rest cylinder estimate" in line
