"""Task plugins: a user's Python file or importable module that registers task types
(:func:`~uvms_wbc.tasks.register_task`) so that a scenario file can name them.

A scenario lists them under ``plugins = ["my_tasks.py", "mypackage.tasks"]`` (a ``.py`` file relative to the
scenario file, or a module name as ``import`` takes it), the command line under ``--plugin`` (files relative to
the working folder); either way they are loaded before the scenario's tasks are read, and again, from the same
resolved entries, in every process that builds a run of the scenario (a sweep's dask workers:
:func:`uvms_wbc.sim.components.build_components` calls :func:`load_plugins` first). Loading is once per
process and entry: a file is executed as the module ``uvms_wbc_plugin_<stem>_<hash of its path>``, a module is
imported. Whatever goes wrong is one :class:`PluginError` naming the plugin: a file or module that does not
exist, an exception while it is imported (with the line of the plugin it came from), a task type that another
class already holds.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import re
import sys
import traceback
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType

from uvms_wbc.exceptions import ParameterError

#: a module name as ``import`` takes it (dotted identifiers)
_MODULE = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")
#: the plugins loaded in this process, by resolved entry (absolute file path or module name)
_LOADED: dict[str, ModuleType] = {}


class PluginError(ParameterError):
    """A task plugin could not be found or loaded, or registered a task type already taken."""


def is_file_entry(entry: str) -> bool:
    """Whether a plugin entry names a Python file (it ends in ``.py``) rather than a module."""
    return entry.endswith(".py")


def resolve_plugin(entry: object, base: Path | None = None, where: str = "plugins") -> str:
    """One plugin entry (a string or a path) as loaded: a ``.py`` file as its absolute path (relative ones
    against the folder ``base``, default the working folder), a module name as it is. Anything else raises
    :class:`PluginError` naming ``where``."""
    if isinstance(entry, os.PathLike):
        entry = os.fspath(entry)
    if not isinstance(entry, str) or not entry.strip():
        raise PluginError(f"{where}: expected a .py file or a module name, got {entry!r}")
    text = entry.strip()
    if is_file_entry(text):
        path = Path(text).expanduser()
        if not path.is_absolute():
            path = (base if base is not None else Path.cwd()) / path
        return str(path.resolve())
    if not _MODULE.match(text):
        raise PluginError(f"{where}: {entry!r} is neither a .py file nor a module name (such as mypackage.tasks)")
    return text


def load_plugins(entries: Iterable[object], base: Path | None = None, where: str = "plugins") -> tuple[str, ...]:
    """Resolve (:func:`resolve_plugin`) and load each entry once in this process, in order; returns the
    resolved entries (duplicates dropped)."""
    resolved = tuple(dict.fromkeys(resolve_plugin(e, base, where) for e in entries))
    for entry in resolved:
        load_plugin(entry)
    return resolved


def load_plugin(entry: str) -> ModuleType:
    """The module of one resolved entry, loaded on first use (:func:`load_plugins` resolves them)."""
    module = _LOADED.get(entry)
    if module is not None:
        return module
    module = _load_file(entry) if is_file_entry(entry) else _import(entry)
    _LOADED[entry] = module
    return module


def _load_file(path_text: str) -> ModuleType:
    path = Path(path_text)
    label = f"plugin {path.name} ({path})"
    if not path.is_file():
        raise PluginError(f"{label}: no such file")
    stem = re.sub(r"\W", "_", path.stem)
    name = f"uvms_wbc_plugin_{stem}_{hashlib.sha256(path_text.encode()).hexdigest()[:8]}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(f"{label}: cannot be loaded as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module        # as an import does: the module's classes pickle and find their module
    try:
        spec.loader.exec_module(module)
    except BaseException as exc:
        sys.modules.pop(name, None)
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise _failure(label, exc, path_text) from None
    return module


def _import(name: str) -> ModuleType:
    label = f"plugin module {name!r}"
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (name == exc.name or name.startswith(exc.name + ".")):
            raise PluginError(f"{label}: no such module (a file is given as path/to/file.py)") from None
        raise _failure(label, exc, None) from None
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise _failure(label, exc, None) from None


def _failure(label: str, exc: BaseException, path: str | None) -> PluginError:
    """One line: the plugin, the exception's type and first line, and where in the plugin it was raised."""
    message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, ParameterError) and "already registered" in message:
        return PluginError(f"{label}: {message}")
    line = ""
    if isinstance(exc, SyntaxError) and exc.lineno is not None:
        message, line = exc.msg, f" (line {exc.lineno})"
    else:
        frames = [f for f in traceback.extract_tb(exc.__traceback__) if path is None or f.filename == path]
        if frames and path is not None:
            line = f" (line {frames[-1].lineno})"
    return PluginError(f"{label} failed to import: {type(exc).__name__}{': ' + message if message else ''}{line}")
