"""Strict reading of TOML data files (model parameters, scenarios).

A :class:`Section` wraps one TOML table and hands out typed values; every error names the file and the
dotted key, and :meth:`Section.finish` refuses keys nobody asked for, so a typo never passes silently. A
:class:`Key` of a parser table carries its checks: its :class:`Range` (numbers, and each entry of a vector),
the length of a list, and for a ``name`` a safe path component.
"""

from __future__ import annotations

import math
import reprlib
import tomllib
import unicodedata
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uvms_wbc.exceptions import ModelFileError, ParameterError
from uvms_wbc.suggestions import closest, did_you_mean

#: the longest name (scenario, task) a file may give: it becomes part of a folder's name [characters]
MAX_NAME_LENGTH = 100

_SHOW = reprlib.Repr()
_SHOW.maxlevel, _SHOW.maxlist, _SHOW.maxtuple, _SHOW.maxdict = 3, 8, 8, 6
_SHOW.maxstring, _SHOW.maxlong, _SHOW.maxother = 60, 40, 60


def show(value: Any) -> str:
    """``repr(value)`` cut short for a message: one line (control characters escaped), at most a few dozen
    characters, however long or deeply nested the value."""
    return _SHOW.repr(value)


def decode_toml_text(data: bytes, where: str) -> str:
    """The UTF-8 text of a TOML file's bytes; other bytes raise :class:`ModelFileError` naming ``where`` and the
    offset of the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(f"{where}: not UTF-8 text: the byte at offset {exc.start} (0x{data[exc.start]:02x}) "
                             "cannot be decoded (TOML files are UTF-8)") from None


def loads_toml(text: str, where: str) -> dict[str, Any]:
    """Parse TOML text; a syntax error, or nesting too deep to parse, raises :class:`ModelFileError` naming
    ``where``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{where}: malformed TOML: {exc}") from exc
    except RecursionError:
        raise ModelFileError(f"{where}: malformed TOML: arrays or inline tables nested too deep to read") from None


def is_file(path: Path, what: str = "file") -> bool:
    """Whether ``path`` is a file; a path the system cannot even look up (a name part over 255 bytes, a
    permission denied on a folder) raises :class:`ModelFileError` naming ``what`` and the reason, where
    ``Path.is_file`` would raise a bare ``OSError``."""
    try:
        return path.is_file()
    except OSError as exc:
        raise ModelFileError(f"{what} {short_path(path)}: cannot look it up: {exc.strerror or exc}") from None


