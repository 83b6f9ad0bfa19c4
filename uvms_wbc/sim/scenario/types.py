"""What a scenario file becomes: one frozen dataclass per section (:class:`ModelSection`, :class:`Rates`,
:class:`PlantSection`, :class:`Initial`, :class:`Stack` with its :class:`Event` schedule,
:class:`VelocityControllerSection`, :class:`Study`), one per ``[[tasks]]`` table (:class:`TaskSpec`), the
``[[obstacles]]`` (:class:`~uvms_wbc.model.obstacles.Obstacle`), and the whole experiment (:class:`Scenario`)
with its views and copies.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc.contact import ContactChange
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.model.obstacles import Obstacle
from uvms_wbc.observation import VisionForceObservation
from uvms_wbc.sim.scenario.limits import duration_problem
from uvms_wbc.sim.scenario.schema import OPS, SIGNALS
from uvms_wbc.tasks import Task, task_class


@dataclass(frozen=True)
class ModelSection:
    """``[model]``: files (absolute, resolved against the scenario's folder); ``None`` = the default."""

    urdf: Path | None = None
    params: Path | None = None
    vision: Path | None = None


@dataclass(frozen=True)
class Rates:
    """``[rates]``: the plant's, the controllers' and the recorder's rates [Hz] and the integrator."""

    plant: float = 1000.0
    control: float = 1000.0
    stack: float = 100.0
    record: float = 100.0
    integrator: str = "semi-implicit-euler"


@dataclass(frozen=True)
class PlantSection:
    """``[plant]``: the model error, the disturbance, the force sensor's noise and filter, the thruster lag."""

    model_error: float = 0.0
    disturbance: tuple[float, float] = (0.0, 0.0)     # A [N], w [rad/s]
    snr_db: float = 10.0
    force_filter_hz: float = 0.0
    thruster_lag: float | None = None


@dataclass(frozen=True)
class Initial:
    """``[initial]``: vehicle position [m] in I (``None``: the origin, or with ``features`` the paper's
    placement) and attitude [rad] (roll, pitch, yaw), joints [rad] (``None`` = 0), and the features seen at
    t = 0 (vision set-up: they place the target, and the vehicle or the wall)."""

    position: np.ndarray | None
    rpy: np.ndarray
    joints: np.ndarray | None = None
    features: np.ndarray | None = None


@dataclass(frozen=True)
class TaskSpec:
    """One ``[[tasks]]`` table: the common keys and the type's own (``values``); or a task made in Python
    (``instance``, :meth:`~uvms_wbc.sim.simulator.Simulation.from_tasks`), which the run uses as it is.
    ``tolerance``: its settling band in its error's unit (``None``: its type's default)."""

    name: str
    type: str
    gain: float
    max_rate: float | None
    weight: float
    values: dict[str, Any] = field(default_factory=dict)
    instance: Task | None = field(default=None, compare=False, repr=False)
    tolerance: float | None = None

    @property
    def cls(self) -> type[Task]:
        """The task class registered under this spec's type (the instance's class for a task made in Python)."""
        return type(self.instance) if self.instance is not None else task_class(self.type)


@dataclass(frozen=True)
class Condition:
    """``when``: ``signal op threshold``; ``signal`` is one of :data:`SIGNALS` (``task.error`` by task)."""

    signal: str
    op: str
    threshold: float
    text: str

    def holds(self, value: float) -> bool:
        """Whether ``value`` (the signal's) satisfies ``op threshold``."""
        return bool(OPS[self.op](value, self.threshold))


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
    """``[stack]``: the stack at t = 0 (highest priority first), its events in the order they happen, and
    the solve's settings."""

    initial: tuple[str, ...]
    events: tuple[Event, ...] = ()
    transition_duration: float = 1.0
    activation: str = "cosine"
    solver_damping: float = 0.0
    velocity_cost: np.ndarray | None = None


@dataclass(frozen=True)
class VelocityControllerSection:
    """``[velocity_controller]``: its bandwidths [rad/s] and how often it evaluates its model [Hz]."""

    omega: float = 6.5
    omega_joints: float = 20.0
    model_rate: float | None = None          # [Hz] None = the control rate


@dataclass(frozen=True)
class Study:
    """``[study]``: the task whose gain a gain study multiplies, and the factors."""

    task: str
    gain_factors: tuple[float, ...]


@dataclass(frozen=True)
class Scenario:
    """One experiment, section by section (every key: :mod:`uvms_wbc.sim.scenario.schema`)."""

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
    obstacles: tuple[Obstacle, ...] = ()             # [[obstacles]], in the order given
    plugins: tuple[str, ...] = ()        # task plugins: absolute .py paths and module names (loaded when built)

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
    def tolerances(self) -> dict[str, float]:
        """The settling bands the file gives (``tolerance``), by task name, in each task's error unit; a task
        without one takes its type's default (:attr:`uvms_wbc.tasks.Task.settling_tolerance`)."""
        return {t.name: t.tolerance for t in self.tasks if t.tolerance is not None}

    @property
    def gains(self) -> dict[str, float]:
        """Each task's gain lambda [1/s] by task name."""
        return {t.name: t.gain for t in self.tasks}

    def with_gain(self, task: str, factor: float) -> Scenario:
        """A copy with one task's gain multiplied by ``factor``."""
        spec = self.task(task)
        tasks = tuple(replace(t, gain=t.gain * factor) if t is spec else t for t in self.tasks)
        return replace(self, tasks=tasks)

    def check_duration(self, duration: float, where: str = "duration") -> float:
        """``duration`` [s] as a float if it is finite, at least one recorded row long and the run's record can
        hold it at this scenario's record rate (:func:`~uvms_wbc.sim.scenario.limits.duration_problem`); else
        :class:`ParameterError` naming ``where`` (the key, ``--duration``) and the memory the record would need."""
        try:
            value = float(duration)
        except (TypeError, ValueError, OverflowError):
            raise ParameterError(f"{where}: expected a number of seconds, got {duration!r}") from None
        if not np.isfinite(value) or value <= 0.0:
            raise ParameterError(f"{where}: must be a finite number of seconds > 0, got {value:g}")
        row = 1.0 / self.rates.record
        if value < row:
            raise ParameterError(f"{where}: {value:g} s is shorter than one recorded row ({row:g} s at "
                                 f"rates.record = {self.rates.record:g} Hz): nothing would be recorded")
        problem = duration_problem(value, self.rates.record, max(len(self.used_tasks), 1), self.needs_vision)
        if problem is not None:
            raise ParameterError(f"{where}: {value:g} s: {problem}")
        return value

    def with_duration(self, duration: float) -> Scenario:
        """A copy with the simulated time ``duration`` [s] (checked as the file's: :meth:`check_duration`)."""
        return replace(self, duration=self.check_duration(duration, f"scenario {self.name!r}: duration"))
