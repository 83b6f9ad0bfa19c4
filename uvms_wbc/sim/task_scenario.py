"""A scenario built in Python (:func:`scenario_from_tasks`, behind
:meth:`~uvms_wbc.sim.simulator.Simulation.from_tasks`): task objects, a stack, :class:`Event` objects and the
keys of the ``[initial]`` and ``[plant]`` tables become the table a scenario file would give, and the file's own
parser reads it. So a run built in Python is checked, wired and recorded exactly as the same run written in
TOML: one code path, the same run file, metrics and figures.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.sim.scenario import ACTIONS, Scenario
from uvms_wbc.sim.scenario.parsing import parse_table
from uvms_wbc.tasks import Task

#: the scenario's name when none is given (run folders are named after it)
DEFAULT_NAME = "python-stack"


@dataclass(frozen=True)
class Event:
    """One change of the stack, as a ``[[stack.events]]`` table: ``action`` ``"add"``, ``"remove"`` or
    ``"swap"``, at time ``at`` [s] and/or ``when`` a condition holds (``"reach.error < 0.05"``, ``"a_n <
    0.361"``; the file's signals). ``task``: the task to add or remove (a task or its name); ``tasks``: the two
    of a swap; ``index``: an added task's priority (0 = top; default the bottom); ``duration``: the CWBC
    transition time [s] (default the stack's). Events happen in the order listed, as in a file."""

    at: float | None = None
    when: str | None = None
    action: str = "add"
    task: Task | str | None = None
    tasks: Sequence[Task | str] | None = None
    index: int | None = None
    duration: float | None = None

    def __post_init__(self) -> None:
        if self.at is None and self.when is None:
            raise ParameterError(f"Event({self.action!r}): give `at` [s] or `when` (or both)")
        if self.action not in ACTIONS:
            raise ParameterError(f"Event: unknown action {self.action!r} (choose from {', '.join(ACTIONS)})")

    def named_tasks(self) -> list[Task]:
        """The task objects this event names (not those named by a string)."""
        named = [self.task] if self.task is not None else list(self.tasks or ())
        return [t for t in named if isinstance(t, Task)]

    def table(self) -> dict[str, Any]:
        """The event as a ``[[stack.events]]`` table (tasks by name)."""
        out: dict[str, Any] = {"action": self.action}
        for key in ("at", "when", "index", "duration"):
            value = getattr(self, key)
            if value is not None:
                out[key] = _plain(value)
        if self.task is not None:
            out["task"] = _name(self.task)
        if self.tasks is not None:
            out["tasks"] = [_name(t) for t in self.tasks]
        return out


def scenario_from_tasks(
    tasks: Sequence[Task] | Mapping[str, Task],
    stack: Sequence[Task | str] | None = None,
    events: Sequence[Event] = (),
    initial: Mapping[str, Any] | None = None,
    *,
    duration: float,
    controller: str = "cwbc",
    seed: int = 0,
    model_error: float = 0.0,
    name: str = DEFAULT_NAME,
    transition_duration: float | None = None,
    rates: Mapping[str, Any] | None = None,
    velocity_controller: Mapping[str, Any] | None = None,
    **plant_options: Any,
) -> Scenario:
    """The :class:`~uvms_wbc.sim.scenario.Scenario` of a stack built in Python, read by the scenario files' parser:
    ``tasks`` (every task the run may use; a task named by the stack or an event is added if missing), ``stack`` the
    stack at t = 0 (tasks or names, highest first; default: ``tasks`` in their order), ``events``, ``initial`` the
    ``[initial]`` table's keys (``position`` [m], ``rpy_deg`` [deg], ``joints`` [rad] or ``joints_deg``),
    ``duration`` [s], ``controller``, ``seed``, ``model_error`` and ``plant_options`` the ``[plant]`` table's keys
    (``disturbance``, ``thruster_lag``, ...), ``rates`` and ``velocity_controller`` those tables'. A bad value raises
    the :class:`ParameterError` the file would (an event after the end, an unknown key, ...)."""
    listed = list(tasks.values()) if isinstance(tasks, Mapping) else list(tasks)
    if stack is None:
        stack = list(listed)
    for extra in [*(s for s in stack if isinstance(s, Task)), *(t for ev in events for t in _event(ev).named_tasks())]:
        if not any(extra is t for t in listed):
            listed.append(extra)
    raw: dict[str, Any] = {
        "name": name,
        "duration": _plain(duration),
        "seed": _plain(seed),
        "controller": str(controller).lower(),
        "compare": [str(controller).lower()],
        "plant": {"model_error": _plain(model_error), **{k: _plain(v) for k, v in plant_options.items()}},
        "stack": {"initial": [_name(s) for s in stack], "events": [_event(ev).table() for ev in events]},
    }
    if transition_duration is not None:
        raw["stack"]["transition_duration"] = _plain(transition_duration)
    if initial is not None:
        raw["initial"] = {k: _plain(v) for k, v in dict(initial).items()}
    for key, table in (("rates", rates), ("velocity_controller", velocity_controller)):
        if table is not None:
            raw[key] = {k: _plain(v) for k, v in dict(table).items()}
    return parse_table(raw, scenario_text(raw, listed), None, prebuilt=tuple(listed))


def scenario_text(raw: Mapping[str, Any], tasks: Sequence[Task]) -> str:
    """The scenario as TOML text for the run file (``scenario``): the tables, and one comment line per task made
    in Python (its class and common keys; its own values are in the objects, not in the text)."""
    lines = ["# built in Python (Simulation.from_tasks); the tasks are objects:"]
    for t in tasks:
        lines.append(
            f"#   {t.name}: {type(t).__name__}(gain={t.gain:g}, max_rate={t.max_rate}, "
            f"weight={getattr(t, 'weight', 1.0):g})"
        )
    tables: list[tuple[str, Mapping[str, Any]]] = []
    for key, value in raw.items():
        if isinstance(value, Mapping):
            tables.append((key, value))
        else:
            lines.append(f"{key} = {_toml(value)}")
    for key, table in tables:
        lines.append(f"\n[{key}]")
        for k, v in table.items():
            if k != "events":
                lines.append(f"{k} = {_toml(v)}")
        for ev in table.get("events", ()):
            lines.append(f"\n[[{key}.events]]")
            lines.extend(f"{k} = {_toml(v)}" for k, v in ev.items())
    return "\n".join(lines) + "\n"


def _event(ev: object) -> Event:
    if not isinstance(ev, Event):
        raise ParameterError(f"events: expected uvms_wbc.Event objects, got {type(ev).__name__} {ev!r}")
    return ev


def _name(task: Task | str) -> str:
    if isinstance(task, Task):
        return task.name
    if isinstance(task, str):
        return task
    raise ParameterError(f"expected a task or a task's name, got {type(task).__name__} {task!r}")


def _plain(value: Any) -> Any:
    """``value`` as the TOML reader would give it: numpy arrays and scalars to lists, floats and ints."""
    if isinstance(value, np.ndarray):
        return [_plain(x) for x in value.tolist()]
    if isinstance(value, list | tuple):
        return [_plain(x) for x in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _toml(value: Any) -> str:
    """One TOML value (strings, numbers, booleans and lists of them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if value != value else ("inf" if value > 0 else "-inf"))
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return str(value)
