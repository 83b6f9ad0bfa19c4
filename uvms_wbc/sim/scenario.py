"""Scenarios: the robot, the set-up, the tasks, the stack and its schedule of one experiment, read from a TOML
file with every key checked.

The paper's experiments ship inside the package (``uvms_wbc/scenarios/*.toml``); a user passes a file of their
own. Every key a scenario may hold is in the parser tables below (:data:`ROOT_KEYS`, :data:`SECTIONS`,
:data:`TASK_KEYS`, :data:`EVENT_KEYS` and each task class's ``keys``): name, kind, default and description in
one place, for the parser and for the documentation. A section not given takes its defaults; unknown keys,
wrong types and bad values raise :class:`~uvms_wbc.exceptions.ParameterError` naming the file, the table and
the key (``--set KEY`` for a value set on the command line).

The stack's schedule: ``[[stack.events]]``, each ``add``, ``remove`` or ``swap``, at a time ``at`` [s] and/or
when a signal crosses a threshold (``when = "a_n < 0.361"``; :data:`SIGNALS`). Events happen in the order they
are listed: one becomes armed when the one before it has happened, so the stack each event acts on is known
when the file is read, and checked then.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc.config_reader import Key, Section
from uvms_wbc.contact import ContactChange
from uvms_wbc.control.modes import MODES
from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.model.loader import resolve_package_path
from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.package_data import scenarios_dir
from uvms_wbc.tasks import Task, task_class

# ---------------------------------------------------------------------------------------------- parser tables
ROOT_KEYS = (
    Key("name", "string", doc="the scenario's name (run folders are named after it); default: the file's stem"),
    Key("description", "string", default="", doc="one line shown nowhere but in the file and the run file"),
    Key("duration", "number", positive=True, doc="simulated time [s]"),
    Key("seed", "integer", default=0, nonnegative=True, doc="seed of the model error and the sensor noise"),
    Key("controller", "string", default="cwbc", choices=MODES, doc="the controller `uvms-wbc run` uses"),
    Key("compare", "strings", default=("cwbc", "hwbc", "owbc"), doc="the controllers `uvms-wbc compare` runs"),
)

#: every section of a scenario but [[tasks]] and [[stack.events]], with its keys; a section not given takes
#: these defaults (those marked required must be given when the section is)
SECTIONS: dict[str, tuple[Key, ...]] = {
    "model": (
        Key("urdf", "path", default=None, doc="URDF of the vehicle and arm, relative to the scenario file or "
            "package://uvms_wbc/models/<file>, package://example-robot-data/<path> "
            "(default: the paper's UVMS, models/uvms.urdf)"),
        Key("params", "path", default=None, doc="its parameter file (hydrodynamics, thrusters, frames: what "
            "load_uvms reads), relative to the scenario file or package://... as urdf "
            "(default: models/uvms.toml with the paper's URDF, "
            "the parameter defaults with another URDF)"),
        Key("vision", "path", default=None, doc="camera, target, wall: only read when a vision/force task is "
            "used (default: models/vision.toml)"),
    ),
    "rates": (
        Key("plant", "number", default=1000.0, positive=True, doc="the plant's fixed step rate [Hz]"),
        Key("control", "number", default=1000.0, positive=True, doc="velocity controller rate [Hz]"),
        Key("stack", "number", default=100.0, positive=True, doc="task stack and whole-body solve rate [Hz]"),
        Key("record", "number", default=100.0, positive=True, doc="rows written to run.h5 [Hz]"),
        Key("integrator", "string", default="semi-implicit-euler", choices=("semi-implicit-euler", "rk4"),
            doc="the plant's integrator"),
    ),
    "plant": (
        Key("model_error", "number", default=0.0, nonnegative=True,
            doc="relative error of every parameter of the controller's model (0.1 = 10 % off)"),
        Key("disturbance", "vector", default=(0.0, 0.0), size=2,
            doc="f_d = [0, A sin(w t), A cos(w t), 0, 0, 0] on E in I: A [N], w [rad/s]"),
        Key("snr_db", "number", default=10.0, doc="force-sensor noise [dB] (only with the vision/force set-up)"),
        Key("force_filter_hz", "number", default=0.0, nonnegative=True,
            doc="first-order low-pass on the measured force [Hz]; 0 = none"),
        Key("thruster_lag", "number", default=None, nonnegative=True,
            doc="[s] overrides the model's thruster time constant"),
    ),
    "initial": (
        Key("position", "vector", default=(0.0, 0.0, 0.0), size=3, doc="vehicle B in I [m]"),
        Key("rpy_deg", "vector", default=(0.0, 0.0, 0.0), size=3, doc="vehicle roll, pitch, yaw [deg] (ZYX)"),
        Key("joints", "vector", default=None, doc="joint angles [rad] (default: zeros)"),
        Key("joints_deg", "vector", default=None, doc="the same in degrees (give one of the two)"),
        Key("features", "vector", default=None, size=3, doc="the paper's start: the features (x_n, y_n, a_n) "
            "seen at t = 0 place the vehicle and the target (vision set-up only; position is then ignored)"),
    ),
    "stack": (
        Key("initial", "strings", doc="the stack at t = 0, task names, highest priority first"),
        Key("transition_duration", "number", default=1.0, nonnegative=True,
            doc="[s] an event's CWBC transition time when it gives none"),
        Key("activation", "string", default="cosine", doc="alpha(t) profile of CWBC transitions"),
        Key("solver_damping", "number", default=0.0, nonnegative=True, doc="damping of the cascade's solves"),
        Key("velocity_cost", "vector", default=None,
            doc="(nv,) cost of each zeta component in the final minimum-norm choice"),
    ),
    "velocity_controller": (
        Key("omega", "number", default=6.5, positive=True,
            doc="[rad/s] vehicle axes: K_p = 2 omega, K_i = omega^2 (the paper's scenarios' value)"),
        Key("omega_joints", "number", default=20.0, positive=True, doc="[rad/s] joints"),
        Key("model_rate", "number", default=None, positive=True,
            doc="[Hz] how often the controller evaluates its model (default: the control rate)"),
    ),
    "contact_change": (
        Key("time", "number", nonnegative=True, doc="[s] when the wall changes (vision set-up only)"),
        Key("x_e", "number", doc="[m] the wall's new offset along its normal"),
        Key("stiffness", "number", positive=True, doc="[N/m] its new stiffness"),
        Key("damping", "number", nonnegative=True, doc="[N s/m] its new damping"),
    ),
    "study": (
        Key("task", "string", default="L_f", doc="the task whose gain a gain study multiplies"),
        Key("gain_factors", "vector", doc="one run per factor (`uvms-wbc compare`)"),
    ),
}
#: sections that are absent unless given (no defaults apply)
OPTIONAL_SECTIONS = ("contact_change", "study")

#: the keys every [[tasks]] table has, beside its type's own (``uvms_wbc.tasks.TASK_TYPES[type].keys``)
TASK_KEYS = (
    Key("name", "string", doc="the task's name in the stack, the events and the run file"),
    Key("type", "string", doc="its type (uvms_wbc.tasks.TASK_TYPES)"),
    Key("gain", "number", default=1.0, nonnegative=True, doc="lambda [1/s]"),
    Key("max_rate", "number", default=None, positive=True, doc="cap on the norm of lambda e (the task's unit / s)"),
    Key("weight", "number", default=1.0, positive=True, doc="its weight under OWBC"),
)

ACTIONS = ("add", "remove", "swap")
EVENT_KEYS = (
    Key("at", "number", default=None, nonnegative=True, doc="[s] the event's time (with `when`: not before)"),
    Key("when", "string", default=None, doc="a condition `signal op number`, op one of <, <=, >, >= (signals below)"),
    Key("action", "string", choices=ACTIONS, doc="what happens to the stack"),
    Key("task", "string", default=None, doc="add, remove: the task"),
    Key("tasks", "strings", default=None, doc="swap: the two tasks"),
    Key("index", "integer", default=None, nonnegative=True, doc="add: its priority after the insertion (0 = top; "
        "default: the bottom)"),
    Key("duration", "number", default=None, nonnegative=True,
        doc="[s] CWBC transition time (default: [stack] transition_duration; HWBC switches at once)"),
)

#: the signals a `when` condition may read: name -> (description, needs the vision/force set-up)
SIGNALS: dict[str, tuple[str, bool]] = {
    "a_n": ("the normal image moment, the camera's distance to the wall [m]", True),
    "x_n": ("the tangential image moment x_n [m]", True),
    "y_n": ("the tangential image moment y_n [m]", True),
    "force": ("the measured (filtered) normal contact force [N]", True),
    "<task>.error": ("the norm of a task's error e = x* - x (any equality task of [[tasks]], in the stack or "
                     "not; its unit)", False),
}
_OPS = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}
_CONDITION = re.compile(r"^\s*([A-Za-z_][\w]*(?:\.error)?)\s*(<=|>=|<|>)\s*([-+0-9.eE]+)\s*$")


# ---------------------------------------------------------------------------------------------- sections
@dataclass(frozen=True)
class ModelSection:
    """``[model]``: files (absolute, resolved against the scenario's folder); ``None`` = the default."""

    urdf: Path | None = None
    params: Path | None = None
    vision: Path | None = None


@dataclass(frozen=True)
class Rates:
    plant: float = 1000.0
    control: float = 1000.0
    stack: float = 100.0
    record: float = 100.0
    integrator: str = "semi-implicit-euler"


@dataclass(frozen=True)
class PlantSection:
    model_error: float = 0.0
    disturbance: tuple[float, float] = (0.0, 0.0)     # A [N], w [rad/s]
    snr_db: float = 10.0
    force_filter_hz: float = 0.0
    thruster_lag: float | None = None


@dataclass(frozen=True)
class Initial:
    """``[initial]``: vehicle position [m] and attitude [rad] (roll, pitch, yaw), joints [rad] (``None`` = 0),
    or the paper's start from ``features`` (vision set-up)."""

    position: np.ndarray
    rpy: np.ndarray
    joints: np.ndarray | None = None
    features: np.ndarray | None = None


@dataclass(frozen=True)
class TaskSpec:
    """One ``[[tasks]]`` table: the common keys and the type's own (``values``)."""

    name: str
    type: str
    gain: float
    max_rate: float | None
    weight: float
    values: dict[str, Any] = field(default_factory=dict)

    @property
    def cls(self) -> type[Task]:
        """The task class registered under this spec's type."""
        return task_class(self.type)


@dataclass(frozen=True)
class Condition:
    """``when``: ``signal op threshold``; ``signal`` is one of :data:`SIGNALS` (``task.error`` by task)."""

    signal: str
    op: str
    threshold: float
    text: str

    def holds(self, value: float) -> bool:
        """Whether ``value`` (the signal's) satisfies ``op threshold``."""
        return bool(_OPS[self.op](value, self.threshold))


@dataclass(frozen=True)
class Event:
    """One ``[[stack.events]]`` table. ``tasks``: the task (add, remove) or the two (swap)."""

    action: str
    tasks: tuple[str, ...]
    index: int | None
    at: float | None
    when: Condition | None
    duration: float | None

    @property
    def label(self) -> str:
        """A short label of the event for figures, e.g. ``insert L_f``."""
        verb = {"add": "insert", "remove": "remove", "swap": "swap"}[self.action]
        return f"{verb} {' / '.join(self.tasks)}"


@dataclass(frozen=True)
class Stack:
    initial: tuple[str, ...]
    events: tuple[Event, ...] = ()
    transition_duration: float = 1.0
    activation: str = "cosine"
    solver_damping: float = 0.0
    velocity_cost: np.ndarray | None = None


@dataclass(frozen=True)
class VelocityControllerSection:
    omega: float = 6.5
    omega_joints: float = 20.0
    model_rate: float | None = None          # [Hz] None = the control rate


@dataclass(frozen=True)
class Study:
    task: str
    gain_factors: tuple[float, ...]


@dataclass(frozen=True)
class Scenario:
    """One experiment, section by section (see the parser tables of this module for every key)."""

    name: str
    description: str
    duration: float                      # [s]
    seed: int
    controller: str                      # default controller
    compare: tuple[str, ...]             # controllers `uvms-wbc compare` runs
    model: ModelSection
    rates: Rates
    plant: PlantSection
    initial: Initial
    tasks: tuple[TaskSpec, ...]
    stack: Stack
    velocity_controller: VelocityControllerSection
    contact_change: ContactChange | None = None
    study: Study | None = None
    source_text: str = ""
    source: Path | None = None
    overrides: tuple[tuple[str, object], ...] = ()   # (dotted key, value) applied on top of the file's text

    # ------------------------------------------------------------------ views
    def task(self, name: str) -> TaskSpec:
        """The task spec named ``name``; an unknown name raises, listing the tasks."""
        for spec in self.tasks:
            if spec.name == name:
                return spec
        raise ParameterError(f"scenario {self.name!r}: no task '{name}' (tasks: "
                             f"{', '.join(t.name for t in self.tasks)})")

    @property
    def used_tasks(self) -> tuple[TaskSpec, ...]:
        """The tasks the stack uses (initially or through an event), in the order of ``[[tasks]]``."""
        used = set(self.stack.initial) | {name for ev in self.stack.events for name in ev.tasks}
        return tuple(t for t in self.tasks if t.name in used)

    @property
    def needs_vision(self) -> bool:
        """True when a used task reads the paper's vision/force observation (camera, target, wall, sensor)."""
        return any(issubclass(t.cls.observation, VisionForceObservation) for t in self.used_tasks) or any(
            ev.when is not None and SIGNALS.get(ev.when.signal, ("", False))[1] for ev in self.stack.events)

    def tasks_of_type(self, type_name: str) -> tuple[TaskSpec, ...]:
        """The used tasks (in the stack or an event) of type ``type_name``."""
        return tuple(t for t in self.used_tasks if t.type == type_name)

    @property
    def weights(self) -> dict[str, float]:
        """Each task's OWBC weight by task name."""
        return {t.name: t.weight for t in self.tasks}

    @property
    def gains(self) -> dict[str, float]:
        """Each task's gain lambda [1/s] by task name."""
        return {t.name: t.gain for t in self.tasks}

    def with_gain(self, task: str, factor: float) -> Scenario:
        """A copy with one task's gain multiplied by ``factor``."""
        spec = self.task(task)
        tasks = tuple(replace(t, gain=t.gain * factor) if t is spec else t for t in self.tasks)
        return replace(self, tasks=tasks)

    def with_duration(self, duration: float) -> Scenario:
        """A copy with the simulated time ``duration`` [s]."""
        return replace(self, duration=float(duration))


# ---------------------------------------------------------------------------------------------- files
def builtin_scenarios() -> dict[str, Path]:
    """The shipped scenarios by name."""
    return {p.stem: p for p in sorted(scenarios_dir().glob("*.toml"))}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A shipped scenario by name (``fixed-contact``, ``moving-contact``, ``gain-study``, ``transition``, ...) or
    a TOML file by path."""
    shipped = builtin_scenarios()
    if str(name_or_path) in shipped:
        path = shipped[str(name_or_path)]
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ModelFileError(f"no scenario '{name_or_path}': not a file, and not one of "
                                 f"{', '.join(sorted(shipped))}")
    return parse_scenario(path.read_text(), path)


def _merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``: tables merged key by key; ``[[tasks]]`` merged by task name (a child's table
    with a parent's name changes that task's keys, a new name adds a task); anything else replaced (so a child's
    ``[[stack.events]]`` replaces the parent's list)."""
    out = dict(base)
    for key, value in over.items():
        old = out.get(key)
        if key == "tasks" and isinstance(value, list) and isinstance(old, list):
            merged = [dict(t) for t in old]
            names = [t.get("name") for t in merged]
            for t in value:
                if isinstance(t, dict) and t.get("name") in names:
                    i = names.index(t["name"])
                    merged[i] = {**merged[i], **t}
                else:
                    merged.append(t)
            out[key] = merged
        else:
            out[key] = _merge(old, value) if isinstance(value, dict) and isinstance(old, dict) else value
    return out


def _raw_scenario(text: str, path: Path | None, seen: tuple[str, ...] = ()) -> dict:
    """The TOML table of a scenario, with ``extends = "<name or file>"`` resolved (tables merged). A file that
    extends another without a ``name`` of its own is named after its file (never after its parent). Relative
    ``[model]`` paths are resolved against the folder of the file that gives them."""
    where = path.name if path else "<scenario>"
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{where}: malformed TOML: {exc}") from exc
    model = raw.get("model")
    if isinstance(model, dict) and path is not None:
        for key in ("urdf", "params", "vision"):
            if isinstance(model.get(key), str):
                shipped = resolve_package_path(model[key])
                model[key] = str(shipped if shipped is not None else (path.parent / model[key]).resolve())
    base_name = raw.pop("extends", None)
    if base_name is None:
        return raw
    if not isinstance(base_name, str):
        raise ParameterError(f"{where}.extends: expected a scenario name or file, got {base_name!r}")
    if base_name in seen:
        raise ParameterError(f"{where}.extends: a cycle through '{base_name}'")
    shipped = builtin_scenarios()
    base_path = shipped.get(base_name) or ((path.parent if path else Path.cwd()) / base_name)
    if not base_path.is_file():
        close = difflib.get_close_matches(base_name, sorted(shipped), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ModelFileError(f"{where}.extends: no scenario '{base_name}'{hint}: not a file next to it, and not "
                             f"one of the shipped {', '.join(sorted(shipped))}")
    if "name" not in raw:
        raw["name"] = path.stem if path is not None else f"{base_name}-variant"
    return _merge(_raw_scenario(base_path.read_text(), base_path, (*seen, base_name)), raw)


def parse_scenario(text: str, path: Path | None = None) -> Scenario:
    """A scenario from its TOML text (``path`` names it in errors, resolves ``extends`` and ``[model]``)."""
    return _parse_raw(_raw_scenario(text, path), text, path)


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
    return TaskSpec(common["name"], common["type"], common["gain"], common["max_rate"], common["weight"], values)


def _parse_condition(text: str, where: str, tasks: dict[str, TaskSpec], vision: bool) -> Condition:
    m = _CONDITION.match(text)
    if m is None:
        raise ParameterError(f"{where}: cannot read {text!r}: expected '<signal> <op> <number>', e.g. "
                             "'a_n < 0.361' (op one of <, <=, >, >=)")
    signal, op, number = m.groups()
    try:
        threshold = float(number)
    except ValueError:
        raise ParameterError(f"{where}: {number!r} is not a number") from None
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
                raise ParameterError(f"{sec.at('tasks')}: cannot swap '{missing[0]}': it is not in the stack "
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
                raise ParameterError(f"{sec.at('task')}: unknown task '{name}' (tasks: {', '.join(tasks)})")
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


def _parse_raw(raw: dict, text: str, path: Path | None, overridden: tuple[str, ...] = ()) -> Scenario:
    """A scenario from its merged TOML table; ``text`` and ``path`` are kept as its source; ``overridden``: the
    dotted keys set by ``--set`` (their errors name the override, not the file)."""
    where = path.name if path else "<scenario>"
    root = Section(raw, where, overridden=overridden)
    top = root.read_all(k for k in ROOT_KEYS if k.name != "name")
    name = root.string("name", default=path.stem if path is not None else None)
    for c in top["compare"]:
        if c not in MODES:
            raise ParameterError(f"{root.at('compare')}: unknown controller '{c}' (choose from {', '.join(MODES)})")
    sections = {key: _section(root, key) for key in SECTIONS if key != "stack"}

    task_secs = []
    for i, t in enumerate(root.tables("tasks")):
        label = t.data.get("name")
        task_where = f"{where}.tasks[{i}]" + (f" ('{label}')" if isinstance(label, str) else "")
        task_secs.append(Section(t.data, task_where, path=f"tasks.{label}" if isinstance(label, str) else "tasks",
                                 overridden=overridden))
    tasks: dict[str, TaskSpec] = {}
    for sec in task_secs:
        spec = _parse_task(sec)
        if spec.name in tasks:
            raise ParameterError(f"{sec.at('name')}: a second task named '{spec.name}'")
        tasks[spec.name] = spec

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
            raise ParameterError(f"{st_sec.at('initial')}: unknown task '{task}' (tasks: {', '.join(tasks)})")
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
    sd = sections["study"]
    study = None
    if sd is not None:
        if sd["task"] not in tasks:
            raise ParameterError(f"{where}.study.task: unknown task '{sd['task']}' (tasks: {', '.join(tasks)})")
        study = Study(sd["task"], tuple(float(x) for x in sd["gain_factors"]))
    root.finish()

    sc = Scenario(
        name=name, description=top["description"], duration=top["duration"], seed=top["seed"],
        controller=top["controller"], compare=tuple(top["compare"]), model=model, rates=rates, plant=plant,
        initial=initial, tasks=tuple(tasks.values()), stack=stack, velocity_controller=velocity,
        contact_change=change, study=study, source_text=text, source=path,
    )
    if sc.needs_vision and initial.features is None:
        raise ParameterError(f"{where}.initial: a vision/force task needs `features` (the features seen at t = 0, "
                             "which place the vehicle and the target)")
    if not sc.needs_vision and change is not None:
        raise ParameterError(f"{where}.contact_change: there is no wall without a vision/force task")
    return sc


def parse_value(text: str) -> object:
    """A value given on the command line, read as TOML reads one (a number, ``true``/``false``, a quoted string,
    an array); anything else is taken as a bare string (``tool`` = ``"tool"``)."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def parse_assignment(text: str) -> tuple[str, list]:
    """``"plant.force_filter_hz=0.4,5"`` -> ``("plant.force_filter_hz", [0.4, 5.0])``: a dotted key of the
    scenario file and one or more comma-separated values (commas inside ``[...]`` or quotes do not split)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise ParameterError(f"--set {text!r}: expected KEY=VALUE[,VALUE...] with a dotted key of the scenario "
                             "file, e.g. plant.force_filter_hz=0.4")
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(values):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(values[start:i])
            start = i + 1
    parts.append(values[start:])
    if depth != 0 or quote or any(not v.strip() for v in parts):
        raise ParameterError(f"--set {text!r}: unbalanced brackets or quotes, or an empty value")
    return key, [parse_value(v.strip()) for v in parts]


def _apply_override(raw: dict, key: str, value: object) -> None:
    """Set the dotted ``key`` in the raw table; ``tasks.<name>.<key>`` addresses a [[tasks]] table by name and
    ``stack.events.<i>.<key>`` an event by its index."""
    *tables, leaf = key.split(".")
    table: Any = raw
    for i, part in enumerate(tables):
        if isinstance(table, list):
            if part.isdigit() and int(part) < len(table):
                table = table[int(part)]
                continue
            named = [t for t in table if isinstance(t, dict) and t.get("name") == part]
            if not named:
                names = [t.get("name") for t in table if isinstance(t, dict)]
                raise ParameterError(f"--set {key}: no entry '{part}' in {'.'.join(tables[:i])} "
                                     f"({', '.join(str(n) for n in names)})")
            table = named[0]
            continue
        nxt = table.setdefault(part, {})
        if not isinstance(nxt, dict | list):
            raise ParameterError(f"--set {key}: '{part}' is a value in the scenario, not a table")
        table = nxt
    if isinstance(table, list):
        raise ParameterError(f"--set {key}: '{tables[-1]}' is a list of tables; name one entry "
                             f"({tables[-1]}.<name>.{leaf})")
    table[leaf] = value


def with_overrides(scenario: Scenario, overrides: dict[str, object]) -> Scenario:
    """The scenario re-read from its TOML text with ``overrides`` (dotted key -> value, e.g.
    ``{"plant.force_filter_hz": 5.0, "tasks.L_f.row": "a_n"}``) set on top, through the same checks as a file's
    keys: a misspelled key or a bad value raises :class:`ParameterError` naming the override (``--set KEY``).
    Changes made to the object in code (not in its text) are not kept."""
    if not overrides:
        return scenario
    if not scenario.source_text:
        raise ParameterError(f"scenario {scenario.name!r} has no source text to apply overrides to")
    raw = _raw_scenario(scenario.source_text, scenario.source)
    for key, value in overrides.items():
        _apply_override(raw, key, value)
    keys = tuple(scenario.overrides) + tuple(overrides.items())
    parsed = _parse_raw(raw, scenario.source_text, scenario.source, overridden=tuple(k for k, _ in keys))
    return replace(parsed, model=_keep_model(parsed.model, scenario.model), overrides=keys)


def _keep_model(parsed: ModelSection, given: ModelSection) -> ModelSection:
    """A model chosen with :func:`with_model` survives a re-read from the text."""
    return given if given != ModelSection() and parsed == ModelSection() else parsed


def with_model(scenario: Scenario, urdf: str | Path | None = None, params: str | Path | None = None,
               vision: str | Path | None = None) -> Scenario:
    """The scenario on another robot: ``urdf``/``params``/``vision`` replace those of ``[model]`` (the
    command line's ``--urdf/--params``; paths relative to the working folder). A URDF given without params
    drops the scenario's params (they belong to its robot)."""
    m = scenario.model
    if urdf is not None:
        m = replace(m, urdf=Path(urdf).resolve(), params=None)
    if params is not None:
        m = replace(m, params=Path(params).resolve())
    if vision is not None:
        m = replace(m, vision=Path(vision).resolve())
    for label, p in (("--urdf", m.urdf), ("--params", m.params), ("--vision", m.vision)):
        if p is not None and not p.is_file():
            raise ModelFileError(f"{label}: no file {p}")
    return replace(scenario, model=m)
