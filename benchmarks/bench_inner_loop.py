"""Cost of the compiled 1 kHz inner loop per plant step, through ``InnerLoop.advance`` in stack-period blocks.

    python benchmarks/bench_inner_loop.py [--steps N] [--repeat R] [--block B]

Runs the paper's UVMS at rest under its velocity controller (zero reference), ``B`` plant steps per call
(the stack period, 10 by default), and prints the best of ``R`` repetitions of ``N`` steps in microseconds
per plant step: the binding's per-call work (its argument checks, the rows it returns) shows here against the
step itself. Compare two checkouts by running it with each on ``PYTHONPATH``, interleaved.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from uvms_wbc import _sim
from uvms_wbc.control.velocity_controller import VelocityController
from uvms_wbc.model import load_uvms
from uvms_wbc.sim.plant import Plant


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--block", type=int, default=10)
    args = parser.parse_args()
    robot = load_uvms()
    plant = Plant(robot, robot.neutral(), np.zeros(robot.nv))
    ctrl = VelocityController(robot)
    loop = _sim.InnerLoop(plant.core, ctrl.core, 1e-3, 1, args.block, 0.0, 0.0)
    zeta, noise = np.zeros(robot.nv), np.zeros(0)
    per_step = []
    for _ in range(args.repeat):
        plant.q, plant.v = robot.neutral(), np.zeros(robot.nv)
        ctrl.reset()
        start = time.perf_counter()
        for k in range(0, args.steps, args.block):
            loop.advance(k, k + args.block, args.steps, zeta, noise)
        per_step.append((time.perf_counter() - start) / args.steps * 1e6)
    print(f"InnerLoop.advance, {args.block} steps per call: {min(per_step):.2f} us per plant step "
          f"(best of {args.repeat} x {args.steps} steps; median {float(np.median(per_step)):.2f})")


if __name__ == "__main__":
    main()
