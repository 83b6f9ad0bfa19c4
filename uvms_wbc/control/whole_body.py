"""Whole-body controllers: the task stack, solved as OWBC (weights), HWBC (strict, direct switching) or
CWBC (strict, continuous transitions), turns an observation into the reference velocity zeta*.

The controller owns the tasks and the order of the stack; the transition scheduler
(:class:`~uvms_wbc.solvers.TransitionStack`) owns alpha(t); the simulator owns time and passes it in.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from uvms_wbc.control.modes import Mode
from uvms_wbc.control.modes import mode as as_mode
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.solvers import Level
from uvms_wbc.solvers.stack_solvers import make_stack_solver
from uvms_wbc.tasks import Task
from uvms_wbc.tasks.compiled_levels import LevelKernels
from uvms_wbc.validation import as_count, as_scalar

if TYPE_CHECKING:
    from uvms_wbc.model import UVMS

__all__ = ["ACTUATION", "WholeBodyController", "WholeBodyOutput"]

#: name of the top-priority level that keeps the vehicle's velocity off the directions its thrusters cannot push
ACTUATION = "actuation"
#: OWBC has no strict levels: the actuation rows enter with this many times the largest task weight (our choice:
#: three decades above the top task, as the paper's weights space their levels by one or more)
ACTUATION_WEIGHT_FACTOR = 1e3


@dataclass(frozen=True)
class WholeBodyOutput:
    """zeta* (nv,) with the solve's diagnostics, the active stack (highest first) and alpha (NaN if none);
    ``levels``: every task's level at this step, by name (a task's level is built when first read).

    ``blending``: the levels this step blended (CWBC's running transition: the level being inserted or
    removed, the two of a swap; never under HWBC or OWBC, and not on a transition's last step, which is the
    new stack's answer). ``blend_stack``: the stack that places them, highest first: the stack an inserted
    level goes to, the one a removed or swapped level comes from (``()``: the same as ``active``)."""

    zeta: np.ndarray
    diagnostics: object
    active: tuple[str, ...]
    alpha: float
    phase: str
    levels: Mapping[str, Level]
    blending: tuple[str, ...] = ()
    blend_stack: tuple[str, ...] = ()


class StepLevels(Mapping[str, Level]):
    """The levels of one step by name, each built on first use by ``make(name)`` and kept: a solve reads only
    the levels of its stack (and of a task it is inserting), so a task outside the stack costs nothing."""

    def __init__(self, names: Sequence[str], make: Callable[[str], Level], built: dict[str, Level] | None = None):
        self._names = tuple(names)
        self._make = make
        #: the levels built so far (``built``: some already made, by name, among ``names``; the mapping is kept)
        self._built: dict[str, Level] = built if built is not None else {}

    def __getitem__(self, name: str) -> Level:
        level = self.get(name)
        if level is None:
            raise KeyError(name)
        return level

    def get(self, name: str, default: Level | None = None) -> Level | None:
        level = self._built.get(name)
        if level is None:
            if name not in self._names:
                return default
            level = self._built[name] = self._make(name)
        return level

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


class WholeBodyController:
    """``tasks``: every task the run may use, by name; ``stack``: the initial order (highest first).

    For a robot, :meth:`for_robot` fills ``n``, ``bounds`` and ``actuation`` from it (given by hand, a missing
    ``actuation`` leaves an under-actuated vehicle without its actuation level).

    ``mode``: ``"owbc"`` (one weighted QP, ``weights`` by task name), ``"hwbc"`` (strict cascade, stack
    changes take effect at once) or ``"cwbc"`` (strict cascade, changes blended over ``transition_duration``
    seconds with the ``activation`` profile). ``bounds``: hard limits ``(lower, upper)`` on zeta.

    ``actuation`` (6, 6 - r), optional: an orthonormal basis ``U`` of the body wrenches the thrusters cannot
    produce (:attr:`uvms_wbc.model.ThrusterSet.unactuated_basis`). When it has columns, the stack gets a
    permanent top level ``U^T zeta[:6] = 0`` named ``"actuation"``: no level may ask the vehicle for motion
    along an axis its thrusters cannot drive (that motion is left to the restoring forces). Task indices in
    :meth:`add` count below it. A fully actuated vehicle (``U`` of shape (6, 0)) gets no such level.

    ``velocity_cost`` (n,), optional: what a unit of each component of zeta costs in the solution's final
    minimum-norm choice, ``min sum_i c_i zeta_i^2`` over what the levels leave free. The levels are solved in
    the scaled variables ``zeta = S z``, ``S = diag(c^-1/2)``: a change of variables, so every level's optimum
    (the hierarchy) is unchanged; only the use of the redundancy is.
    """

    def __init__(self, tasks: Mapping[str, Task] | Sequence[Task], stack: Sequence[str], mode: str | Mode, n: int,
                 bounds: tuple[np.ndarray, np.ndarray] | None = None, weights: Mapping[str, float] | None = None,
                 transition_duration: float = 1.0, activation: str = "cosine",
                 velocity_cost: np.ndarray | None = None, actuation: np.ndarray | None = None, **solver_options):
        mode = as_mode(mode)
        self.tasks: dict[str, Task] = dict(tasks) if isinstance(tasks, Mapping) else {t.name: t for t in tasks}
        if ACTUATION in self.tasks:
            raise ParameterError(f"'{ACTUATION}' is the name of the controller's own top level; rename the task")
        unknown = [name for name in stack if name not in self.tasks]
        if unknown:
            raise ParameterError(f"stack names unknown task(s) {unknown} (tasks: {sorted(self.tasks)})")
        self.mode, self.n = mode, n
        self._actuation = None
        if actuation is not None and np.asarray(actuation).shape[1] > 0:
            U = np.asarray(actuation, float)
            if U.shape[0] != 6:
                raise ParameterError(f"actuation basis must be (6, k), got {U.shape}")
            J = np.zeros((U.shape[1], n))
            J[:, :6] = U.T
            self._actuation = Level.equality(J, np.zeros(U.shape[1]), ACTUATION)
        top = [ACTUATION] if self._actuation is not None else []
        self._level_names = (*self.tasks, *top)
        if velocity_cost is not None:
            cost = np.asarray(velocity_cost, float)
            if cost.shape != (n,) or np.any(~(cost > 0)):
                raise ParameterError(f"velocity_cost must be {n} positive numbers, got {velocity_cost!r}")
            self._scale = 1.0 / np.sqrt(cost)
        else:
            self._scale = None
        if bounds is not None and self._scale is not None:
            bounds = (np.asarray(bounds[0]) / self._scale, np.asarray(bounds[1]) / self._scale)
        self.bounds = bounds
        self.transition_duration = float(transition_duration)
        self._top = len(top)
        self.weights = None
        if mode is Mode.OWBC:
            weights = dict(weights or {})
            missing = [name for name in self.tasks if name not in weights]
            if missing:
                raise ParameterError(f"OWBC needs a weight for every task; missing {missing}")
            if self._actuation is not None:
                weights[ACTUATION] = ACTUATION_WEIGHT_FACTOR * max(weights.values(), default=1.0)
            self.weights = weights
        # the shipped tasks' levels, built in one compiled call per step (the others in Python, on first read)
        self._kernels = LevelKernels(self.tasks)
        # the mode names the stack solver (weighted, direct, continuous): one protocol, no flags here
        self._stack = make_stack_solver(mode.value, [*top, *stack], n, bounds, weights=self.weights,
                                        activation=activation, **solver_options)

    @classmethod
    def for_robot(cls, robot: UVMS, tasks: Mapping[str, Task] | Sequence[Task], stack: Sequence[str | Task],
                  mode: str | Mode = "hwbc", weights: Mapping[str, float] | None = None,
                  **options) -> WholeBodyController:
        """The controller of ``robot``'s stack: ``n = robot.nv``, the hard bounds on zeta its velocity bounds,
        and the actuation level from its thrusters (none without thrusters or when they span all six axes).

        ``stack`` names the initial stack (task names or the tasks themselves, highest first); ``weights`` (OWBC)
        default to each task's own ``weight``. ``options``: ``transition_duration``, ``activation``,
        ``velocity_cost``, the solver's (e.g. ``damping``)."""
        for key in ("n", "bounds", "actuation"):
            if key in options:
                raise ParameterError(f"for_robot takes {key} from the robot; use WholeBodyController(...) to "
                                     "give it")
        listed = list(tasks.values()) if isinstance(tasks, Mapping) else list(tasks)
        named = dict(tasks) if isinstance(tasks, Mapping) else {t.name: t for t in listed}
        if weights is None:
            weights = {name: float(getattr(task, "weight", 1.0)) for name, task in named.items()}
        b, thrusters = robot.bounds, robot.thrusters
        return cls(named, [_task_name(s) for s in stack], mode, n=robot.nv,
                   bounds=(b.velocity_lower, b.velocity_upper), weights=weights,
                   actuation=thrusters.unactuated_basis if thrusters is not None else None, **options)

    @property
    def active(self) -> tuple[str, ...]:
        """The stack, highest first (with the actuation level on top when there is one)."""
        return self._stack.active_names

    @property
    def has_actuation_level(self) -> bool:
        """Whether the stack has the top level that keeps zeta off the unactuated wrench directions."""
        return self._actuation is not None

    def _duration(self, duration: float | None) -> float:
        if duration is None:
            return self.transition_duration
        return as_scalar(duration, "WholeBodyController: duration [s]", low=0.0)

    def _known(self, name: str) -> None:
        if name not in self.tasks:
            raise ParameterError(f"unknown task '{name}' (tasks: {', '.join(sorted(self.tasks))})")

    def add(self, task: str | Task, index: int | None = None, duration: float | None = None,
            t: float | None = None) -> None:
        """Insert ``task`` (a task of the controller, or its name) at priority ``index`` (0 = top, below the
        actuation level; default: the bottom of the stack) over ``duration`` [s] (default:
        ``transition_duration``; HWBC switches at once), from time ``t`` [s] (default: the next step)."""
        name = _task_name(task)
        self._known(name)
        if not isinstance(task, str) and self.tasks[name] is not task:
            raise ParameterError(f"add: another task object is named '{name}' in this controller")
        if index is None:
            index = len(self._stack.final_names) - self._top       # after the requests queued so far
        index = as_count(index, "WholeBodyController.add: index")
        self._stack.add(name, self._top + index, self._duration(duration), t=t)

    def remove(self, task: str | Task, duration: float | None = None, t: float | None = None) -> None:
        """Remove ``task`` (or the task of that name) over ``duration`` [s] from time ``t`` [s] (default: the next
        step)."""
        name = _task_name(task)
        self._known(name)
        self._stack.remove(name, self._duration(duration), t=t)

    def swap(self, task_a: str | Task, task_b: str | Task, duration: float | None = None,
             t: float | None = None) -> None:
        """Exchange the priorities of two tasks (or tasks by name) over ``duration`` [s] from time ``t`` [s]
        (default: the next step; OWBC: the order is only a list, weights decide)."""
        name_a, name_b = _task_name(task_a), _task_name(task_b)
        self._known(name_a)
        self._known(name_b)
        self._stack.swap(name_a, name_b, self._duration(duration), t=t)

    def step(self, t: float, obs: KinematicObservation) -> WholeBodyOutput:
        """zeta* at time ``t`` [s] for the observation ``obs``."""
        built = self._kernels.levels(obs, t, self.n) if self._kernels else None
        levels = StepLevels(self._level_names, lambda name: self._level(name, obs, t), built)
        solved = levels if self._scale is None else StepLevels(self._level_names, lambda name: Level(
            levels[name].J * self._scale, levels[name].lower, levels[name].upper, name))
        result = self._stack.step(t, solved)
        d = result.diagnostics
        alpha = d.alpha if d.alpha is not None else float("nan")
        stack = self._stack
        blending = stack.blending
        return WholeBodyOutput(self._unscale(result.zeta), d, tuple(stack.active_names), alpha, d.phase, levels,
                               blending, stack.blend_stack if blending else ())

    def _level(self, name: str, obs: KinematicObservation, t: float) -> Level:
        return self._actuation if name == ACTUATION else self.tasks[name].level(obs, t)

    def _unscale(self, z: np.ndarray) -> np.ndarray:
        return z if self._scale is None else z * self._scale


def _task_name(task: str | Task) -> str:
    """A task's name: the string itself, or a :class:`Task`'s ``name``."""
    if isinstance(task, str):
        return task
    if isinstance(task, Task):
        return task.name
    raise ParameterError(f"expected a task or a task's name, got {type(task).__name__} {task!r}")
