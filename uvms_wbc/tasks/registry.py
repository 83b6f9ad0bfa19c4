"""The task registry: type name (as a scenario's ``[[tasks]]`` table writes it) -> task class.

    @register_task("depth")
    class DepthTask(Task): ...

The shipped tasks register themselves when :mod:`uvms_wbc.tasks` is imported; a user's task registers the same
way and is then used by a scenario exactly like a shipped one (a file or module that does so is a plugin:
:mod:`uvms_wbc.tasks.plugins`). A type name belongs to one class: another class under a taken name is refused.
"""

from __future__ import annotations

from collections.abc import Callable

from uvms_wbc.exceptions import ParameterError
from uvms_wbc.suggestions import did_you_mean
from uvms_wbc.tasks.task import Task

TASK_TYPES: dict[str, type[Task]] = {}


def register_task(type_name: str) -> Callable[[type[Task]], type[Task]]:
    """Class decorator: register a :class:`Task` subclass under ``type_name``."""
    if not type_name or not type_name.replace("_", "").isalnum():
        raise ParameterError(f"task type name {type_name!r}: use letters, digits and '_'")

    def decorate(cls: type[Task]) -> type[Task]:
        if not (isinstance(cls, type) and issubclass(cls, Task)):
            raise ParameterError(f"register_task({type_name!r}): {cls!r} is not a Task subclass")
        known = TASK_TYPES.get(type_name)
        # the same class defined again (a module run twice) takes its place; another class does not
        if known is not None and (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
            raise ParameterError(f"task type {type_name!r} is already registered to {known.__name__} "
                                 f"({known.__module__}); give {cls.__name__} another type name")
        TASK_TYPES[type_name] = cls
        cls.type_name = type_name
        return cls

    return decorate


def task_class(type_name: str, where: str = "task") -> type[Task]:
    """The class registered under ``type_name``; an unknown name raises, listing the known ones."""
    cls = TASK_TYPES.get(type_name)
    if cls is None:
        hint = did_you_mean(type_name, TASK_TYPES)
        raise ParameterError(f"{where}: unknown task type '{type_name}'{hint}; known types: "
                             f"{', '.join(sorted(TASK_TYPES))} (a type of your own: list its file or module under "
                             "the scenario's `plugins`, or pass --plugin)")
    return cls
