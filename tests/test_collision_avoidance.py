"""The collision_avoidance task: its distances against sampled geometry read from the URDF's text (no coal), its
Jacobian against finite differences of the distance, the velocity damper's bounds, the pairs it keeps, its errors,
its keys and the [[obstacles]] tables of a scenario, and the level in the strict cascade."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import uvms_wbc
from uvms_wbc.cli import main
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.loader import model_dir
from uvms_wbc.model.obstacles import Obstacle
from uvms_wbc.observation import KinematicObserver
from uvms_wbc.sim.components import build_components
from uvms_wbc.sim.scenario import load_scenario, parse_scenario, with_overrides
from uvms_wbc.solvers import Level
from uvms_wbc.solvers.hierarchical import HierarchicalSolver
from uvms_wbc.tasks import CollisionAvoidanceTask

ROBOT = uvms_wbc.load_uvms()
ROCK = Obstacle.sphere("rock", [1.5, 0.2, 0.6], 0.2)
BLOCK = Obstacle.box("block", [1.2, -0.5, 0.3], [0.2, 0.3, 0.4], pin.rpy.rpyToMatrix(0.3, 0.2, 0.1))
FLOOR = Obstacle.plane("floor", [0.0, 0.2, -1.0], -1.5)  # solid below ~1.5 m depth, tilted
Q = ROBOT.configuration(position=[0.1, 0.0, 0.2], rpy=[0.1, -0.1, 0.3], joints=[0.2, 0.6, 1.1, 0.3, 0.5, -0.2])


def observe(q: np.ndarray):
    return KinematicObserver(ROBOT).observe(q, np.zeros(ROBOT.nv))


def urdf_cylinders() -> dict[str, tuple[pin.SE3, float, float]]:
    """Each link's collision cylinder from the URDF's text: placement in the link, radius, length [m]."""
    out = {}
    for link in ET.parse(model_dir() / "uvms.urdf").getroot().iter("link"):
        col = link.find("collision")
        if col is None or col.find("geometry/cylinder") is None:
            continue
        origin, cyl = col.find("origin"), col.find("geometry/cylinder")
        xyz = [float(x) for x in origin.get("xyz").split()]
        rpy = [float(x) for x in origin.get("rpy").split()]
        out[link.get("name")] = (
            pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz)),
            float(cyl.get("radius")),
            float(cyl.get("length")),
        )
    return out


def cylinder_surface(q: np.ndarray, link: str, n: int = 240) -> np.ndarray:
    """(K, 3) points on ``link``'s collision cylinder at ``q``, in I: its side and its two caps."""
    placement, r, length = urdf_cylinders()[link]
    M = ROBOT.frame_placement(q, link) * placement
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    h = np.linspace(-length / 2, length / 2, n)
    A, H = np.meshgrid(a, h)
    side = np.stack([r * np.cos(A).ravel(), r * np.sin(A).ravel(), H.ravel()], axis=1)
    rho = np.linspace(0.0, r, n // 4)
    A2, R2 = np.meshgrid(a, rho)
    disc = np.stack([(R2 * np.cos(A2)).ravel(), (R2 * np.sin(A2)).ravel()], axis=1)
    caps = [np.column_stack([disc, np.full(len(disc), z)]) for z in (-length / 2, length / 2)]
    local = np.vstack([side, *caps])
    return local @ M.rotation.T + M.translation


def test_distances_match_sampled_urdf_geometry_for_a_sphere_a_box_and_a_plane():
    task = CollisionAvoidanceTask(ROBOT, [ROCK, BLOCK, FLOOR])
    d, _ = task.distances(observe(Q))
    rows = dict(zip(task.pair_names, d, strict=True))
    R_box = BLOCK.rotation
    for link in ("link2", "link4", "link6"):
        pts = cylinder_surface(Q, link)
        sphere = np.linalg.norm(pts - ROCK.position, axis=1).min() - ROCK.radius
        local = (pts - BLOCK.position) @ R_box  # the points in the box's frame
        box = np.linalg.norm(np.maximum(np.abs(local) - BLOCK.size / 2, 0.0), axis=1).min()
        plane = (pts @ FLOOR.normal - FLOOR.offset).min()
        for value, obstacle in ((sphere, "rock"), (box, "block"), (plane, "floor")):
            assert value > 0.02, (link, obstacle)  # apart: the sampled minimum is the distance
            assert rows[f"{link}_0 / obstacle:{obstacle}"] == pytest.approx(value, abs=1.5e-3), (link, obstacle)


def test_a_penetration_is_a_negative_distance_of_its_depth():
    M = ROBOT.frame_placement(Q, "link6")
    centre = M.act(np.array([0.0, 0.0, 0.111]))  # the middle of link6's cylinder (radius 0.05)
    inside = Obstacle.sphere("inside", centre + 0.07 * M.rotation[:, 0], 0.05)  # 7 cm off the axis
    task = CollisionAvoidanceTask(ROBOT, [inside], links=["link6"])
    assert task.distances(observe(Q))[0][0] == pytest.approx(0.07 - 0.05 - 0.05, abs=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_jacobian_is_the_derivative_of_the_distance(seed):
    rng = np.random.default_rng(seed)
    task = CollisionAvoidanceTask(ROBOT, [ROCK, BLOCK, FLOOR], self_pairs=True, influence_distance=10.0)
    q = ROBOT.configuration(
        position=rng.uniform(-0.2, 0.2, 3), rpy=rng.uniform(-0.3, 0.3, 3), joints=Q[7:] + rng.uniform(-0.3, 0.3, 6)
    )
    d, J = task.distances(observe(q))
    eps = 1e-5
    fd = np.zeros_like(J)
    for i in range(ROBOT.nv):  # along zeta's coordinates: the base's body velocity, joint rates
        step = np.zeros(ROBOT.nv)
        step[i] = eps
        up = task.distances(observe(pin.integrate(ROBOT.model, q, step)))[0]
        down = task.distances(observe(pin.integrate(ROBOT.model, q, -step)))[0]
        fd[:, i] = (up - down) / (2 * eps)
    assert np.all(np.abs(d) > 1e-3)  # no pair touching (where the distance has a kink)
    assert np.abs(J - fd).max() < 1e-4 * max(1.0, np.abs(fd).max())
    assert np.abs(fd).max() > 0.1  # the check is not of zeros


def test_the_bounds_are_the_velocity_damper_and_open_beyond_the_influence_distance():
    task = CollisionAvoidanceTask(
        ROBOT, [ROCK, BLOCK, FLOOR], self_pairs=True, min_distance=0.1, influence_distance=0.4, gain=2.0, max_rate=0.05
    )
    obs = observe(Q)
    d, J = task.distances(obs)
    level = task.level(obs, 0.0)
    near, far = d < 0.4, d >= 0.4
    assert near.any() and far.any() and (d < 0.1).any()  # every branch of the law is exercised
    expected = np.minimum(-2.0 * (d - 0.1), 0.05)
    assert np.array_equal(level.lower[near], expected[near])
    assert np.all(np.isneginf(level.lower[far])) and np.all(np.isposinf(level.upper))
    assert np.array_equal(level.J[near], J[near]) and not level.J[far].any()


def test_self_pairs_leave_out_adjacent_links_and_those_that_overlap_at_the_neutral_configuration():
    task = CollisionAvoidanceTask(ROBOT, self_pairs=True)
    neutral = task.distances(observe(ROBOT.neutral()))[0]
    assert np.all(neutral > 0.0)
    pairs = set(task.pair_names)
    assert "base_link_0 / link2_0" in pairs and "link1_0 / link3_0" in pairs
    assert "base_link_0 / link1_0" not in pairs and "link2_0 / link3_0" not in pairs  # adjacent
    # link2 and link4, across the short link3, overlap at q = 0 (a point of link4's surface inside link2's
    # cylinder, from the URDF's numbers): left out
    placement, r, length = urdf_cylinders()["link2"]
    M = ROBOT.frame_placement(ROBOT.neutral(), "link2") * placement
    local = (cylinder_surface(ROBOT.neutral(), "link4") - M.translation) @ M.rotation
    inside = (np.hypot(local[:, 0], local[:, 1]) < r) & (np.abs(local[:, 2]) < length / 2)
    assert inside.any() and "link2_0 / link4_0" not in pairs
    limited = CollisionAvoidanceTask(ROBOT, self_pairs=True, links=["link6"])
    assert limited.pair_names and all("link6_0" in p for p in limited.pair_names)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"links": ["nolink"]}, "unknown link 'nolink'"),
        ({"links": ["E"]}, "link 'E' has no <collision> geometry"),
        (
            {"min_distance": 0.3, "influence_distance": 0.2},
            "influence_distance (0.2) must be finite and > min_distance",
        ),
        ({"obstacles": []}, "no pair to keep apart"),
    ],
)
def test_bad_arguments_are_named_errors(kwargs, needle):
    args = {"obstacles": [ROCK], **kwargs}
    with pytest.raises(ParameterError) as info:
        CollisionAvoidanceTask(ROBOT, **args)
    assert needle in str(info.value)


