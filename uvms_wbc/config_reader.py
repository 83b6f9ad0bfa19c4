"""Strict reading of TOML data files (model parameters, scenarios).

A :class:`Section` wraps one TOML table and hands out typed values; every error names the file and the
dotted key, and :meth:`Section.finish` refuses keys nobody asked for, so a typo never passes silently.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.suggestions import closest, did_you_mean


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing or malformed file raises :class:`ModelFileError` naming it."""
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"file not found: {path}")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{path}: malformed TOML: {exc}") from exc


class Section:
    """One TOML table, read key by key with checks; ``where`` is ``"file.toml [table]"`` for messages."""

    def __init__(self, data: dict[str, Any], where: str, *, path: str = "", overridden: Iterable[str] = ()):
        if not isinstance(data, dict):
            raise ParameterError(f"{where}: expected a table, got {type(data).__name__}")
        self._data = data
        self._used: set[str] = set()
        self._asked: set[str] = set()      # optional keys looked for with has(): suggestions for typos
        self.where = where
        self.path = path                          # dotted key of this table in its file ("" = the root)
        self.overridden = frozenset(overridden)   # dotted keys set on the command line (--set), not in the file

    @property
    def data(self) -> dict[str, Any]:
        """The table as given (reading it here does not mark any key as read)."""
        return self._data

    def at(self, key: str) -> str:
        """Where ``key`` came from, for a message: ``--set KEY`` if it was overridden, else ``file.table.key``."""
        dotted = f"{self.path}.{key}" if self.path else key
        return f"--set {dotted}" if dotted in self.overridden else f"{self.where}.{key}"

    def has(self, key: str) -> bool:
        """Whether ``key`` is given (it then counts as read: not reported as unknown)."""
        self._asked.add(key)
        return key in self._data

    def _get(self, key: str, default: Any) -> Any:
        self._used.add(key)
        if key not in self._data:
            if default is _REQUIRED:
                close = closest(key, [k for k in self._data if k not in self._used])
                hint = f" (is '{close[0]}' a misspelling of it?)" if close else ""
                raise ParameterError(f"{self.where}: missing key '{key}'{hint}")
            return default
        return self._data[key]

    def section(self, key: str, required: bool = True) -> Section | None:
        """The table at ``key`` as a :class:`Section` (None when absent and not ``required``)."""
        value = self._get(key, _REQUIRED if required else None)
        return None if value is None else self.child(value, key)

    def child(self, data: Any, key: str, label: str | None = None) -> Section:
        """The sub-table ``data`` found under ``key`` (``label``: how messages name it, default ``key``)."""
        if not isinstance(data, dict):
            raise ParameterError(f"{self.at(key)}: expected a table, got {data!r}")
        return Section(data, f"{self.where}.{label or key}", path=f"{self.path}.{key}" if self.path else key,
                       overridden=self.overridden)

    def tables(self, key: str) -> list[Section]:
        """An array of tables (``[[key]]``), each as a Section named ``key[i]`` (empty if absent)."""
        value = self._get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ParameterError(f"{self.at(key)}: expected an array of tables ([[{key}]]), got {value!r}")
        return [Section(v, f"{self.where}.{key}[{i}]", path=f"{self.path}.{key}" if self.path else key,
                        overridden=self.overridden) for i, v in enumerate(value)]

    def read(self, key: Key) -> Any:
        """The value of one :class:`Key` of a parser table (its default when absent and optional)."""
        if key.default is None and not self.has(key.name):
            self._used.add(key.name)
            return None
        default = None if key.default is REQUIRED else key.default
        kind = key.kind
        if kind == "number":
            return self.number(key.name, default, positive=key.positive, nonnegative=key.nonnegative)
        if kind == "integer":
            return self.integer(key.name, default, nonnegative=key.nonnegative, positive=key.positive)
        if kind == "vector":
            return self.vector(key.name, key.size, default, nonnegative=key.nonnegative)
        if kind in ("string", "path"):
            return self.string(key.name, default, key.choices)
        if kind == "strings":
            return self.strings(key.name) if self.has(key.name) or default is None else list(default)
        if kind == "flag":
            return self.flag(key.name, default)
        raise ValueError(f"unknown key kind {kind!r}")

    def read_all(self, keys: Iterable[Key]) -> dict[str, Any]:
        """Every key of a parser table, by name."""
        return {k.name: self.read(k) for k in keys}

    def number(self, key: str, default: Any = None, *, positive: bool = False,
               nonnegative: bool = False) -> float:
        """The finite number at ``key`` (``default`` when absent; required when it is None), optionally > 0 or >= 0."""
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{self.at(key)}: expected a number, got {value!r}")
        value = float(value)
        if not np.isfinite(value):
            raise ParameterError(f"{self.at(key)}: must be finite, got {value}")
        if positive and value <= 0.0:
            raise ParameterError(f"{self.at(key)}: must be > 0, got {value}")
        if nonnegative and value < 0.0:
            raise ParameterError(f"{self.at(key)}: must be >= 0, got {value}")
        return value

    def integer(self, key: str, default: Any = None, *, nonnegative: bool = False, positive: bool = False) -> int:
        """An integer (a number with a fractional part is refused, not truncated)."""
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{self.at(key)}: expected an integer, got {value!r}")
        if nonnegative and value < 0:
            raise ParameterError(f"{self.at(key)}: must be >= 0, got {value}")
        if positive and value <= 0:
            raise ParameterError(f"{self.at(key)}: must be > 0, got {value}")
        return value

    def vector(self, key: str, size: int | None = None, default: Any = None, *,
               nonnegative: bool = False) -> np.ndarray:
        """The list of finite numbers at ``key`` as an array, of length ``size`` if given (``default`` when
        absent; required when it is None)."""
        value = self._get(key, _REQUIRED if default is None else default)
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"{self.at(key)}: expected a list of numbers, got {value!r}") from exc
        if arr.ndim != 1 or (size is not None and arr.size != size):
            want = f"{size} numbers" if size is not None else "a list of numbers"
            raise ParameterError(f"{self.at(key)}: expected {want}, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{self.at(key)}: must be finite, got {value!r}")
        if nonnegative and np.any(arr < 0.0):
            raise ParameterError(f"{self.at(key)}: entries must be >= 0, got {value!r}")
        return arr

    def numbers(self, key: str, size: int, *, nonnegative: bool = False) -> np.ndarray:
        """``size`` numbers: one number for all, or a list of ``size``."""
        value = self._data.get(key)
        if isinstance(value, int | float) and not isinstance(value, bool):
            return np.full(size, self.number(key, nonnegative=nonnegative))
        return self.vector(key, size, nonnegative=nonnegative)

    def matrix(self, key: str, shape: tuple[int | None, int]) -> np.ndarray:
        """The table of numbers at ``key`` as an array of ``shape`` (None: any row count); required."""
        value = self._get(key, _REQUIRED)
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"{self.at(key)}: expected a table of numbers, got {value!r}") from exc
        if arr.ndim != 2 or (shape[0] is not None and arr.shape[0] != shape[0]) or arr.shape[1] != shape[1]:
            raise ParameterError(f"{self.at(key)}: expected shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{self.at(key)}: must be finite")
        return arr

    def string(self, key: str, default: Any = None, choices: tuple[str, ...] | None = None) -> str:
        """The string at ``key``, one of ``choices`` if given (``default`` when absent; required when it is None)."""
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, str):
            raise ParameterError(f"{self.at(key)}: expected a string, got {value!r}")
        if choices is not None and value not in choices:
            raise ParameterError(f"{self.at(key)}: must be one of {', '.join(choices)}, got '{value}'"
                                 f"{did_you_mean(value, choices)}")
        return value

    def flag(self, key: str, default: bool | None = None) -> bool:
        """The boolean at ``key`` (``default`` when absent; required when it is None)."""
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, bool):
            raise ParameterError(f"{self.at(key)}: expected true or false, got {value!r}")
        return value

    def strings(self, key: str) -> list[str]:
        """The list of strings at ``key``; required."""
        value = self._get(key, _REQUIRED)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ParameterError(f"{self.at(key)}: expected a list of strings, got {value!r}")
        return list(value)

    def finish(self) -> None:
        """Raise :class:`ParameterError` if the table holds keys that were never read (with the closest known
        key as a suggestion)."""
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            hints = []
            for k in unknown:
                hints.append(f"'{k}'" + did_you_mean(k, sorted(self._used | self._asked)))
            dotted = f"{self.path}.{unknown[0]}" if self.path else unknown[0]
            where = f"--set {dotted}" if dotted in self.overridden else self.where
            raise ParameterError(f"{where}: unknown key(s) {', '.join(hints)}; known: {', '.join(sorted(self._used))}")


class _Required:
    def __repr__(self) -> str:
        return "required"


_REQUIRED = REQUIRED = _Required()


@dataclass(frozen=True)
class Key:
    """One key of a parser table: its name, kind (``number``, ``integer``, ``vector``, ``string``, ``path``,
    ``strings``, ``flag``), default (:data:`REQUIRED`, ``None`` = optional with no value, or a value), a
    one-line description with its unit, and its checks. The scenario's and the tasks' tables are tuples of
    these: one source for the parser and for the documentation of the schema."""

    name: str
    kind: str
    default: Any = REQUIRED
    doc: str = ""
    size: int | None = None
    choices: tuple[str, ...] | None = None
    positive: bool = False
    nonnegative: bool = False

    @property
    def required(self) -> bool:
        """Whether the key must be given (no default)."""
        return self.default is REQUIRED
