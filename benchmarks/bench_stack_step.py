"""Where the 100 Hz Python side of the closed loop spends its time, per stack step.

    python benchmarks/bench_stack_step.py [SCENARIO] [--controller cwbc] [--duration S] [--repeat N]

Runs the scenario (default ``transition``, the paper's S1 -> S2 stack, CWBC) as ``uvms-wbc run`` does, without a
run file, with timers around the 100 Hz stages, and prints microseconds per stack step (median over the
repetitions) and each stage's share of the whole loop's time:

- observation: ``Simulation.observe`` (joint kinematics, frames, camera, image points, reprojection, moments and
  their Jacobians; the measured force);
- levels: the compiled levels of the shipped tasks (``LevelKernels.levels``, with the observation's arrays they
  read) and every ``Task.level`` call of the whole-body step (Jacobians, errors, references, the ``Level``);
- whole-body rest: ``WholeBodyController.step`` minus its levels and minus the solver;
- solver: ``TransitionStack.step`` / ``WeightedSolver.solve`` (the cascade, not this stage's subject);
- events: the stack events' checks (``Schedule.apply_due``);
- record: the 100 Hz rows (``RunRecord.add``).

"observation + levels" is the figure the 100 Hz Python side is held to (<= 350 us on the paper's stack). Between
two stack steps the run's 1 kHz loop (ten plant steps) evicts much of what the caches held; the script also
replays the run's observed states without it ("replayed": the observation and every task's level, the force task
included, state after state), which is the 100 Hz side's cost on its own. The
stages are timed in this process's CPU time (``time.process_time``: on a shared machine other processes' load
does not count; ``--clock wall`` for ``time.perf_counter``); the cost of the timers themselves (measured on an
empty function, about a microsecond per timed call) is taken off each stage.
The script prints the CPU model and the load average beside the figures.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from uvms_wbc.control.whole_body import WholeBodyController
from uvms_wbc.sim.run_record import RunRecord
from uvms_wbc.sim.scenario import load_scenario
from uvms_wbc.sim.schedule import Schedule
from uvms_wbc.sim.simulator import Simulation
from uvms_wbc.solvers import TransitionStack, WeightedSolver
from uvms_wbc.tasks import Task
from uvms_wbc.tasks.compiled_levels import LevelKernels

STAGES = ("observation", "levels", "whole-body rest", "solver", "events", "record")
GOAL_US = 350.0


class StageTimer:
    """Accumulates exclusive time per stage: time spent in a nested timed call counts for the inner stage."""

    def __init__(self, clock: Callable[[], float] = time.process_time) -> None:
        self.clock = clock
        self.total = dict.fromkeys((*STAGES, "whole-body"), 0.0)
        self.calls = dict.fromkeys((*STAGES, "whole-body"), 0)
        self._stack: list[list[float]] = []       # per open call: [child time]

    def wrap(self, stage: str, fn: Callable) -> Callable:
        @functools.wraps(fn)
        def timed(*args, **kwargs):
            self._stack.append([0.0])
            t0 = self.clock()
            try:
                return fn(*args, **kwargs)
            finally:
                dt = self.clock() - t0
                child = self._stack.pop()[0]
                self.total[stage] += dt - child
                self.calls[stage] += 1
                if self._stack:
                    self._stack[-1][0] += dt
        return timed


def _patch(timer: StageTimer) -> list[tuple[object, str, object]]:
    targets = [(Simulation, "observe", "observation"), (Task, "level", "levels"), (LevelKernels, "levels", "levels"),
               (WholeBodyController, "step", "whole-body"), (TransitionStack, "step", "solver"),
               (WeightedSolver, "solve", "solver"), (Schedule, "apply_due", "events"), (RunRecord, "add", "record")]
    saved = []
    for owner, name, stage in targets:
        original = owner.__dict__[name]
        saved.append((owner, name, original))
        setattr(owner, name, timer.wrap(stage, original))
    return saved


def measure(scenario: str, controller: str, duration: float | None, clock: str = "cpu") -> dict[str, float]:
    """One run: microseconds per stack step by stage, the stack steps and the loop's time, on ``clock``."""
    sc = load_scenario(scenario)
    sim = Simulation(sc, controller=controller, duration=duration)
    tick = time.process_time if clock == "cpu" else time.perf_counter
    timer = StageTimer(tick)
    saved = _patch(timer)
    states: list[tuple[np.ndarray, np.ndarray, float | None]] = []     # every observed (q, v, force), for replay
    observe = Simulation.observe

    def observing(self, q, v, force=None):
        states.append((q.copy(), v.copy(), force))
        return observe(self, q, v, force)

    Simulation.observe = observing
    try:
        start = tick()
        sim.run()
        wall = tick() - start
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)
    steps = round(sim.duration * sc.rates.stack)
    cost = timer_cost(tick)
    timer.total["whole-body rest"] = timer.total["whole-body"]
    timer.calls["whole-body rest"] = timer.calls["whole-body"]
    # a timed call's own clock reads land partly in it and partly in its caller: take one clock pair per call off
    out = {stage: 1e6 * max(0.0, timer.total[stage] - cost * timer.calls[stage]) / steps for stage in STAGES}
    out["wall_per_stack_step"] = 1e6 * wall / steps
    out["stack_steps"] = steps
    out["replayed"] = 1e6 * replay(sim, states, tick)
    return out


