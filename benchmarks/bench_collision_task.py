"""CPU time of the collision_avoidance task per stack step, on the collision-rock scenario's states.

    python benchmarks/bench_collision_task.py [--duration S] [--repeat N]

Runs the scenario once (HWBC) and replays its recorded states: for each task of type collision_avoidance, the
microseconds of its level (the coal distances, witness points and Jacobian rows of every pair) per state, and
the same for the kinematic observation the tasks share. Prints one line per task and the pair counts.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import uvms_wbc
from uvms_wbc.observation import KinematicObserver


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time [s] of the run replayed")
    parser.add_argument("--repeat", type=int, default=3, help="passes over the states (the best is kept)")
    args = parser.parse_args()
    sc = uvms_wbc.load_scenario("collision-rock")
    sim = uvms_wbc.Simulation(sc, controller="hwbc", duration=args.duration)
    states = sim.run().arrays
    robot = sim.components.robot
    tasks = {n: t for n, t in sim.components.tasks.items() if t.type_name == "collision_avoidance"}
    observer = KinematicObserver(robot)
    q, v = states["q"], states["v"]
    best: dict[str, float] = {}
    for _ in range(args.repeat):
        t0 = time.process_time()
        observations = [observer.observe(q[i], v[i]) for i in range(len(q))]
        best["observation"] = min(best.get("observation", np.inf), (time.process_time() - t0) / len(q))
        for name, task in tasks.items():
            t0 = time.process_time()
            for i, obs in enumerate(observations):
                task.level(obs, float(states["t"][i]))
            best[name] = min(best.get(name, np.inf), (time.process_time() - t0) / len(q))
    print(f"collision-rock, {len(q)} recorded states of a {args.duration:g} s HWBC run, best of {args.repeat}:")
    print(f"  observation (joint kinematics and Jacobians): {1e6 * best['observation']:.0f} us per state")
    for name, task in tasks.items():
        print(f"  {name} ({len(task.pair_names)} pairs): {1e6 * best[name]:.0f} us per level")


if __name__ == "__main__":
    main()
