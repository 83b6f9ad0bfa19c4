"""Real-time factor of the closed loop and where its time goes (Sec. 5.2, CWBC, by default).

    python benchmarks/bench_closed_loop.py [SCENARIO] [--controller cwbc] [--duration S] [--repeat N]

Prints the real-time factor (simulated seconds per wall-clock second, one core) of each repetition and their
median, and the split of the wall time by stage: model (kinematics and vision of the observation), solver
(task levels and the whole-body solve), controller (velocity controller with its hydrodynamic model and
thrust allocation), integration (the plant's dynamics, contact and step). The goal is 20x real time.
"""

from __future__ import annotations

import argparse
import statistics
import time

from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.sim.simulator import Simulation

GOAL = 20.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="moving-contact")
    parser.add_argument("--controller", default="cwbc")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    factors, splits = [], []
    for _ in range(args.repeat):
        sim = Simulation(scenario, controller=args.controller, duration=args.duration)
        start = time.perf_counter()
        sim.run()
        wall = time.perf_counter() - start
        factors.append(sim.duration / wall)
        splits.append({k: v / wall for k, v in sim.metrics["timing"].items()})
    rtf = statistics.median(factors)
    print(f"{args.scenario} / {args.controller}, {sim.duration:g} s simulated, {args.repeat} runs")
    print("real-time factor: " + ", ".join(f"{f:.2f}" for f in factors) + f"  (median {rtf:.2f}, goal {GOAL:g}: "
          + ("met)" if rtf >= GOAL else f"missed by {GOAL / rtf:.1f}x)"))
    print("share of the wall time (median over runs):")
    for stage in splits[0]:
        share = statistics.median(s[stage] for s in splits)
        print(f"  {stage:<12s} {100 * share:5.1f} %")
    rest = 1.0 - sum(statistics.median(s[k] for s in splits) for k in splits[0])
    print(f"  {'other':<12s} {100 * rest:5.1f} %   (recording, sensor, events, bookkeeping)")


if __name__ == "__main__":
    main()
