"""The shipped scenario collision-rock through the Python API: the arm reaches past a rock with collision
avoidance at the top of the strict stack, then the same run without it; the smallest clearance to the rock and
between the robot's own links, and the end-effector's final distance to its target.

    python examples/collision_avoidance.py [--duration S] [--controller hwbc|owbc|cwbc]

The two collision_avoidance tasks are inequality levels (one row per pair of geometries, a velocity damper on
each distance); without them the arm goes straight through the rock.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

import uvms_wbc
from uvms_wbc.tasks import CollisionAvoidanceTask


def clearances(scenario, result) -> tuple[float, float]:
    """The smallest distance [m] over the run to the scenario's obstacles, and between the robot's own links."""
    robot = uvms_wbc.load_uvms()
    rock = CollisionAvoidanceTask(robot, scenario.obstacles)
    own = CollisionAvoidanceTask(robot, self_pairs=True)
    q = result.arrays["q"]
    return float(rock.distances_along(q).min()), float(own.distances_along(q).min())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s] (default: the scenario's)")
    parser.add_argument("--controller", default="hwbc")
    args = parser.parse_args()
    sc = uvms_wbc.load_scenario("collision-rock")
    target = np.asarray(sc.task("reach").values["target"])
    without = replace(
        sc,
        stack=replace(sc.stack, initial=tuple(t for t in sc.stack.initial if sc.task(t).type != "collision_avoidance")),
    )
    print("run                 | min clearance to the rock (m) | min clearance between links (m) | E to target (mm)")
    for label, scenario in (("with avoidance", sc), ("without avoidance", without)):
        result = uvms_wbc.Simulation(scenario, controller=args.controller, duration=args.duration).run()
        rock, own = clearances(sc, result)
        error = 1000 * np.linalg.norm(result.arrays["p_ee"][-1] - target)
        print(f"{label:19s} | {rock:29.4f} | {own:31.4f} | {error:.1f}")
    print(f"(the rock's min_distance: {sc.task('avoid_rock').values['min_distance']} m; negative: inside the rock)")


if __name__ == "__main__":
    main()
