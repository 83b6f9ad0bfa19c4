"""From a scenario's merged TOML table to a :class:`~uvms_wbc.sim.scenario.types.Scenario`
(:func:`parse_table`): each section read against its table of :mod:`uvms_wbc.sim.scenario.schema`, the tasks
and the stack's events checked one by one, then the checks that span sections (rates that divide each other,
the vision/force set-up and what needs it).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc.config_reader import Section, name_problem, show
from uvms_wbc.contact import ContactChange
from uvms_wbc.control.modes import MODES
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.sim.scenario.limits import GAIN, MAX_TASKS
from uvms_wbc.sim.scenario.obstacle_tables import check_obstacle_names, parse_obstacles
from uvms_wbc.sim.scenario.schema import EVENT_KEYS, OPTIONAL_SECTIONS, ROOT_KEYS, SECTIONS, SIGNALS, TASK_KEYS
from uvms_wbc.sim.scenario.types import (
    Condition,
    Event,
    Initial,
    ModelSection,
    PlantSection,
    Rates,
    Scenario,
    Stack,
    Study,
    TaskSpec,
    VelocityControllerSection,
)
from uvms_wbc.tasks import Task, task_class
from uvms_wbc.tasks.plugins import load_plugins

_CONDITION = re.compile(r"^\s*([A-Za-z_][\w]*(?:\.error)?)\s*(<=|>=|<|>)\s*([-+0-9.eE]+)\s*$")


def _rate_divides(where: str, rate: float, base: float, base_label: str) -> None:
    """Refuse a ``rate`` [Hz] that is not the ``base`` rate divided by a whole number."""
    ratio = base / rate
    if rate > base or abs(ratio - round(ratio)) > 1e-9:
        raise ParameterError(f"{where}: {rate} Hz must divide the {base_label} rate {base} Hz")


def _section(root: Section, name: str) -> dict[str, Any] | None:
    """The values of one section of :data:`SECTIONS` (its defaults when absent; ``None`` for an absent
    optional section)."""
    sec = root.section(name, required=False)
    if sec is None:
        if name in OPTIONAL_SECTIONS:
            return None
        sec = root.child({}, name)
    values = sec.read_all(SECTIONS[name])
    sec.finish()
    return values


def _parse_task(sec: Section) -> TaskSpec:
    """One ``[[tasks]]`` table: the common keys, then its type's own."""
    common = sec.read_all(TASK_KEYS)
    cls = task_class(common["type"], sec.at("type"))
    values = sec.read_all(cls.keys)
    sec.finish()
    if common["tolerance"] is not None and cls.compute_error is Task.compute_error:
        raise ParameterError(f"{sec.at('tolerance')}: a '{common['type']}' task has no error to settle (an "
                             "inequality task): a settling band is for equality tasks")
    return TaskSpec(common["name"], common["type"], common["gain"], common["max_rate"], common["weight"], values,
                    tolerance=common["tolerance"])


def _parse_condition(text: str, where: str, tasks: dict[str, TaskSpec], vision: bool) -> Condition:
    """A ``when`` condition, its signal checked against the tasks and the set-up (``vision``)."""
    m = _CONDITION.match(text)
    if m is None:
        raise ParameterError(f"{where}: cannot read {text!r}: expected '<signal> <op> <number>', e.g. "
                             "'a_n < 0.361' (op one of <, <=, >, >=)")
    signal, op, number = m.groups()
    try:
        threshold = float(number)
    except ValueError:
        raise ParameterError(f"{where}: {show(number)} is not a number") from None
    if not np.isfinite(threshold):
        raise ParameterError(f"{where}: the threshold must be finite, got {show(number)} in {show(text)}")
    if signal.endswith(".error"):
        task = signal[: -len(".error")]
        if task not in tasks:
            raise ParameterError(f"{where}: unknown signal '{signal}': no task '{task}' (tasks: "
                                 f"{', '.join(tasks)})")
        if tasks[task].cls.compute_error is Task.compute_error:
            raise ParameterError(f"{where}: '{signal}': task '{task}' ({tasks[task].type}) has no error "
                                 "(an inequality task)")
    elif signal not in SIGNALS:
        raise ParameterError(f"{where}: unknown signal '{signal}' (signals: "
                             f"{', '.join(SIGNALS)}, with <task> a task's name)")
    elif not vision:
        raise ParameterError(f"{where}: signal '{signal}' needs the vision/force set-up (a vision/force task "
                             "in [[tasks]])")
    return Condition(signal, op, threshold, text.strip())