def test_an_inequality_level_of_the_strict_cascade_holds_the_row_against_a_lower_level():
    task = CollisionAvoidanceTask(ROBOT, [ROCK], links=["link6"], influence_distance=1.0)
    obs = observe(Q)
    top = task.level(obs, 0.0)
    J = task.distances(obs)[1]
    towards = -J[0] / np.linalg.norm(J[0])  # a motion straight into the rock, fast
    lower = Level(towards[None, :], 1.0, 1.0, "into the rock")
    zeta = HierarchicalSolver(n=ROBOT.nv).solve([top, lower]).zeta
    assert J[0] @ zeta >= top.lower[0] - 1e-7  # the damper holds
    assert J[0] @ zeta == pytest.approx(top.lower[0], abs=1e-6)  # ... and binds: the lower level asks for more
    free = HierarchicalSolver(n=ROBOT.nv).solve([lower]).zeta
    assert J[0] @ free < top.lower[0] - 0.1  # without it, the row is violated
    below = HierarchicalSolver(n=ROBOT.nv).solve([lower, top]).zeta  # below the level that drives into the rock
    assert towards @ below == pytest.approx(1.0, abs=1e-6) and J[0] @ below < top.lower[0] - 0.1


# ------------------------------------------------------------------ scenario keys
BASE = """
extends = "collision-rock"
name = "obstacles-test"
"""


