"""The task abstraction: from an observation and the time to a solver :class:`~uvms_wbc.solvers.Level`
``lower <= J zeta <= upper``.

An equality task fills two methods, :meth:`Task.compute_error` (``e = x* - x``) and
:meth:`Task.compute_jacobian` (``J`` with ``x_dot = J zeta``), and gets the paper's reference law
``x_dot* = lambda e`` (+ the reference's rate as feed-forward when one is given) as the level
``J zeta = x_dot*``. An inequality task overrides :meth:`Task.bounds`.

A task reads the smallest observation it needs, named by its class attribute ``observation``
(:class:`~uvms_wbc.observation.KinematicObservation` unless it needs the camera or the force:
:class:`~uvms_wbc.observation.VisionForceObservation`). A task that a scenario file may name is registered
under a type name (:func:`uvms_wbc.tasks.register_task`); its keys in the file are its class attribute
``keys`` (a parser table of :class:`~uvms_wbc.config_reader.Key`) and :meth:`Task.build` makes it from them.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from uvms_wbc.config_reader import Key
from uvms_wbc.exceptions import ParameterError
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.small_arrays import norm
from uvms_wbc.solvers import Level
from uvms_wbc.validation import as_vector

if TYPE_CHECKING:
    from uvms_wbc.model import UVMS

ReferenceLike = ArrayLike | Callable[[float], ArrayLike]


class Reference:
    """A reference that is a constant or a function of time [s], with an optional rate function for
    feed-forward. ``size`` is checked at every evaluation; a function's last value is kept (read-only) and
    returned again for the same ``t``."""

    def __init__(self, value: ReferenceLike, size: int, name: str,
                 rate: Callable[[float], ArrayLike] | None = None):
        self.size, self.name = size, name
        self._value, self._rate = value, rate
        self._last: tuple[float, np.ndarray] | None = None
        self._zeros = np.zeros(size)
        self._zeros.setflags(write=False)
        if not callable(value):
            self._const = as_vector(np.atleast_1d(value), size, name)
        if rate is not None and not callable(rate):
            raise ParameterError(f"{name}: the rate must be a function of time")

    def __call__(self, t: float) -> np.ndarray:
        if not callable(self._value):
            return self._const
        last = self._last
        if last is not None and last[0] == t:
            return last[1]
        value = self._value(t)
        if not _finite_vector(value, self.size):
            value = as_vector(np.atleast_1d(value), self.size, f"{self.name}({t:g})")
        value = np.array(value, dtype=float)       # our own copy, so that the kept value cannot change
        value.setflags(write=False)
        self._last = (t, value)
        return value

    def rate(self, t: float) -> np.ndarray:
        """d/dt of the reference (zeros, read-only, if no rate was given)."""
        if self._rate is None:
            return self._zeros
        return as_vector(np.atleast_1d(self._rate(t)), self.size, f"d/dt {self.name}({t:g})")


@dataclass
class TaskContext:
    """What :meth:`Task.build` may use besides a task's own keys: the robot, the paper's scene (camera,
    target, wall), made on first use only (``scene`` is a function returning it), and the scenario's obstacles
    by name (:class:`~uvms_wbc.model.obstacles.Obstacle`)."""

    robot: UVMS
    scene: Callable[[], Any] = field(default=lambda: None)
    obstacles: Mapping[str, Any] = field(default_factory=dict)


class Task(ABC):
    """A task of the stack. ``name`` labels its level; ``gain`` is the paper's lambda [1/s]; ``weight`` is its
    weight under OWBC (the strict controllers ignore it).

    Every shipped task's constructor takes its arguments in one order: what it acts on (a frame, the joints,
    the camera), its target, then ``gain``, ``max_rate``, ``weight`` and ``name`` (the type's name by default),
    then keyword-only options.

    ``max_rate`` (optional) caps the norm of the reference rate ``lambda e`` (direction kept): far from its
    reference a proportional law asks for more speed than the vehicle has, and a stack whose every level is
    cut by the hard velocity bounds is no longer the stack that was designed.
    """

    #: the observation the task reads (the simulator builds the paper's vision/force one only when asked)
    observation: ClassVar[type[KinematicObservation]] = KinematicObservation
    #: the task's own keys in a scenario's ``[[tasks]]`` table (beside name, type, gain, max_rate, weight)
    keys: ClassVar[tuple[Key, ...]] = ()
    #: one line for the schema's documentation
    summary: ClassVar[str] = ""
    #: the name the registry knows it by ("" for an unregistered task)
    type_name: ClassVar[str] = ""
    #: the unit of the norm of its error ``e = x* - x`` (tables, figures; "" when it has none or is not known)
    error_unit: ClassVar[str] = ""
    #: the unit of its level's rows ``J zeta`` and so of the level's residual ("" when not known)
    level_unit: ClassVar[str] = ""
    #: the default band on ``||e||`` (in :attr:`error_unit`) within which the run's metrics count the task as
    #: settled (:func:`uvms_wbc.sim.metrics.task_metrics`); ``None``: no settling time is given for it
    settling_tolerance: ClassVar[float | None] = None

    @classmethod
    def build(cls, context: TaskContext, *, name: str, gain: float, max_rate: float | None,
              **values: Any) -> Task:
        """The task from its scenario keys (``values``: one entry per :attr:`keys`). The default passes every
        key to the constructor; a task that needs the robot or the scene overrides it."""
        return cls(name=name, gain=gain, max_rate=max_rate, **values)

    def __init__(self, name: str, gain: float, max_rate: float | None = None, weight: float = 1.0):
        if not isinstance(name, str) or not name:
            raise ParameterError(f"a task's name must be a non-empty string, got {name!r}")
        if not np.isfinite(gain) or gain < 0.0:
            raise ParameterError(f"task {name!r}: the gain must be finite and >= 0, got {gain}")
        if max_rate is not None and not max_rate > 0.0:
            raise ParameterError(f"task {name!r}: max_rate must be > 0, got {max_rate}")
        if not (np.isfinite(weight) and weight > 0.0):
            raise ParameterError(f"task {name!r}: the weight must be finite and > 0, got {weight}")
        self.name = name
        self.gain = float(gain)
        self.max_rate = None if max_rate is None else float(max_rate)
        self.weight = float(weight)
        self._last_error: tuple[KinematicObservation, float, np.ndarray] | None = None

    @abstractmethod
    def compute_jacobian(self, obs: KinematicObservation) -> np.ndarray:
        """(m, nv) Jacobian of the task variable: ``x_dot = J zeta``."""

    def compute_error(self, obs: KinematicObservation, t: float) -> np.ndarray:
        """(m,) ``e = x* - x`` (equality tasks)."""
        raise NotImplementedError

    def feedforward(self, t: float) -> np.ndarray | float:
        """The reference's rate, added to ``lambda e`` (zero unless the task's reference has one)."""
        return 0.0

    def error(self, obs: KinematicObservation, t: float) -> np.ndarray:
        """:meth:`compute_error`, computed once per observation and time: the level, the stack's events and
        the run's record read the same array."""
        last = getattr(self, "_last_error", None)      # (a subclass may not have called Task.__init__)
        if last is not None and last[0] is obs and last[1] == t:
            return last[2]
        e = self.compute_error(obs, t)
        self._last_error = (obs, t, e)
        return e

    def keep_error(self, obs: KinematicObservation, t: float, e: np.ndarray) -> None:
        """``e`` as :meth:`error`'s answer for ``obs`` and ``t`` (the compiled levels computed it with the level)."""
        self._last_error = (obs, t, e)

    def kernel_input(self, obs: KinematicObservation, t: float) -> tuple:
        """The compiled level kernel's input for this task at ``obs`` and ``t`` [s]
        (:mod:`uvms_wbc.tasks.compiled_levels`): its kind, gain, rate cap and the observation's arrays it reads.
        Only the shipped task types have one; the base class has none, and its tasks build their levels in
        Python."""
        raise NotImplementedError(f"{type(self).__name__} has no compiled level kernel")

    def bounds(self, obs: KinematicObservation, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of ``J zeta``; equality tasks: both ``lambda e + feedforward``."""
        target = self.saturate(self.gain * self.error(obs, t)) + self.feedforward(t)
        return target, target

    def saturate(self, rate: np.ndarray) -> np.ndarray:
        """``rate`` scaled down to norm ``max_rate`` if it is longer (unchanged without a cap)."""
        if self.max_rate is None:
            return rate
        length = norm(rate)
        return rate if length <= self.max_rate else rate * (self.max_rate / length)

    def level(self, obs: KinematicObservation, t: float) -> Level:
        """The task as a solver level at time ``t`` [s]."""
        cls = type(self)
        if cls.bounds is Task.bounds and cls.saturate is Task.saturate:
            # an equality task under the reference law: its target is an array made here (no copy needed), and
            # without a feed-forward none is added (x + 0.0 would only turn a -0.0 into 0.0)
            target = self.saturate(self.gain * self.error(obs, t))
            if cls.feedforward is not Task.feedforward:
                target = target + self.feedforward(t)
            return _equality_level(self.compute_jacobian(obs), target, self.name)
        lower, upper = self.bounds(obs, t)
        return task_level(self.compute_jacobian(obs), lower, upper, self.name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, gain={self.gain:g})"


def task_level(J: object, lower: object, upper: object, name: str) -> Level:
    """``Level(J, lower, upper, name)``, with the checks made cheaper for the per-step case: float64 arrays of
    matching shapes, finite (one sum each: finite iff every entry is, barring an overflow), and for distinct
    bounds ``lower <= upper``. What passes is exactly what :class:`Level` would accept, copied and made
    read-only as :class:`Level` does; anything else (infinite bounds included) goes through :class:`Level`'s own
    checks and errors."""
    if _plain_rows(J, lower):
        if lower is upper:
            b = _frozen(lower)
            return Level.unchecked(_frozen(J), b, b, name)
        if (type(upper) is np.ndarray and upper.dtype is _F64 and upper.shape == lower.shape
                and math.isfinite(sum(upper.tolist())) and _all(lower <= upper)):
            return Level.unchecked(_frozen(J), _frozen(lower), _frozen(upper), name)
    return Level(J, lower, upper, name)


def _equality_level(J: object, target: object, name: str) -> Level:
    """:func:`task_level` ``(J, target, target, name)`` for a ``target`` that nothing else holds (made by
    :meth:`Task.level`): the same checks, and ``target`` made read-only in place instead of copied."""
    if _plain_rows(J, target) and target.flags.owndata:
        target.setflags(write=False)
        return Level.unchecked(_frozen(J), target, target, name)
    return task_level(J, target, target, name)


#: the checks above test the dtype by identity (numpy's float64 dtype is one object; another object that equals
#: it only takes the general path), call the reductions without ndarray.sum's and .all's Python wrappers and sum
#: the few bounds of a level as Python floats (inf + -inf is NaN there too)
_F64 = np.dtype(np.float64)
_sum = np.add.reduce
_all = np.logical_and.reduce


def _plain_rows(J: object, b: object) -> bool:
    """``J`` a finite (m, n) float64 array and ``b`` a finite (m,) float64 array: rows :class:`Level` takes as
    they are."""
    return (type(J) is np.ndarray and type(b) is np.ndarray and J.dtype is _F64 and b.dtype is _F64
            and J.ndim == 2 and b.shape == (J.shape[0],) and math.isfinite(_sum(J, None))
            and math.isfinite(sum(b.tolist())))


def _frozen(x: np.ndarray) -> np.ndarray:
    out = x.copy()
    out.setflags(write=False)
    return out


def _finite_vector(x: object, size: int) -> bool:
    """``x`` is a float64 vector of length ``size`` with finite entries (one sum; an overflow says no)."""
    return (type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (size,)
            and math.isfinite(float(x.sum())))
