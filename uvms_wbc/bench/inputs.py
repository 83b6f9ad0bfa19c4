"""The benchmark's inputs on the paper's stack: states and levels met by the closed loop itself.

A short run of a paper scenario (CWBC) is recorded at the stack rate: for each whole-body step the state
``(t, q, v, measured force)`` and the level of every task at that state. ``count`` of these steps, evenly
spread over the run, are the inputs every method is timed on, in time order (warm starts see a control
loop's sequence). The run covers the approach (stack S1) and the force task's insertion (S2 = S1 with
``L_f``), so the inputs include contact states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uvms_wbc.solvers import Level


@dataclass
class PaperInputs:
    """Sampled states of the paper's closed loop with their levels.

    ``levels[i]``: every task's :class:`Level` at state i (by task name); ``stack_s1``/``stack_s2``:
    the paper's stacks before and after the insertion of ``insert_task`` at ``insert_index``;
    ``alphas[i]``: a transition coefficient in (0, 1) for the CWBC step at state i; ``tool_targets[i]``:
    the tool tip's position [m] in I at the next sampled state (Pink's position target).
    """

    scenario: str
    duration: float
    n: int
    bounds: tuple[np.ndarray, np.ndarray]
    t: list[float]
    q: list[np.ndarray]
    v: list[np.ndarray]
    force: list[float]
    levels: list[dict[str, Level]]
    stack_s1: tuple[str, ...]
    stack_s2: tuple[str, ...]
    insert_task: str
    insert_index: int
    alphas: list[float]
    tool_targets: list[np.ndarray]
    insert_time: float
    sim: Any
    """The :class:`~uvms_wbc.sim.simulator.Simulation` the states came from (scene, tasks, scenario)."""

    def stack(self, i: int, names: tuple[str, ...]) -> list[Level]:
        """The levels of ``names`` (highest first) at state i."""
        lv = self.levels[i]
        return [lv[name] for name in names]

    def __len__(self) -> int:
        return len(self.t)


def paper_inputs(count: int = 24, duration: float = 6.0, scenario: str = "transition", seed: int | None = None
                 ) -> PaperInputs:
    """Run ``scenario`` for ``duration`` s with CWBC and keep ``count`` whole-body steps (see the module)."""
    from uvms_wbc.sim.scenario import load_scenario
    from uvms_wbc.sim.simulator import Simulation, SimulationError

    sc = load_scenario(scenario)
    sim = Simulation(sc, controller="cwbc", seed=seed, duration=duration)
    seen: list[tuple[float, Any, dict[str, Level]]] = []
    step = sim.wbc.step

    def recording_step(t: float, obs: Any) -> Any:
        out = step(t, obs)
        seen.append((t, obs, out.levels))
        return out

    sim.wbc.step = recording_step  # type: ignore[method-assign]
    try:
        sim.run()
    except SimulationError:
        pass  # what was seen until the stop is still a set of real states
    if not seen:
        raise RuntimeError(f"the {scenario} run produced no whole-body step")
    idx = np.unique(np.linspace(0, len(seen) - 1, min(count, len(seen))).round().astype(int))
    robot = sim.robot
    b = robot.bounds
    s1 = tuple(sc.stack.initial)
    add = next((e for e in sc.stack.events if e.action == "add"), None)
    task, index = (add.tasks[0], add.index) if add is not None else ("L_f", 1)
    s2 = (*s1[:index], task, *s1[index:])
    events = [e["t"] for e in sim.metrics.get("events", []) if str(e.get("what", "")).startswith("insert")]
    qs = [np.array(seen[i][1].q) for i in idx]
    targets = [robot.tool_placement(qs[min(k + 1, len(qs) - 1)]).translation.copy() for k in range(len(qs))]
    m = len(idx)
    return PaperInputs(
        scenario=sc.name, duration=duration, n=robot.nv,
        bounds=(np.asarray(b.velocity_lower, float), np.asarray(b.velocity_upper, float)),
        t=[float(seen[i][0]) for i in idx], q=qs, v=[np.array(seen[i][1].v) for i in idx],
        force=[float(seen[i][1].force) for i in idx], levels=[seen[i][2] for i in idx],
        stack_s1=s1, stack_s2=s2, insert_task=task, insert_index=int(index),
        alphas=[(k + 0.5) / m for k in range(m)], tool_targets=targets,
        insert_time=float(events[0]) if events else float("nan"), sim=sim,
    )