def scenario(text: str):
    return parse_scenario(BASE + text, Path("/tmp/obstacles-test.toml"))


def test_the_shipped_scenario_reads_its_obstacle_and_tasks():
    sc = load_scenario("collision-rock")
    (rock,) = sc.obstacles
    assert (rock.name, rock.shape, rock.radius) == ("rock", "sphere", 0.1)
    assert np.array_equal(rock.position, [1.10, 0.27, 5.47])
    parts = build_components(sc, "hwbc")
    assert parts.tasks["avoid_rock"].pair_names[-1] == "link6_0 / obstacle:rock"
    assert with_overrides(sc, {"obstacles.rock.radius": 0.2}).obstacles[0].radius == 0.2


def test_obstacle_tables_of_each_shape_and_extends_merging_by_name():
    sc = scenario("""
[[obstacles]]
name = "rock"
radius = 0.3
[[obstacles]]
name = "crate"
shape = "box"
position = [1.0, 2.0, 3.0]
size = [0.2, 0.4, 0.6]
quaternion = [0.0, 0.0, 0.0, 1.0]
[[obstacles]]
name = "floor"
shape = "plane"
normal = [0.0, 0.5, -0.5]
offset = -8.0
""")
    rock, crate, floor = sc.obstacles
    assert rock.radius == 0.3 and np.array_equal(rock.position, [1.10, 0.27, 5.47])  # merged by name
    assert np.allclose(crate.rotation, np.diag([-1.0, -1.0, 1.0])) and np.array_equal(crate.size, [0.2, 0.4, 0.6])
    assert np.allclose(floor.normal, [0.0, 0.5**0.5, -(0.5**0.5)]) and floor.offset == -8.0
    assert floor.geometry().d == pytest.approx(-8.0)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (
            '[[obstacles]]\nname = "b"\nshape = "cone"\nposition = [0, 0, 0]\n',
            "obstacles[1].shape: must be one of sphere, box, plane, got 'cone'",
        ),
        ('[[obstacles]]\nname = "b"\nshape = "sphere"\nposition = [0, 0, 0]\n', "a sphere needs `radius`"),
        (
            '[[obstacles]]\nname = "b"\nshape = "sphere"\nposition = [0, 0, 0]\nradius = 1.0\nsize = [1, 1, 1]\n',
            "a sphere takes no `size`",
        ),
        (
            '[[obstacles]]\nname = "b"\nshape = "sphere"\nposition = [0, 0, 0]\nradius = -1.0\n',
            "obstacles[1].radius: must be in (0, 1000] m",
        ),
        ('[[obstacles]]\nname = "b"\nshape = "plane"\nnormal = [0, 0, 0]\noffset = 1.0\n', "normal must not be zero"),
        ('[[obstacles]]\nname = "rock"\nshape = "box"\n', "a box needs `size`"),  # the rock's position merged
        ('[[tasks]]\nname = "avoid_rock"\nobstacles = ["rokc"]\n', "unknown obstacle 'rokc' (did you mean 'rock'?)"),
    ],
)
def test_bad_obstacle_tables_are_named_errors(text, needle):
    with pytest.raises(ParameterError) as info:
        scenario(text)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("obstacles.rock.shape", '"cylinder"', "shape: must be one of sphere, box, plane"),
        ("tasks.avoid_rock.obstacles", '["boulder"]', "unknown obstacle 'boulder'"),
        ("tasks.avoid_rock.links", '["link9"]', "unknown link 'link9'"),
    ],
)
def test_the_command_line_refuses_bad_obstacles_in_one_line_with_exit_2(tmp_path, capsys, key, value, needle):
    code = main(
        [
            "run",
            "collision-rock",
            "--set",
            f"{key}={value}",
            "--duration",
            "0.05",
            "--quiet",
            "--no-plots",
            "--no-replay",
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0], err


def test_the_observations_point_jacobian_is_the_rate_of_a_point_fixed_to_the_body():
    obs = observe(Q)
    joint = ROBOT.model.getJointId("joint4")
    point = np.array([1.0, -0.3, 0.5])  # [m] in I, carried by link4's body
    body = ROBOT.model.createData()
    pin.forwardKinematics(ROBOT.model, body, Q)
    local = body.oMi[joint].actInv(point)
    zeta = np.random.default_rng(3).normal(size=ROBOT.nv)
    eps = 1e-6
    moved = []
    for sign in (1.0, -1.0):
        pin.forwardKinematics(ROBOT.model, body, pin.integrate(ROBOT.model, Q, sign * eps * zeta))
        moved.append(body.oMi[joint].act(local))
    rate = (moved[0] - moved[1]) / (2 * eps)
    assert np.allclose(obs.point_jacobian(joint, point) @ zeta, rate, atol=1e-7)
    direction = np.array([0.3, -0.4, 0.866])
    assert obs.point_rate_row(joint, point, direction) @ zeta == pytest.approx(direction @ rate, abs=1e-7)
    assert not obs.point_jacobian(0, point).any()  # a point of the world does not move


@pytest.mark.slow  # loads the Falcon's meshes and differences 13 pairs along 12 coordinates
def test_a_robot_of_meshes_gets_signed_distances_and_their_jacobian_on_the_convex_hulls():
    from uvms_wbc.sim.components import load_robot

    falcon = load_robot(load_scenario("falcon-bravo7"))  # example-robot-data's Falcon + Bravo 7: STL meshes
    rock = Obstacle.sphere("rock", [-0.6, -1.3, -5.5], 0.1)
    task = CollisionAvoidanceTask(falcon, [rock], influence_distance=10.0)
    q = falcon.configuration(
        position=[0.0, 0.0, -5.0], rpy=[0.05, -0.03, 0.1], joints=[-1.5708, 0.5, 2.5, 0.0, 1.5, 0.0]
    )
    observer, zero = KinematicObserver(falcon), np.zeros(falcon.nv)
    d, J = task.distances(observer.observe(q, zero))
    eps, fd = 1e-5, np.zeros_like(J)
    for i in range(falcon.nv):
        step = np.zeros(falcon.nv)
        step[i] = eps
        up = task.distances(observer.observe(pin.integrate(falcon.model, q, step), zero))[0]
        down = task.distances(observer.observe(pin.integrate(falcon.model, q, -step), zero))[0]
        fd[:, i] = (up - down) / (2 * eps)
    assert np.all(np.isfinite(d)) and d.min() > 0.0 and len(d) == 13  # every geometry of the robot, apart
    assert np.abs(J - fd).max() < 2e-3 and np.abs(fd).max() > 0.1
    touching = Obstacle.sphere("touching", falcon.frame_placement(q, "link6").translation, 0.05)
    assert CollisionAvoidanceTask(falcon, [touching], links=["link6"]).distances(observer.observe(q, zero))[0][0] < 0