def replay(sim: Simulation, states: list, tick: Callable[[], float]) -> float:
    """Seconds per state for the observation and every task's level (as the whole-body step builds them: the
    compiled ones in one call, the others in Python), the states replayed one after the other (times: one stack
    period apart from 0)."""
    dt = 1.0 / sim.scenario.rates.stack
    kernels = LevelKernels(sim.tasks)
    start = tick()
    for k, (q, v, force) in enumerate(states):
        obs = sim.observe(q, v, force)
        built = kernels.levels(obs, k * dt, sim.robot.nv)
        for name, task in sim.tasks.items():
            if name not in built:
                task.level(obs, k * dt)
    return (tick() - start) / max(1, len(states))


def timer_cost(tick: Callable[[], float], rounds: int = 20000) -> float:
    """Seconds that one timed call adds (two clock reads and the wrapper), measured on an empty function."""
    timer = StageTimer(tick)
    empty = timer.wrap("levels", lambda: None)
    start = tick()
    for _ in range(rounds):
        empty()
    return (tick() - start) / rounds


def _cpu() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="transition")
    parser.add_argument("--controller", default="cwbc")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds (default 5)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                        help="cpu: this process's CPU time (default); wall: elapsed time")
    args = parser.parse_args()
    runs = [measure(args.scenario, args.controller, args.duration, args.clock) for _ in range(args.repeat)]
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    wall = med["wall_per_stack_step"]
    print(f"{args.scenario} / {args.controller}, {args.duration:g} s simulated ({int(med['stack_steps'])} stack "
          f"steps), {args.repeat} runs, {args.clock} time; {_cpu()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}")
    print(f"{'stage':<18s} {'us / stack step':>16s} {'share of loop':>14s}")
    for stage in STAGES:
        print(f"{stage:<18s} {med[stage]:16.1f} {100 * med[stage] / wall:13.1f} %")
    side = med["observation"] + med["levels"]
    print(f"{'observation+levels':<18s} {side:16.1f} {100 * side / wall:13.1f} %   (goal <= {GOAL_US:g} us: "
          + ("met)" if side <= GOAL_US else "missed)"))
    print(f"{'replayed':<18s} {med['replayed']:16.1f} {'':>14s}   (observation + every task's level, without the "
          "1 kHz loop in between)")
    print(f"{'whole loop':<18s} {wall:16.1f} {100.0:13.1f} %   (per 10 plant steps: plant, controller, ...)")


if __name__ == "__main__":
    main()