def _parse_events(stack: Section, initial: tuple[str, ...], tasks: dict[str, TaskSpec], duration: float,
                  vision: bool) -> tuple[Event, ...]:
    """The events, checked against the stack as each leaves it (they happen in the listed order)."""
    current = list(initial)
    events, last_at = [], 0.0
    for i, sec in enumerate(stack.tables("events")):
        where = f"{stack.where}.events[{i}]"
        v = sec.read_all(EVENT_KEYS)
        sec.finish()
        action = v["action"]
        if v["at"] is None and v["when"] is None:
            raise ParameterError(f"{where}: give `at` [s] or `when` (or both)")
        if v["at"] is not None:
            if v["at"] > duration:
                raise ParameterError(f"{sec.at('at')}: {v['at']:g} s is after the run's end ({duration:g} s)")
            if v["at"] < last_at:
                raise ParameterError(f"{sec.at('at')}: {v['at']:g} s is before the event listed above it "
                                     f"({last_at:g} s): list the events in the order they happen")
            last_at = v["at"]
        when = None if v["when"] is None else _parse_condition(v["when"], sec.at("when"), tasks, vision)
        if action == "swap":
            if v["task"] is not None or v["index"] is not None:
                raise ParameterError(f"{where}: a swap names its two tasks with `tasks = [a, b]` (no task, index)")
            names = tuple(v["tasks"] or ())
            if len(names) != 2 or names[0] == names[1]:
                raise ParameterError(f"{sec.at('tasks')}: a swap needs two different tasks, got {list(names)}")
            missing = [n for n in names if n not in current]
            if missing:
                raise ParameterError(f"{sec.at('tasks')}: cannot swap {show(missing[0])}: it is not in the stack "
                                     f"{current} at this event")
            a, b = current.index(names[0]), current.index(names[1])
            current[a], current[b] = current[b], current[a]
        else:
            if v["tasks"] is not None:
                raise ParameterError(f"{where}: {action} takes one `task`, not `tasks`")
            name = v["task"]
            if name is None:
                raise ParameterError(f"{where}: missing key 'task' (the task to {action})")
            if name not in tasks:
                raise ParameterError(f"{sec.at('task')}: unknown task {show(name)} (tasks: {', '.join(tasks)})")
            if action == "add":
                if name in current:
                    raise ParameterError(f"{sec.at('task')}: '{name}' is already in the stack {current}")
                index = len(current) if v["index"] is None else v["index"]
                if index > len(current):
                    raise ParameterError(f"{sec.at('index')}: {index} is beyond the bottom of the stack {current}")
                current.insert(index, name)
                v["index"] = index
            else:
                if v["index"] is not None:
                    raise ParameterError(f"{where}: remove takes no index")
                if name not in current:
                    raise ParameterError(f"{sec.at('task')}: cannot remove '{name}': it is not in the stack "
                                         f"{current} at this event")
                if len(current) == 1:
                    raise ParameterError(f"{sec.at('task')}: cannot remove '{name}', the last task of the stack")
                current.remove(name)
            names = (name,)
        events.append(Event(action, names, v["index"], v["at"], when, v["duration"]))
    return tuple(events)


