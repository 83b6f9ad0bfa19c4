"""The shipped tasks' levels of one stack step, built in one compiled call (:func:`uvms_wbc._sim.task_levels`).

A task type with a compiled kernel says so with :meth:`~uvms_wbc.tasks.Task.kernel_input`: the kernel's kind and
the arrays it reads from the observation (its Jacobian rows, its measured quantity, its reference at ``t``). The
kernel performs the Python reference law's floating-point operations in its order (``lambda e``, the rate cap,
the feed-forward, the field of view's bounds), so a level built here has the bits the task's own
:meth:`~uvms_wbc.tasks.Task.level` gives (``tests/test_compiled_levels.py`` holds them to it on random states).
The Python methods stay what defines a task: its error and Jacobian, the level of any task without a kernel
(a plugin, a subclass that changes a method) and of any input the kernel does not take (a non-finite row, a
reference of the wrong size): those go the task's own way, which names what is wrong.
"""

from __future__ import annotations

import weakref
from collections.abc import Mapping

import numpy as np

from uvms_wbc import _sim
from uvms_wbc.exceptions import UvmsWbcError
from uvms_wbc.observation import KinematicObservation
from uvms_wbc.solvers import Level
from uvms_wbc.tasks.task import Task

__all__ = ["KERNELS", "LevelKernels", "has_kernel", "kernel"]

#: the kernels' kinds by name, in the compiled module's order
KERNELS: dict[str, int] = {name: i for i, name in enumerate(_sim.TASK_KERNELS)}

#: the methods that make a task's level: a class whose methods are those of the class that gave it its
#: kernel input takes the kernel; one that replaces any of them takes its own path
_LEVEL_METHODS = ("level", "bounds", "error", "compute_error", "compute_jacobian", "saturate", "feedforward",
                  "kernel_input")
_owners: weakref.WeakKeyDictionary[type, bool] = weakref.WeakKeyDictionary()   # has_kernel's answers by class


def kernel(name: str) -> int:
    """The compiled kernel's kind of the task type ``name`` (one of :data:`KERNELS`)."""
    return KERNELS[name]


def has_kernel(cls: type[Task]) -> bool:
    """Whether ``cls``'s levels are built by the compiled kernel: a class below :class:`Task` that defines
    :meth:`~uvms_wbc.tasks.Task.kernel_input`, or a subclass of one that replaces none of the level's methods."""
    known = _owners.get(cls)
    if known is None:
        owner = next((c for c in cls.__mro__ if "kernel_input" in c.__dict__), Task)   # (duck-typed: none)
        known = _owners[cls] = owner is not Task and all(
            getattr(cls, name) is getattr(owner, name) for name in _LEVEL_METHODS)
    return known


def no_cap(max_rate: float | None) -> float:
    """A task's ``max_rate`` as the kernel takes it (NaN: no cap)."""
    return float("nan") if max_rate is None else max_rate


class LevelKernels:
    """The levels of ``tasks``' compiled ones (:func:`has_kernel`), one call per step."""

    def __init__(self, tasks: Mapping[str, Task]):
        self._tasks = tuple((name, task) for name, task in tasks.items() if has_kernel(type(task)))

    def __bool__(self) -> bool:
        return bool(self._tasks)

    def levels(self, obs: KinematicObservation, t: float, nv: int) -> dict[str, Level]:
        """Every compiled task's level at ``obs`` and ``t`` [s], by name (``nv`` columns), its error kept as
        :meth:`~uvms_wbc.tasks.Task.error` returns it. A task whose observation ``obs`` is not, whose input
        raised or that the kernel refused is left out: its own :meth:`~uvms_wbc.tasks.Task.level` builds it."""
        used, inputs = [], []
        for name, task in self._tasks:
            if not isinstance(obs, task.observation):
                continue
            try:
                inputs.append(task.kernel_input(obs, t))
            except UvmsWbcError:         # (a reference that fails: raised again where the level is read)
                continue
            used.append((name, task))
        if not inputs:
            return {}
        data, shapes = _sim.task_levels(inputs, nv)
        values = np.frombuffer(data)       # read-only: every array below is a view of it
        out: dict[str, Level] = {}
        pos = 0
        for (name, task), shape in zip(used, shapes, strict=True):
            if shape is None:
                continue
            m, ne, equality = shape
            end = pos + m * nv
            J = values[pos:end].reshape(m, nv)
            lower = values[end:end + m]
            pos = end + m
            if equality:
                upper = lower
            else:
                upper = values[pos:pos + m]
                pos += m
            if ne:
                task.keep_error(obs, t, values[pos:pos + ne])
                pos += ne
            out[name] = Level.unchecked(J, lower, upper, name)
        return out
