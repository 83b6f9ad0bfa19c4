"""The shipped collision-rock scenario in closed loop: the arm reaches past the rock and keeps its clearance, and
the same run without the collision_avoidance tasks goes through the rock; the self pairs stop a posture that
would fold the arm into the hull (the paper's q0, whose cylinders lie inside the hull's box)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import uvms_wbc
from uvms_wbc.sim.scenario import load_scenario, parse_scenario
from uvms_wbc.tasks import CollisionAvoidanceTask

pytestmark = pytest.mark.slow  # closed-loop runs of 8-15 s

ROBOT = uvms_wbc.load_uvms()
#: how far below min_distance a pair may come [m]: the damper holds the reference zeta* at 100 Hz; the velocity
#: loop (10 % model error) follows it with a lag, so the true distance may dip a little below
TOLERANCE = 2e-3


def without_avoidance(sc):
    keep = tuple(t for t in sc.stack.initial if sc.task(t).type != "collision_avoidance")
    return replace(sc, stack=replace(sc.stack, initial=keep))


def test_the_arm_reaches_past_the_rock_and_keeps_clear_and_without_the_task_it_collides():
    sc = load_scenario("collision-rock")
    rock = CollisionAvoidanceTask(ROBOT, sc.obstacles)
    own = CollisionAvoidanceTask(ROBOT, self_pairs=True)
    target = np.asarray(sc.task("reach").values["target"])
    res = uvms_wbc.Simulation(sc, controller="hwbc").run()
    q = res.arrays["q"]
    assert rock.distances_along(q).min() >= sc.task("avoid_rock").values["min_distance"] - TOLERANCE
    assert own.distances_along(q).min() >= sc.task("avoid_self").values["min_distance"] - TOLERANCE
    assert np.linalg.norm(res.arrays["p_ee"][-1] - target) < 5e-3
    bare = uvms_wbc.Simulation(without_avoidance(sc), controller="hwbc").run()
    assert rock.distances_along(bare.arrays["q"]).min() < -0.05  # straight through the rock


def test_self_pairs_stop_the_arm_folding_into_the_hull():
    text = """
extends = "collision-rock"
name = "fold"
duration = 8.0
[[tasks]]
name = "fold"
type = "posture"
joints_deg = [0.0, -60.0, -60.0, 0.0, 0.0, 0.0]   # the paper's q0: link4's cylinder 0.1 m inside the hull's box
max_rate = 0.5
[stack]
initial = ["avoid_self", "limits", "level", "fold"]
"""
    sc = parse_scenario(text, Path("/tmp/fold.toml"))
    own = CollisionAvoidanceTask(ROBOT, self_pairs=True)
    held = own.distances_along(uvms_wbc.Simulation(sc, controller="hwbc").run().arrays["q"]).min()
    free = own.distances_along(uvms_wbc.Simulation(without_avoidance(sc), controller="hwbc").run().arrays["q"])
    assert held >= sc.task("avoid_self").values["min_distance"] - TOLERANCE
    assert free.min() < -0.05
