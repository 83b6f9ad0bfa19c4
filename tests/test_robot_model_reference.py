"""The UVMS model's bookkeeping against independent readings: bounds from the URDF's own limits (parsed here
with ElementTree), masses and buoyancy from Pinocchio and the volumes, copies that are independent, the frames
named in the parameters, and overflow reported."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from uvms_wbc.exceptions import FrameNotFoundError, NonFiniteError
from uvms_wbc.model import load_uvms
from uvms_wbc.model.robot import UVMS

_ARM = """<robot name="arm">
  <link name="hull"><inertial><mass value="50"/><inertia ixx="2" iyy="3" izz="4" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="1 0.6 0.4"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="hull"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-0.7" upper="1.2" effort="12" velocity="0.8"/><origin xyz="0.5 0 0"/></joint>
  <link name="upper">{inertial}</link>
  <joint name="wrist" type="continuous"><parent link="upper"/><child link="fore"/><axis xyz="1 0 0"/>
    <limit effort="3" velocity="2.5"/><origin xyz="0.3 0 0"/></joint>
  <link name="fore">{inertial}</link>
  <joint name="tip_joint" type="fixed"><parent link="fore"/><child link="E"/><origin xyz="0.3 0 0"/></joint>
  <link name="E"/>
</robot>"""
_INERTIAL = ('<inertial><origin xyz="0.15 0 0"/><mass value="2"/>'
             '<inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>')


@pytest.fixture(scope="module")
def arm_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("arm")
    (d / "arm.urdf").write_text(_ARM.format(inertial=_INERTIAL))
    (d / "arm.toml").write_text('[environment]\nwater_density = 1025.0\ngravity = 9.81\n[frames]\nee = "E"\n'
                                'tool = ""\n')
    return d / "arm.urdf", d / "arm.toml"


# Each test builds its own UVMS (cheap) rather than sharing a fixture's: what the constructor computes is then
# computed inside the test, where the mutation tool sees which tests reach it.
@pytest.fixture
def arm(arm_files):
    return load_uvms(*arm_files)


def _fresh(robot: UVMS) -> UVMS:
    return UVMS(robot.model, robot.visual_model, robot.hydro, robot.params, robot.urdf_text)


def _urdf_limits(text: str) -> list[dict]:
    out = []
    for j in ET.fromstring(text).iter("joint"):
        if j.get("type") in ("revolute", "continuous", "prismatic"):
            lim = j.find("limit")
            out.append({"type": j.get("type"), **{k: float(v) for k, v in lim.attrib.items()}})
    return out


@pytest.mark.parametrize("which", ["arm", "robot"])
def test_joint_bounds_are_the_urdf_limits(which, arm, robot):
    r = arm if which == "arm" else _fresh(robot)
    limits = _urdf_limits(r.urdf_text)
    n = r.n_joints
    assert len(limits) == n
    b = r.bounds
    for name in ("pose", "velocity", "effort"):
        assert getattr(b, f"{name}_lower").shape == getattr(b, f"{name}_upper").shape == (6 + n,)
    for k, lim in enumerate(limits):
        if lim["type"] == "continuous":
            assert (b.pose_lower[6 + k], b.pose_upper[6 + k]) == (-math.pi, math.pi)
        else:
            assert (b.pose_lower[6 + k], b.pose_upper[6 + k]) == (lim["lower"], lim["upper"])
        assert (b.velocity_lower[6 + k], b.velocity_upper[6 + k]) == (-lim["velocity"], lim["velocity"])
        assert (b.effort_lower[6 + k], b.effort_upper[6 + k]) == (-lim["effort"], lim["effort"])
    vb = r.params.bounds
    np.testing.assert_array_equal(b.velocity_upper[:6], np.concatenate([vb.linear_velocity_limit,
                                                                        vb.angular_velocity_limit]))
    np.testing.assert_array_equal(b.velocity_lower[:6], -b.velocity_upper[:6])
    np.testing.assert_array_equal(b.pose_lower[:6], np.concatenate([vb.position_lower, vb.attitude_lower]))


def test_the_vehicle_effort_bound_is_what_the_thrusters_deliver(arm, robot):
    robot = _fresh(robot)
    cap = robot.thrusters.axis_capability()
    assert np.all(np.isfinite(cap)) and np.all(cap > 0)
    np.testing.assert_array_equal(robot.bounds.effort_upper[:6], cap)
    np.testing.assert_array_equal(robot.bounds.effort_lower[:6], -cap)
    assert arm.thrusters is None and np.all(arm.bounds.effort_upper[:6] == np.inf)


@pytest.mark.parametrize("which", ["arm", "robot"])
def test_the_summary_against_pinocchio_and_the_volumes(which, arm, robot):
    r = arm if which == "arm" else _fresh(robot)
    s = r.summary()
    g = 9.81 if which == "arm" else float(np.linalg.norm(r.model.gravity.linear))
    total = pin.computeTotalMass(r.model)
    assert s["total_mass"] == pytest.approx(total, rel=1e-12)
    assert [name for name, _ in s["bodies"]] == list(r.model.names)[1:]
    vol = float(np.sum(r.hydro.volume))
    assert s["displaced_volume"] == pytest.approx(vol, rel=1e-12)
    assert s["buoyancy"] == pytest.approx(r.params.water_density * vol * g, rel=1e-12)
    assert s["net_buoyancy"] == pytest.approx(s["buoyancy"] - total * g, rel=1e-9, abs=1e-9)
    assert s["hydro_elements"] == list(r.hydro.names) and len(s["hydro_elements"]) == r.hydro.count
    assert (s["nq"], s["nv"], s["joints"]) == (r.model.nq, r.model.nv, r.model.nv - 6)
    if r.thrusters is None:
        assert s["thrusters"] == [] and s["thrust_map_rank"] == 0
    else:
        assert s["thrusters"] == list(r.thrusters.names) and len(s["thrusters"]) > 0
        assert s["thrust_map_rank"] == np.linalg.matrix_rank(r.thrusters.matrix)


def test_a_copy_is_independent_and_keeps_everything_else(robot, arm):
    rng = np.random.default_rng(5)
    on = _fresh(robot).copy()
    assert on.damping_enabled and on.friction_enabled
    base = robot.with_options(damping=False, friction=False)
    c = base.copy()
    assert not c.damping_enabled and not c.friction_enabled
    assert c.urdf_text == robot.urdf_text and c.visual_model is robot.visual_model and c.params is robot.params
    q = robot.configuration(rpy=(0.1, -0.2, 0.3), joints=rng.uniform(-1, 1, robot.n_joints))
    v = rng.normal(size=robot.nv)
    for a, b in zip(base.dynamics(q, v), c.dynamics(q, v), strict=True):
        np.testing.assert_array_equal(a, b)
    # editing the copy's model and elements leaves the original alone (the arm is this module's own robot)
    mine = arm.copy()
    mass, volume, damping = arm.model.inertias[2].mass, arm.hydro.volume.copy(), arm.hydro.linear_damping.copy()
    mine.model.inertias[2] = pin.Inertia(2 * mass, mine.model.inertias[2].lever, mine.model.inertias[2].inertia)
    mine.hydro.volume[0] *= 2.0
    mine.hydro.linear_damping[:] = 0.0
    assert arm.model.inertias[2].mass == mass
    np.testing.assert_array_equal(arm.hydro.volume, volume)
    np.testing.assert_array_equal(arm.hydro.linear_damping, damping)


def test_with_options_switches_only_what_it_is_told(robot):
    off = robot.with_options(friction=False)
    assert off.damping_enabled and not off.friction_enabled
    assert off.urdf_text == robot.urdf_text and off.visual_model is robot.visual_model
    back = off.with_options(damping=False)
    assert not back.damping_enabled and not back.friction_enabled
    undamped = robot.with_options(damping=False)
    assert not undamped.damping_enabled and undamped.friction_enabled
    q, v = robot.neutral(), np.full(robot.nv, 0.2)
    friction = robot.nonlinear_effects(q, v) - off.nonlinear_effects(q, v)
    np.testing.assert_allclose(friction[6:], robot.joint_friction * v[6:], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(friction[:6], 0.0, atol=1e-12)


def test_the_named_frames_are_the_parameters_frames(robot, arm):
    robot = _fresh(robot)
    for r in (robot, arm):
        assert r.ee_frame == r.params.ee_frame and r.model.frames[r.ee_frame_id].name == r.ee_frame
        root = ET.fromstring(r.urdf_text)
        assert [j.get("name") for j in root.iter("joint") if j.get("type") != "fixed"] == list(r.model.names)[2:]
    assert robot.tool_frame == robot.params.tool_frame and robot.model.frames[robot.tool_frame_id].name == \
        robot.tool_frame
    assert arm.tool_frame_id is None and not arm.tool_frame


def test_an_unknown_tool_frame_is_named_with_the_key_to_set(robot):
    params = replace(robot.params, tool_frame="nowhere")
    with pytest.raises(FrameNotFoundError, match=r"tool frame 'nowhere' .*set \[frames\] tool") as info:
        UVMS(robot.model, robot.visual_model, robot.hydro, params, robot.urdf_text)
    assert robot.ee_frame in str(info.value) and "universe" not in str(info.value)


def test_an_overflowing_velocity_is_reported(robot):
    v = np.zeros(robot.nv)
    v[0] = 1e200                   # the mass matrix does not depend on v: only n overflows
    with pytest.raises(NonFiniteError, match="overflows"):
        robot.dynamics(robot.neutral(), v)


def test_damping_adds_an_odd_force_to_the_other_terms(robot):
    # the damping wrench D(nu) nu is odd in the velocity, the added-mass Coriolis and rigid-body terms are even:
    # so n(q, v) with damping minus n(q, v) without is odd in v, and not zero
    robot = _fresh(robot)
    off = robot.with_options(damping=False)
    rng = np.random.default_rng(8)
    q = robot.configuration(rpy=(0.2, -0.1, 0.4), joints=rng.uniform(-1.0, 1.0, robot.n_joints))
    v = 0.5 * rng.normal(size=robot.nv)
    d_plus = robot.nonlinear_effects(q, v) - off.nonlinear_effects(q, v)
    d_minus = robot.nonlinear_effects(q, -v) - off.nonlinear_effects(q, -v)
    assert np.linalg.norm(d_plus) > 1.0
    np.testing.assert_allclose(d_minus, -d_plus, rtol=0, atol=1e-9 * np.linalg.norm(d_plus))


@pytest.mark.parametrize("call, name", [
    (lambda r: r.configuration(position=[0.0, 0.0]), "position"),
    (lambda r: r.configuration(rpy=[0.0, 0.0]), "rpy"),
    (lambda r: r.configuration(quaternion=[1.0, 0.0, 0.0]), "quaternion"),
    (lambda r: r.configuration(joints=[0.0]), "joints"),
    (lambda r: r.dynamics(r.neutral(), np.zeros(3)), "v"),
])
def test_a_wrong_length_is_named(robot, call, name):
    from uvms_wbc.exceptions import ShapeError
    with pytest.raises(ShapeError, match=rf"^{name} "):
        call(_fresh(robot))