def short_path(path: Path, limit: int = 80) -> str:
    """``path`` as text, cut to ``limit`` characters (a path too long for the system fills no screen)."""
    text = str(path)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_bytes(path: Path, what: str = "file") -> bytes:
    """The bytes of the file at ``path``; a missing or unreadable file raises :class:`ModelFileError`."""
    if not is_file(path, what):
        raise ModelFileError(f"{what} not found: {path}")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise ModelFileError(f"{path}: cannot read it: {exc.strerror or exc}") from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable, non-UTF-8 or malformed file raises :class:`ModelFileError`
    naming it."""
    path = Path(path)
    return loads_toml(decode_toml_text(read_bytes(path), str(path)), str(path))


def _number_text(x: float) -> str:
    """A bound as a message shows it: integers (a seed's 4294967294) and whole numbers below a million in full,
    others as ``%g``."""
    if isinstance(x, int) or (math.isfinite(x) and float(x).is_integer() and abs(x) < 1e6):
        return str(int(x))
    return f"{x:g}"


@dataclass(frozen=True)
class Range:
    """The values a number (or each entry of a vector) may take: from ``low`` to ``high`` [``unit``], each end
    included unless ``open_low``/``open_high``; an infinite end is no bound (a check across keys may give one)."""

    low: float = -math.inf
    high: float = math.inf
    open_low: bool = False
    open_high: bool = False
    unit: str = ""

    def __contains__(self, x: float) -> bool:
        above = x > self.low if self.open_low else x >= self.low
        below = x < self.high if self.open_high else x <= self.high
        return bool(above and below)

    def __str__(self) -> str:
        lo, hi = _number_text(self.low), _number_text(self.high)
        if math.isinf(self.high) and math.isinf(self.low):
            text = "any finite number"
        elif math.isinf(self.high):
            text = f"{'>' if self.open_low else '>='} {lo}"
        elif math.isinf(self.low):
            text = f"{'<' if self.open_high else '<='} {hi}"
        else:
            text = f"{'(' if self.open_low else '['}{lo}, {hi}{')' if self.open_high else ']'}"
        return f"{text} {self.unit}" if self.unit else text

    def phrase(self) -> str:
        """The range after "must be": ``in (0, 100000] Hz``, or ``> 0 s`` for a range with one end."""
        bounded = math.isfinite(self.low) and math.isfinite(self.high)
        return f"in {self}" if bounded else str(self)


def within(low: float, high: float, unit: str = "") -> Range:
    """``[low, high]``, both ends included."""
    return Range(low, high, unit=unit)


def above(low: float, high: float = math.inf, unit: str = "") -> Range:
    """``(low, high]``: ``low`` excluded (a rate, a stiffness: > 0)."""
    return Range(low, high, open_low=True, unit=unit)


def name_problem(text: str) -> str | None:
    """What keeps ``text`` from being a safe name (a path component of a run folder), or ``None``: it must be
    non-empty, at most :data:`MAX_NAME_LENGTH` characters, without ``/``, ``\\``, ``..``, a leading ``.`` or
    a control character."""
    if not text:
        return "must not be empty"
    if len(text) > MAX_NAME_LENGTH:
        return f"must be at most {MAX_NAME_LENGTH} characters, got {len(text)}"
    if any(unicodedata.category(c) in ("Cc", "Zl", "Zp") for c in text):
        return "must not hold control characters (line breaks, tabs, ...)"
    if "/" in text or "\\" in text:
        return "must not hold '/' or '\\' (it names a folder, not a path)"
    if ".." in text or text.startswith("."):
        return "must not start with '.' nor hold '..'"
    return None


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
                hint = f" (is {show(close[0])} a misspelling of it?)" if close else ""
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
            raise ParameterError(f"{self.at(key)}: expected a table, got {show(data)}")
        return Section(data, f"{self.where}.{label or key}", path=f"{self.path}.{key}" if self.path else key,
                       overridden=self.overridden)

    def tables(self, key: str) -> list[Section]:
        """An array of tables (``[[key]]``), each as a Section named ``key[i]`` (empty if absent)."""
        value = self._get(key, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise ParameterError(f"{self.at(key)}: expected an array of tables ([[{key}]]), got {show(value)}")
        return [Section(v, f"{self.where}.{key}[{i}]", path=f"{self.path}.{key}" if self.path else key,
                        overridden=self.overridden) for i, v in enumerate(value)]

    def read(self, key: Key) -> Any:
        """The value of one :class:`Key` of a parser table (its default when absent and optional), checked against
        the key's range, length and kind: a bad one raises :class:`ParameterError` naming the key, what it must
        be and what it is."""
        if key.default is None and not self.has(key.name):
            self._used.add(key.name)
            return None
        default = None if key.default is REQUIRED else key.default
        kind = key.kind
        if kind == "number":
            value = self.number(key.name, default)
            self._check_range(key, value)
        elif kind == "integer":
            value = self.integer(key.name, default)
            self._check_range(key, value)
        elif kind == "vector":
            value = self.vector(key.name, key.size, default)
            self._check_length(key, len(value))
            for i, x in enumerate(value):
                self._check_range(key, float(x), i)
        elif kind in ("string", "path", "name"):
            value = self.string(key.name, default, key.choices)
            if kind == "name":
                problem = name_problem(value)
                if problem is not None:
                    raise ParameterError(f"{self.at(key.name)}: a name {problem}, got {show(value)}")
            elif key.nonempty and not value.strip():
                raise ParameterError(f"{self.at(key.name)}: must not be empty")
            elif kind == "path" and any(unicodedata.category(c) == "Cc" for c in value):
                raise ParameterError(f"{self.at(key.name)}: a file name must not hold control characters, got "
                                     f"{show(value)}")
        elif kind == "strings":
            value = self.strings(key.name) if self.has(key.name) or default is None else list(default)
            self._check_length(key, len(value))
        elif kind == "flag":
            value = self.flag(key.name, default)
        else:
            raise ValueError(f"unknown key kind {kind!r}")
        return value

    def _check_range(self, key: Key, value: float, entry: int | None = None) -> None:
        """Refuse a ``value`` outside the key's range (``entry``: a vector's entry, named ``key[entry]``)."""
        rng = key.range[entry or 0] if isinstance(key.range, tuple) else key.range
        if rng is not None and value not in rng:
            shown = show(value) if isinstance(value, int) else f"{value:g}"
            label = self.at(key.name) + ("" if entry is None else f"[{entry}]")
            raise ParameterError(f"{label}: must be {rng.phrase()}, got {shown}")

    def _check_length(self, key: Key, length: int) -> None:
        """Refuse a list shorter than ``min_len`` or longer than ``max_len`` entries."""
        lo, hi = key.min_len, key.max_len
        if (lo is not None and length < lo) or (hi is not None and length > hi):
            want = (f"at least {lo}" if hi is None else f"at most {hi}" if lo is None else
                    f"{lo}" if lo == hi else f"{lo} to {hi}")
            raise ParameterError(f"{self.at(key.name)}: expected {want} entries, got {length}")

    def read_all(self, keys: Iterable[Key]) -> dict[str, Any]:
        """Every key of a parser table, by name."""
        return {k.name: self.read(k) for k in keys}

    def number(self, key: str, default: Any = None, *, positive: bool = False,
               nonnegative: bool = False) -> float:
        """The finite number at ``key`` (``default`` when absent; required when it is None), optionally > 0 or >= 0."""
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{self.at(key)}: expected a number, got {show(value)}")
        try:
            value = float(value)
        except OverflowError:           # an integer beyond any float (TOML integers are unbounded)
            raise ParameterError(f"{self.at(key)}: a number beyond the floating-point range, got {show(value)}") \
                from None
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
            raise ParameterError(f"{self.at(key)}: expected an integer, got {show(value)}")
        if nonnegative and value < 0:
            raise ParameterError(f"{self.at(key)}: must be >= 0, got {show(value)}")
        if positive and value <= 0:
            raise ParameterError(f"{self.at(key)}: must be > 0, got {show(value)}")
        return value

    def vector(self, key: str, size: int | None = None, default: Any = None, *,
               nonnegative: bool = False) -> np.ndarray:
        """The list of finite numbers at ``key`` as an array, of length ``size`` if given (``default`` when
        absent; required when it is None)."""
        value = self._get(key, _REQUIRED if default is None else default)
        if isinstance(value, str | dict):
            raise ParameterError(f"{self.at(key)}: expected a list of numbers, got {show(value)}")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError, RecursionError):
            raise ParameterError(f"{self.at(key)}: expected a list of finite numbers, got {show(value)}") from None
        if arr.ndim != 1 or (size is not None and arr.size != size):
            want = f"{size} numbers" if size is not None else "a list of numbers"
            raise ParameterError(f"{self.at(key)}: expected {want}, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{self.at(key)}: must be finite, got {show(value)}")
        if nonnegative and np.any(arr < 0.0):
            raise ParameterError(f"{self.at(key)}: entries must be >= 0, got {show(value)}")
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
        if isinstance(value, str | dict):
            raise ParameterError(f"{self.at(key)}: expected a table of numbers, got {show(value)}")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError, RecursionError):
            raise ParameterError(f"{self.at(key)}: expected a table of finite numbers, got {show(value)}") from None
        if arr.ndim != 2 or (shape[0] is not None and arr.shape[0] != shape[0]) or arr.shape[1] != shape[1]:
            raise ParameterError(f"{self.at(key)}: expected shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(f"{self.at(key)}: must be finite")
        return arr

    def string(self, key: str, default: Any = None, choices: tuple[str, ...] | None = None) -> str:
        """The string at ``key``, one of ``choices`` if given (``default`` when absent; required when it is None)."""
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, str):
            raise ParameterError(f"{self.at(key)}: expected a string, got {show(value)}")
        if choices is not None and value not in choices:
            raise ParameterError(f"{self.at(key)}: must be one of {', '.join(choices)}, got {show(value)}"
                                 f"{did_you_mean(value, choices)}")
        return value

    def flag(self, key: str, default: bool | None = None) -> bool:
        """The boolean at ``key`` (``default`` when absent; required when it is None)."""
        value = self._get(key, _REQUIRED if default is None else default)
        if not isinstance(value, bool):
            raise ParameterError(f"{self.at(key)}: expected true or false, got {show(value)}")
        return value

    def strings(self, key: str) -> list[str]:
        """The list of strings at ``key``; required."""
        value = self._get(key, _REQUIRED)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ParameterError(f"{self.at(key)}: expected a list of strings, got {show(value)}")
        return list(value)

    def finish(self) -> None:
        """Raise :class:`ParameterError` if the table holds keys that were never read (with the closest known
        key as a suggestion)."""
        unknown = sorted(set(self._data) - self._used)
        if unknown:
            hints = []
            for k in unknown:
                hints.append(show(k) + did_you_mean(k, sorted(self._used | self._asked)))
            dotted = f"{self.path}.{unknown[0]}" if self.path else unknown[0]
            where = f"--set {dotted}" if dotted in self.overridden else self.where
            raise ParameterError(f"{where}: unknown key(s) {', '.join(hints)}; known: {', '.join(sorted(self._used))}")


class _Required:
    def __repr__(self) -> str:
        return "required"


_REQUIRED = REQUIRED = _Required()


@dataclass(frozen=True)
class Key:
    """One key of a parser table: its name, kind (``number``, ``integer``, ``vector``, ``string``, ``name``,
    ``path``, ``strings``, ``flag``), default (:data:`REQUIRED`, ``None`` = optional with no value, or a value),
    a one-line description with its unit, and its checks. The scenario's and the tasks' tables are tuples of
    these: one source for the parser and for the documentation of the schema.

    The checks: ``size`` (a vector's fixed length), ``choices`` (a string's), ``range`` (a number's, or each
    entry of a vector's: one :class:`Range`, or a tuple of one per entry), ``min_len``/``max_len`` (the entries
    of a vector or strings list of no fixed size), ``nonempty`` (a string). A ``name`` is a string that is
    a safe path component (:func:`name_problem`)."""

    name: str
    kind: str
    default: Any = REQUIRED
    doc: str = ""
    size: int | None = None
    choices: tuple[str, ...] | None = None
    range: Range | tuple[Range, ...] | None = None
    min_len: int | None = None
    max_len: int | None = None
    nonempty: bool = False

    @property
    def required(self) -> bool:
        """Whether the key must be given (no default)."""
        return self.default is REQUIRED
