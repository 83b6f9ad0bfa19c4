"""``uvms-wbc info`` checks the model: exit 0 with --check on the shipped robots at their scenarios' initial
postures, 1 on a robot whose arm floats, a posture outside the joint limits or an unstable vehicle; it prints
the per-body mass, volume and buoyancy with their sources, the thrusters, the joint limits and the resolved
frames. A URDF with a root joint of its own is refused in one line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from _cli_process import run_cli

from uvms_wbc.exceptions import RootJointError
from uvms_wbc.model import load_uvms
from uvms_wbc.model.checks import body_rows, model_warnings
from uvms_wbc.model.trim import trim_report

DATA = Path(__file__).parent / "data"
PARAMS = DATA / "box_arm.toml"


def _info(tmp_path, *args):
    return run_cli("info", "--duration", "0.1", *args, cwd=tmp_path, timeout=180)


@pytest.mark.parametrize("scenario", ["transition", "falcon-bravo7", str(DATA / "box_arm_reach.toml")])
def test_the_shipped_robots_pass_the_check_at_their_initial_postures(tmp_path, scenario):
    proc = _info(tmp_path, "--scenario", scenario, "--check")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "WARNING" not in proc.stdout and "checks: no warnings" in proc.stdout
    assert "[initial] joints" in proc.stdout


def test_an_arm_that_floats_fails_the_check(tmp_path):
    args = ("--urdf", str(DATA / "floating_arm.urdf"), "--params", str(PARAMS))
    checked, plain = _info(tmp_path, *args, "--check"), _info(tmp_path, *args)
    assert checked.returncode == 1 and plain.returncode == 0  # --check alone turns a warning into exit 1
    assert "WARNING: net buoyancy" in checked.stdout
    assert "WARNING: pitch: equilibrium tilt beyond 90 deg" in checked.stdout
    assert "nan" not in checked.stdout


def test_the_floating_arms_buoyancy_is_its_cylinders_displaced_water():
    robot = load_uvms(DATA / "floating_arm.urdf", PARAMS)
    rows = {r.joint: r for r in body_rows(robot)}
    rho, g = 1025.0, 9.81
    for joint, length in (("yaw", 0.3), ("shoulder", 0.3), ("elbow", 0.2)):
        volume = math.pi * 0.12**2 * length  # the URDF's collision cylinder
        assert rows[joint].volume == pytest.approx(volume, rel=1e-9)
        assert rows[joint].buoyancy == pytest.approx(rho * g * volume, rel=1e-9)
        assert rows[joint].volume_source.startswith("collision geometry")
    assert rows["elbow"].links == ("link3", "ee") and rows["elbow"].mass == pytest.approx(0.3)
    net = sum(r.buoyancy - r.mass * g for r in rows.values())
    assert net == pytest.approx(robot.net_buoyancy(), rel=1e-9)


def test_a_posture_outside_the_limits_is_warned(tmp_path):
    proc = _info(tmp_path, "--urdf", str(DATA / "box_arm.urdf"), "--params", str(PARAMS), "--joints=0,0,2.5", "--check")
    assert proc.returncode == 1
    assert "joint 'elbow' at +2.500 rad is outside its limits [-2.000, +2.000] rad" in proc.stdout


def test_a_centre_of_buoyancy_below_gravity_is_unstable(tmp_path):
    # the hull's centre of mass 5 cm above its centre of buoyancy (B is z-down): a negative restoring stiffness
    text = (
        (DATA / "box_arm.urdf")
        .read_text()
        .replace('<origin xyz="0 0 0.05" rpy="0 0 0"/>', '<origin xyz="0 0 -0.05" rpy="0 0 0"/>', 1)
    )
    (tmp_path / "top_heavy.urdf").write_text(text)
    robot = load_uvms(tmp_path / "top_heavy.urdf", PARAMS)
    trim = trim_report(robot, np.zeros(3))
    assert np.all(trim.stiffness < 0.0)
    assert sum("UNSTABLE" in w for w in model_warnings(robot, np.zeros(3), trim)) == 2  # roll and pitch
    proc = _info(tmp_path, "--urdf", str(tmp_path / "top_heavy.urdf"), "--params", str(PARAMS), "--check")
    assert proc.returncode == 1
    assert "WARNING: roll: UNSTABLE" in proc.stdout and "equilibrium tilt unstable, unstable" in proc.stdout
    assert "nan" not in proc.stdout


def test_info_prints_thrusters_limits_frames_and_sources(tmp_path):
    proc = _info(tmp_path, "--urdf", str(DATA / "box_arm.urdf"), "--params", str(PARAMS))
    out = proc.stdout
    assert proc.returncode == 0
    assert (
        "h_port           at [+0.300, -0.250, +0.000] m, direction [+0.707, +0.707, +0.000] in B, "
        "thrust [-150, 150] N" in out
    )
    assert "elbow        [-2.000, +2.000] rad" in out
    # E at the middle of the range (all joints 0): 0.45 + 0.3 + 0.3 + 0.2 m ahead of B, 0.15 m below
    assert "end-effector frame: 'ee' (on joint 'elbow', after 'ee_joint'), at [+1.250, +0.000, +0.150] m in B" in out
    assert "(URDF <inertial>)" in out and "(collision geometry (1 cylinder estimate))" in out
    paper = _info(tmp_path).stdout
    assert "([vehicle] mass)" in paper and "([vehicle] buoyancy)" in paper


@pytest.mark.parametrize(
    "urdf, says",
    [
        ("floating_root.urdf", "joint 'base' is floating"),
        ("world_link.urdf", "the root link 'world' is joined to 'hull'"),
    ],
)
def test_a_urdf_with_a_root_joint_of_its_own_is_refused(tmp_path, urdf, says):
    with pytest.raises(RootJointError, match="adds the vehicle's free-flyer joint itself"):
        load_uvms(DATA / urdf, PARAMS)
    proc = _info(tmp_path, "--urdf", str(DATA / urdf), "--params", str(PARAMS))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0] and "free-flyer" in lines[0]