def parse_table(raw: dict, text: str, path: Path | None, overridden: tuple[str, ...] = (),
                prebuilt: tuple[Task, ...] = ()) -> Scenario:
    """A scenario from its merged TOML table; ``text`` and ``path`` are kept as its source; ``overridden``: the
    dotted keys set by ``--set`` (their errors name the override, not the file); ``prebuilt``: tasks made in
    Python, taken in place of ``[[tasks]]`` tables (:func:`prebuilt_spec`)."""
    where = file_label(path)
    root = Section(raw, where, overridden=overridden)
    top = root.read_all(k for k in ROOT_KEYS if k.name != "name")
    if "name" not in raw and path is not None and name_problem(path.stem) is not None:
        raise ParameterError(f"{where}: no `name`, and the file's stem {show(path.stem)} cannot be one: a name "
                             f"{name_problem(path.stem)}")
    name_key = next(k for k in ROOT_KEYS if k.name == "name")
    name = root.read(name_key) if "name" in raw or path is None else path.stem
    for c in top["compare"]:
        if c not in MODES:
            raise ParameterError(f"{root.at('compare')}: unknown controller {show(c)} (choose from {', '.join(MODES)})")
    if len(set(top["compare"])) != len(top["compare"]):
        raise ParameterError(f"{root.at('compare')}: a controller listed twice in {top['compare']}")
    # the plugins register their task types before any task is read
    plugins = load_plugins(top["plugins"], path.parent if path is not None else None, root.at("plugins"))
    sections = {key: _section(root, key) for key in SECTIONS if key != "stack"}

    task_secs = []
    task_tables = root.tables("tasks")
    if len(task_tables) + len(prebuilt) > MAX_TASKS:
        raise ParameterError(f"{root.at('tasks')}: {len(task_tables)} tasks, at most {MAX_TASKS} (each is a level "
                             "of the stack's QP)")
    for i, t in enumerate(task_tables):
        label = t.data.get("name")
        task_where = f"{where}.tasks[{i}]" + (f" ({show(label)})" if isinstance(label, str) else "")
        task_secs.append(Section(t.data, task_where, path=f"tasks.{label}" if isinstance(label, str) else "tasks",
                                 overridden=overridden))
    tasks: dict[str, TaskSpec] = {}
    for sec in task_secs:
        spec = _parse_task(sec)
        if spec.name in tasks:
            raise ParameterError(f"{sec.at('name')}: a second task named {show(spec.name)}")
        tasks[spec.name] = spec
    for i, task in enumerate(prebuilt):
        spec = prebuilt_spec(task, f"{where}.tasks[{len(task_secs) + i}]")
        if spec.name in tasks:
            raise ParameterError(f"{where}.tasks: a second task named {show(spec.name)}")
        tasks[spec.name] = spec

    obstacles = parse_obstacles(root)
    check_obstacle_names(tasks, obstacles, where)

    r = sections["rates"]
    rates = Rates(r["plant"], r["control"], r["stack"], r["record"], r["integrator"])
    for label in ("control", "stack", "record"):
        _rate_divides(f"{where}.rates.{label}", getattr(rates, label), rates.plant, "plant")

    p = sections["plant"]
    plant = PlantSection(p["model_error"], (float(p["disturbance"][0]), float(p["disturbance"][1])), p["snr_db"],
                         p["force_filter_hz"], p["thruster_lag"])

    m = sections["model"]
    model = ModelSection(*(None if m[k] is None else Path(m[k]) for k in ("urdf", "params", "vision")))

    st_sec = root.section("stack")
    st = st_sec.read_all(SECTIONS["stack"])
    initial_stack = tuple(st["initial"])
    if not initial_stack:
        raise ParameterError(f"{st_sec.at('initial')}: the stack needs at least one task")
    for task in initial_stack:
        if task not in tasks:
            raise ParameterError(f"{st_sec.at('initial')}: unknown task {show(task)} (tasks: {', '.join(tasks)})")
    if len(set(initial_stack)) != len(initial_stack):
        raise ParameterError(f"{st_sec.at('initial')}: a task listed twice in {list(initial_stack)}")
    vision = any(issubclass(t.cls.observation, VisionForceObservation) for t in tasks.values())
    events = _parse_events(st_sec, initial_stack, tasks, top["duration"], vision)
    st_sec.finish()
    stack = Stack(initial_stack, events, st["transition_duration"], st["activation"], st["solver_damping"],
                  st["velocity_cost"])

    ini = sections["initial"]
    if ini["joints"] is not None and ini["joints_deg"] is not None:
        raise ParameterError(f"{where}.initial: give joints [rad] or joints_deg, not both")
    joints = ini["joints"] if ini["joints"] is not None else (
        None if ini["joints_deg"] is None else np.deg2rad(ini["joints_deg"]))
    initial = Initial(ini["position"], np.deg2rad(ini["rpy_deg"]), joints, ini["features"])

    vc = sections["velocity_controller"]
    velocity = VelocityControllerSection(vc["omega"], vc["omega_joints"], vc["model_rate"])
    if velocity.model_rate is not None:
        _rate_divides(f"{where}.velocity_controller.model_rate", velocity.model_rate, rates.control, "control")

    cc = sections["contact_change"]
    change = None if cc is None else ContactChange(cc["time"], cc["x_e"], cc["stiffness"], cc["damping"])
    if change is not None and change.time > top["duration"]:       # as an event after the end is refused
        raise ParameterError(f"{where}.contact_change.time: {change.time:g} s is after the run's end "
                             f"({top['duration']:g} s)")
    sd = sections["study"]
    study = None
    if sd is not None:
        if sd["task"] not in tasks:
            raise ParameterError(f"{where}.study.task: unknown task {show(sd['task'])} (tasks: {', '.join(tasks)})")
        study = Study(sd["task"], tuple(float(x) for x in sd["gain_factors"]))
        gain = tasks[study.task].gain
        for factor in study.gain_factors:
            if gain * factor not in GAIN:
                raise ParameterError(f"{where}.study.gain_factors: {factor:g} gives {study.task} the gain "
                                     f"{gain * factor:g}, outside a task's range {GAIN}")
    root.finish()

    sc = Scenario(
        name=name, description=top["description"], duration=top["duration"], seed=top["seed"],
        controller=top["controller"], compare=tuple(top["compare"]), model=model, rates=rates, plant=plant,
        initial=initial, tasks=tuple(tasks.values()), stack=stack, velocity_controller=velocity,
        contact_change=change, study=study, source_text=text, source=path, obstacles=obstacles,
        plugins=plugins,
    )
    if sc.needs_vision and initial.features is None:
        raise ParameterError(f"{where}.initial: a vision/force task needs `features` (the features seen at t = 0, "
                             "which place the vehicle and the target)")
    if not sc.needs_vision and change is not None:
        raise ParameterError(f"{where}.contact_change: there is no wall without a vision/force task")
    sc.check_duration(sc.duration, root.at("duration"))
    return sc


def prebuilt_spec(task: Task, where: str) -> TaskSpec:
    """The spec of a task made in Python: its name (checked as a file's), class, gain, max_rate and weight."""
    if not isinstance(task, Task):
        raise ParameterError(f"{where}: expected a Task, got {type(task).__name__} {task!r}")
    problem = name_problem(task.name)
    if problem is not None:
        raise ParameterError(f"{where}: the task's name {show(task.name)} {problem}")
    return TaskSpec(task.name, task.type_name or type(task).__name__, task.gain, task.max_rate,
                    float(getattr(task, "weight", 1.0)), {}, task)


def file_label(path: Path | None) -> str:
    """How messages name a scenario file: its name (quoted if it holds control characters)."""
    if path is None:
        return "<scenario>"
    return path.name if path.name.isprintable() else show(path.name)
